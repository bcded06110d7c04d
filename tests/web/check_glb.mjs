// Checks a GLB from `mimic export` with real glTF readers: the Khronos glTF validator (any error
// fails), then three.js in headless Chromium (render_glb.html), which loads it, poses its animation
// at mid-take, renders one frame and measures how much of the picture the face covers.
// Usage: node check_glb.mjs FACE.glb OUT.png CHROMIUM
import fs from 'node:fs';
import http from 'node:http';
import { createRequire } from 'node:module';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

import puppeteer from 'puppeteer-core';

const require = createRequire(import.meta.url);
const validator = require('gltf-validator');
const here = path.dirname(fileURLToPath(import.meta.url));

const [glbPath, pngPath, chromium] = process.argv.slice(2);
if (!glbPath || !pngPath || !chromium) {
  console.error('usage: node check_glb.mjs FACE.glb OUT.png CHROMIUM');
  process.exit(2);
}

const failures = [];
function check(ok, what) {
  if (!ok) failures.push(what);
}

// What the file says it holds, to hold the loader to it.
function GlbJson(bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const length = view.getUint32(12, true);
  return JSON.parse(new TextDecoder().decode(bytes.subarray(20, 20 + length)));
}

const glb = new Uint8Array(fs.readFileSync(glbPath));
const gltf = GlbJson(glb);
const targets = gltf.meshes[0].weights?.length ?? 0;
const primitives = gltf.meshes[0].primitives.length;
const input = gltf.animations?.[0]?.samplers[0]?.input;
const duration = input === undefined ? 0 : gltf.accessors[input].max[0];

// 1. The validator.
const report = await validator.validateBytes(glb, { uri: path.basename(glbPath), maxIssues: 0 });
const issues = report.issues;
console.log(
  `gltf-validator ${report.validatorVersion}: ${issues.numErrors} errors, ${issues.numWarnings} warnings, ` +
    `${issues.numInfos} infos, ${issues.numHints} hints`,
);
// Errors and warnings one by one; infos and hints by code.
const severities = ['error', 'warning', 'info', 'hint'];
for (const m of issues.messages.filter((m) => m.severity <= 1).slice(0, 20)) {
  console.log(`  ${severities[m.severity]} ${m.code} ${m.pointer ?? ''}: ${m.message}`);
}
const notes = new Map();
for (const m of issues.messages.filter((m) => m.severity > 1)) {
  const key = `${severities[m.severity]} ${m.code}`;
  notes.set(key, (notes.get(key) ?? 0) + 1);
}
for (const [key, count] of notes) console.log(`  ${key} x${count}`);
check(issues.numErrors === 0, `the validator found ${issues.numErrors} errors`);

// 2. three.js in Chromium, the page and the GLB served from loopback.
const threeDir = path.join(here, 'node_modules', 'three');
const types = { '.html': 'text/html', '.js': 'text/javascript', '.glb': 'model/gltf-binary' };
const server = http.createServer((request, response) => {
  const url = new URL(request.url, 'http://127.0.0.1');
  let file = null;
  if (url.pathname === '/') {
    file = path.join(here, 'render_glb.html');
  } else if (url.pathname === '/face.glb') {
    file = glbPath;
  } else if (url.pathname.startsWith('/three/')) {
    file = path.join(threeDir, path.normalize(decodeURIComponent(url.pathname.slice('/three/'.length))));
    if (!file.startsWith(threeDir + path.sep)) file = null;
  }
  if (file === null || !fs.existsSync(file) || !fs.statSync(file).isFile()) {
    response.writeHead(404).end();
    return;
  }
  response.writeHead(200, { 'Content-Type': types[path.extname(file)] ?? 'application/octet-stream' });
  fs.createReadStream(file).pipe(response);
});
await new Promise((resolve) => server.listen(0, '127.0.0.1', resolve));

let result;
const browser = await puppeteer.launch({
  executablePath: chromium,
  headless: true,
  // No GPU here: WebGL through ANGLE on SwiftShader, Chromium's software rasterizer.
  args: ['--headless=new', '--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
    '--ignore-gpu-blocklist'],
  timeout: 60000,
});
try {
  const page = await browser.newPage();
  page.on('console', (message) => console.log(`page: ${message.text()}`));
  page.on('pageerror', (error) => console.log(`page error: ${error.message}`));
  await page.goto(`http://127.0.0.1:${server.address().port}/`, { waitUntil: 'load', timeout: 60000 });
  await page.waitForFunction(() => window.mimicResult !== undefined, { timeout: 120000, polling: 200 });
  result = await page.evaluate(() => window.mimicResult);
} finally {
  await browser.close();
  server.close();
}

if (result.error) {
  failures.push(`three.js: ${result.error}`);
} else {
  fs.writeFileSync(pngPath, Buffer.from(result.png.replace(/^data:image\/png;base64,/, ''), 'base64'));
  console.log(
    `three.js r${result.revision} on ${result.gl}: ${result.meshes} meshes with ${result.morphTargets.join('/')} ` +
      `morph targets, clip '${result.clip}' of ${result.duration.toFixed(3)} s, ${result.tracks.length} tracks ` +
      `(${result.tracks.join(', ')}); at ${result.time.toFixed(3)} s the weights add to ` +
      `${result.influence.toFixed(3)}; the face covers ${(100 * result.coverage).toFixed(1)} % of ` +
      `${result.width}x${result.height}, mean brightness ${result.brightness.toFixed(0)}; wrote ${pngPath}`,
  );
  check(result.meshes === primitives, `${result.meshes} meshes for the file's ${primitives} primitives`);
  check(result.morphTargets.every((n) => n === targets), `morph targets ${result.morphTargets} for ${targets}`);
  check(Math.abs(result.duration - duration) < 1e-3, `clip of ${result.duration} s for the file's ${duration}`);
  for (const track of ['morphTargetInfluences', 'position', 'quaternion']) {
    if (track === 'morphTargetInfluences' && targets === 0) continue;
    check(result.tracks.includes(track), `no ${track} track`);
  }
  check(targets === 0 || result.influence > 0, 'the mid-take pose has no morph weight');
  check(result.coverage > 0.1 && result.coverage < 0.9, `the face covers ${result.coverage} of the picture`);
  check(result.brightness > 40, `the face is dark (mean ${result.brightness} of 255): unlit?`);
}
if (failures.length > 0) {
  for (const f of failures) console.log(`FAILED: ${f}`);
  process.exit(1);
}
console.log('web check passed');
