#!/usr/bin/env bash
# The ctest web_gltf_export: a GLB from a short simulated take (mimic simulate, clean, export),
# checked by check_glb.mjs. Usage: run_export_test.sh MIMIC WORK_DIR. Without node, Chromium or
# tests/web/node_modules (scripts/setup-deps installs them) it skips (exit 77), unless CI is set:
# then it fails.
set -euo pipefail
mimic="$1"
work="$2"
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
chromium="${MIMIC_CHROMIUM:-$(command -v chromium || command -v chromium-browser || true)}"

missing=()
command -v node >/dev/null || missing+=(node)
[ -n "$chromium" ] && [ -x "$chromium" ] || missing+=(chromium)
[ -f "$here/node_modules/.package-lock.json" ] || missing+=("tests/web/node_modules (npm ci)")
if [ ${#missing[@]} -gt 0 ]; then
  if [ -n "${CI:-}" ]; then
    echo "web_gltf_export: missing ${missing[*]}, and CI is set: failing (scripts/setup-deps installs them)"
    exit 1
  fi
  echo "web_gltf_export: skipped: missing ${missing[*]} (scripts/setup-deps installs them)"
  exit 77
fi

rm -rf "$work"
mkdir -p "$work"
"$mimic" simulate --out "$work/sim" --seconds 3 --seed 3 >/dev/null
"$mimic" clean "$work/sim/raw.c3d" --template "$work/sim/template.csv" --out "$work/clean.c3d" >/dev/null
"$mimic" export "$work/clean.c3d" --template "$work/sim/template.csv" \
  --markerset "$root/assets/face/ict/markerset.json" --out "$work/face.glb"
node "$here/check_glb.mjs" "$work/face.glb" "$work/face.png" "$chromium"
