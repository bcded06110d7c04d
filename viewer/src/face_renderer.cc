#include "mimic/viewer/face_renderer.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>
#include <string_view>

#include "gl.h"
#include "mimic/face/eyes.h"

namespace mimic::viewer {
namespace {

// ICT eyeballs are two shells: first a clear coat of 770 vertices whose bulge is the cornea, then
// the eyeball proper, untextured here, so its sclera, iris and pupil are painted by the distance
// from the cornea's axis.
constexpr uint32_t kEyeballCoatVertices = 770;
constexpr float kNotIris = 1000.0f;  // mm off the axis: sclera

enum class Material : uint8_t {
  kSkin,
  kEyeSocket,
  kMouthSocket,
  kGumsTongue,
  kTeeth,
  kEyeball,
  kCornea,
  kEyelashes,
  kHidden,
  kCount,
};
constexpr size_t kMaterialCount = size_t(Material::kCount);

enum class Pattern : int {
  kPlain = 0,
  kEye = 1,    // sclera, iris and pupil by the vertex's distance from the cornea's axis
  kGlass = 2,  // see-through except for the key light's highlight
};

struct MaterialLook {
  std::array<float, 3> srgb;
  float specular;   // Blinn-Phong strength of the key light's highlight
  float shininess;  // Blinn-Phong exponent
  float wrap;       // how far diffuse light wraps past the terminator, a cheap stand-in for scattering
  bool two_sided;   // thin sheets and surfaces seen from inside: light the side facing the camera
  float opacity;    // below 1: drawn after the opaque parts, blended, without writing depth
  Pattern pattern;
};

// Indexed by Material; kHidden is never drawn.
constexpr std::array<MaterialLook, kMaterialCount> kLooks = {{
    {{0.90f, 0.68f, 0.56f}, 0.18f, 24.0f, 0.30f, false, 1.0f, Pattern::kPlain},   // skin
    {{0.80f, 0.50f, 0.46f}, 0.25f, 32.0f, 0.30f, true, 1.0f, Pattern::kPlain},    // eye socket
    {{0.36f, 0.09f, 0.09f}, 0.10f, 16.0f, 0.20f, true, 1.0f, Pattern::kPlain},    // mouth socket
    {{0.80f, 0.40f, 0.40f}, 0.30f, 32.0f, 0.20f, true, 1.0f, Pattern::kPlain},    // gums and tongue
    {{0.93f, 0.91f, 0.84f}, 0.40f, 48.0f, 0.10f, false, 1.0f, Pattern::kPlain},   // teeth
    {{0.92f, 0.90f, 0.87f}, 0.20f, 32.0f, 0.20f, false, 1.0f, Pattern::kEye},     // eyeball
    {{1.00f, 1.00f, 1.00f}, 1.00f, 256.f, 0.00f, false, 0.04f, Pattern::kGlass},  // cornea
    {{0.07f, 0.05f, 0.04f}, 0.05f, 8.0f, 0.00f, true, 0.35f, Pattern::kPlain},    // eyelashes
    {{0.0f, 0.0f, 0.0f}, 0.0f, 1.0f, 0.0f, false, 0.0f, Pattern::kPlain},         // hidden
}};

bool IsBlended(Material m) { return m != Material::kHidden && kLooks[size_t(m)].opacity < 1.0f; }
bool IsOpaque(Material m) { return m != Material::kHidden && kLooks[size_t(m)].opacity >= 1.0f; }

Material MaterialOfPart(std::string_view name) {
  if (name.starts_with("lacrimal_fluid") || name.starts_with("eye_blend") ||
      name.starts_with("eye_occlusion")) {
    return Material::kHidden;
  }
  if (name.starts_with("eye_socket")) return Material::kEyeSocket;
  if (name == "mouth_socket") return Material::kMouthSocket;
  if (name == "gums_tongue") return Material::kGumsTongue;
  if (name.ends_with("_teeth")) return Material::kTeeth;
  if (name.starts_with("eyeball")) return Material::kEyeball;
  if (name.starts_with("eyelashes")) return Material::kEyelashes;
  return Material::kSkin;
}

// Per vertex of an eyeball proper: the distance from the cornea's axis. Unlike an angle about the
// centre it stays right along the pupil, a tube running deep into the eyeball; the back pole that
// it also paints is never seen. Eyeballs too small to fit keep kNotIris.
void PaintEyeball(const face::FaceMesh& mesh, const face::MeshPart& part, std::vector<float>* iris_mm) {
  auto eye = face::FitEyeball(mesh, part, kEyeballCoatVertices);
  if (!eye.ok()) return;
  const auto& p = mesh.rest_positions_mm;
  uint32_t apex = part.first_vertex;
  for (uint32_t v = part.first_vertex; v < part.first_vertex + kEyeballCoatVertices; ++v) {
    if ((p[v] - eye->centre_mm).squaredNorm() > (p[apex] - eye->centre_mm).squaredNorm()) apex = v;
  }
  const Eigen::Vector3f axis = (p[apex] - eye->centre_mm).normalized();
  for (uint32_t v = part.first_vertex + kEyeballCoatVertices; v < part.first_vertex + part.vertex_count;
       ++v) {
    const Eigen::Vector3f d = p[v] - eye->centre_mm;
    (*iris_mm)[v] = (d - d.dot(axis) * axis).norm();
  }
}

float SrgbToLinear(float c) { return std::pow(c, 2.2f); }

constexpr const char* kMeshVertexShader = R"(#version 330 core
layout(location = 0) in vec3 position_mm;
layout(location = 1) in vec3 normal;
layout(location = 2) in float iris_radius_mm;
uniform mat4 view_from_face;
uniform mat4 clip_from_view;
out vec3 view_position;
out vec3 view_normal;
out float iris_mm;
void main() {
  vec4 p = view_from_face * vec4(position_mm, 1.0);
  view_position = p.xyz;
  iris_mm = iris_radius_mm;
  view_normal = mat3(view_from_face) * normal;  // the camera is rigid, so no inverse transpose
  gl_Position = clip_from_view * p;
}
)";

// Lights sit in view space so every view is lit the same way: a warm key from the upper left, a cool
// fill from the right and a rim from behind that outlines the silhouette.
constexpr const char* kMeshFragmentShader = R"(#version 330 core
in vec3 view_position;
in vec3 view_normal;
in float iris_mm;
uniform vec3 albedo;  // linear
uniform float specular;
uniform float shininess;
uniform float wrap;
uniform bool two_sided;
uniform bool flat_normals;  // overlays bring no normals: use the triangle's own
uniform float opacity;
uniform int pattern;  // Pattern
out vec4 colour;

const vec3 kKeyDir = normalize(vec3(-0.45, 0.55, 0.70));
const vec3 kKey = vec3(1.00, 0.95, 0.88);
const vec3 kFillDir = normalize(vec3(0.75, 0.05, 0.45));
const vec3 kFill = vec3(0.30, 0.34, 0.42);
const vec3 kRimDir = normalize(vec3(0.15, 0.45, -0.90));
const vec3 kRim = vec3(0.45, 0.47, 0.55);
// Radii about the cornea's axis; colours linear.
const float kPupilMm = 2.0;
const float kIrisMm = 6.0;
const vec3 kPupil = vec3(0.004);
const vec3 kIrisInner = vec3(0.10, 0.040, 0.014);
const vec3 kIrisOuter = vec3(0.030, 0.014, 0.006);

float Wrapped(vec3 n, vec3 l) { return max((dot(n, l) + wrap) / (1.0 + wrap), 0.0); }

vec3 EyeColour() {
  // Antialiased edges; capped, as the pupil's walls are seen edge-on and their derivatives blow up.
  float blur = min(fwidth(iris_mm), 0.3) + 0.05;
  vec3 iris = mix(kIrisInner, kIrisOuter, smoothstep(kPupilMm, kIrisMm, iris_mm));
  iris = mix(kPupil, iris, smoothstep(kPupilMm - blur, kPupilMm + blur, iris_mm));
  return mix(iris, albedo, smoothstep(kIrisMm - blur, kIrisMm + blur, iris_mm));
}

void main() {
  vec3 v = normalize(-view_position);
  vec3 n = flat_normals ? cross(dFdx(view_position), dFdy(view_position)) : view_normal;
  n = dot(n, n) > 0.0 ? normalize(n) : v;
  if (!flat_normals && two_sided && !gl_FrontFacing) n = -n;
  vec3 sky = mix(vec3(0.05, 0.045, 0.04), vec3(0.09, 0.10, 0.12), n.y * 0.5 + 0.5);
  vec3 diffuse = sky + kKey * Wrapped(n, kKeyDir) + kFill * Wrapped(n, kFillDir);
  float highlight = pow(max(dot(n, normalize(kKeyDir + v)), 0.0), shininess);
  // Normals turned away from the eye on a visible face (a recess, say) get no rim.
  float facing = dot(n, v);
  float rim = facing > 0.0 ? pow(1.0 - facing, 3.0) * max(dot(n, kRimDir) + 0.6, 0.0) : 0.0;
  vec3 base = pattern == 1 ? EyeColour() : albedo;
  vec3 lit = base * (diffuse + rim * kRim) + specular * highlight * kKey;
  float alpha = pattern == 2 ? clamp(opacity + specular * highlight, 0.0, 1.0) : opacity;
  colour = vec4(pow(lit, vec3(1.0 / 2.2)), alpha);
}
)";

constexpr const char* kMarkerVertexShader = R"(#version 330 core
layout(location = 0) in vec3 position_mm;
uniform mat4 view_from_face;
uniform mat4 clip_from_view;
uniform float pixels_per_mm_at_1mm;  // projection scale: a length L at depth d covers L * this / d px
uniform float radius_mm;
const float kLiftMm = 4.0;  // markers stand off the skin; also keeps them from z-fighting it
void main() {
  vec4 p = view_from_face * vec4(position_mm, 1.0);
  p.xyz += normalize(-p.xyz) * kLiftMm;
  gl_Position = clip_from_view * p;
  gl_PointSize = max(3.0, 2.0 * radius_mm * pixels_per_mm_at_1mm / max(-p.z, 1.0));
}
)";

constexpr const char* kMarkerFragmentShader = R"(#version 330 core
uniform vec3 dot_colour;
out vec4 colour;
void main() {
  vec2 d = gl_PointCoord * 2.0 - 1.0;
  float r2 = dot(d, d);
  if (r2 > 1.0) discard;
  colour = vec4(dot_colour * (0.65 + 0.35 * sqrt(1.0 - r2)), 1.0);
}
)";

struct DotLook {
  std::array<float, 3> colour;
  float radius_mm;
};
constexpr DotLook kMarkerDot = {{0.25f, 0.95f, 1.0f}, 2.5f};
constexpr DotLook kCapturedDot = {{1.0f, 0.25f, 0.85f}, 3.5f};

constexpr const char* kLineVertexShader = R"(#version 330 core
layout(location = 0) in vec3 position_mm;
uniform mat4 view_from_face;
uniform mat4 clip_from_view;
// Towards the eye: a segment between two points on the skin cuts under its curve by about a
// millimetre over a marker mesh's edge.
const float kLiftMm = 2.0;
void main() {
  vec4 p = view_from_face * vec4(position_mm, 1.0);
  p.xyz += normalize(-p.xyz) * kLiftMm;
  gl_Position = clip_from_view * p;
}
)";

constexpr const char* kLineFragmentShader = R"(#version 330 core
uniform vec4 line_colour;
out vec4 colour;
void main() { colour = line_colour; }
)";

constexpr std::array<float, 3> kLineColour = {0.55f, 1.0f, 0.55f};
constexpr float kLineOpacity = 0.85f;
constexpr float kHiddenLineOpacity = 0.25f;
static_assert(sizeof(std::array<Eigen::Vector3f, 2>) == 6 * sizeof(float), "segments upload as they are");

// One triangle covering the viewport, from gl_VertexID alone.
constexpr const char* kBackgroundVertexShader = R"(#version 330 core
out float height;
void main() {
  vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2) * 2.0 - 1.0;
  height = p.y * 0.5 + 0.5;
  gl_Position = vec4(p, 0.0, 1.0);
}
)";

constexpr const char* kBackgroundFragmentShader = R"(#version 330 core
in float height;
out vec4 colour;
void main() { colour = vec4(mix(vec3(0.11), vec3(0.24), height), 1.0); }
)";

Result<GLuint> CompileShader(GLenum type, const char* source, const char* what) {
  const GLuint shader = glCreateShader(type);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = GL_FALSE;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok == GL_TRUE) return shader;
  std::string log(1024, '\0');
  GLsizei length = 0;
  glGetShaderInfoLog(shader, GLsizei(log.size()), &length, log.data());
  log.resize(size_t(length));
  glDeleteShader(shader);
  return FailedPrecondition(std::string("viewer: the ") + what + " shader does not compile: " + log);
}

Result<GLuint> LinkProgram(const char* vertex, const char* fragment, const char* what) {
  auto vs = CompileShader(GL_VERTEX_SHADER, vertex, what);
  if (!vs.ok()) return vs.status();
  auto fs = CompileShader(GL_FRAGMENT_SHADER, fragment, what);
  if (!fs.ok()) {
    glDeleteShader(*vs);
    return fs.status();
  }
  const GLuint program = glCreateProgram();
  glAttachShader(program, *vs);
  glAttachShader(program, *fs);
  glLinkProgram(program);
  glDeleteShader(*vs);
  glDeleteShader(*fs);
  GLint ok = GL_FALSE;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (ok == GL_TRUE) return program;
  std::string log(1024, '\0');
  GLsizei length = 0;
  glGetProgramInfoLog(program, GLsizei(log.size()), &length, log.data());
  log.resize(size_t(length));
  glDeleteProgram(program);
  return FailedPrecondition(std::string("viewer: the ") + what + " program does not link: " + log);
}

// A buffer refilled every frame. Growing reallocates; otherwise the old storage is orphaned so the
// driver need not wait for draws still reading it.
struct StreamBuffer {
  GLuint id = 0;
  size_t capacity = 0;

  void Reserve(GLenum target, size_t bytes) {
    glBindBuffer(target, id);
    if (bytes > capacity) {
      capacity = bytes;
    }
    glBufferData(target, GLsizeiptr(capacity), nullptr, GL_STREAM_DRAW);
  }
  void Upload(GLenum target, const void* data, size_t bytes) {
    Reserve(target, bytes);
    glBufferSubData(target, 0, GLsizeiptr(bytes), data);
  }
};

struct Range {
  GLsizei first_index = 0;
  GLsizei index_count = 0;
};

}  // namespace

struct FaceRenderer::Gl {
  uint32_t vertex_count = 0;
  std::array<Range, kMaterialCount> materials{};  // ranges of the static index buffer
  std::array<std::array<float, 3>, kMaterialCount> albedo_linear{};

  GLuint mesh_vao = 0;
  StreamBuffer positions;
  StreamBuffer normals;
  GLuint iris_mm = 0;  // static, PaintEyeball's
  GLuint mesh_indices = 0;

  GLuint overlay_vao = 0;
  StreamBuffer overlay_positions;
  StreamBuffer overlay_indices;

  GLuint marker_vao = 0;
  StreamBuffer marker_positions;

  GLuint line_vao = 0;
  StreamBuffer line_positions;

  GLuint background_vao = 0;  // core profile draws need a VAO even without attributes

  GLuint mesh_program = 0;
  GLint mesh_view_from_face = -1;
  GLint mesh_clip_from_view = -1;
  GLint albedo = -1;
  GLint specular = -1;
  GLint shininess = -1;
  GLint wrap = -1;
  GLint two_sided = -1;
  GLint flat_normals = -1;
  GLint opacity = -1;
  GLint pattern = -1;

  GLuint marker_program = 0;
  GLint marker_view_from_face = -1;
  GLint marker_clip_from_view = -1;
  GLint pixels_per_mm = -1;
  GLint dot_colour = -1;
  GLint dot_radius_mm = -1;

  GLuint line_program = 0;
  GLint line_view_from_face = -1;
  GLint line_clip_from_view = -1;
  GLint line_colour = -1;

  GLuint background_program = 0;

  ~Gl() {
    glDeleteProgram(mesh_program);
    glDeleteProgram(marker_program);
    glDeleteProgram(line_program);
    glDeleteProgram(background_program);
    const GLuint buffers[] = {positions.id,
                              normals.id,
                              iris_mm,
                              mesh_indices,
                              overlay_positions.id,
                              overlay_indices.id,
                              marker_positions.id,
                              line_positions.id};
    glDeleteBuffers(GLsizei(std::size(buffers)), buffers);
    const GLuint arrays[] = {mesh_vao, overlay_vao, marker_vao, line_vao, background_vao};
    glDeleteVertexArrays(GLsizei(std::size(arrays)), arrays);
  }

  void SetMaterial(Material m) const {
    const MaterialLook& look = kLooks[size_t(m)];
    glUniform3fv(albedo, 1, albedo_linear[size_t(m)].data());
    glUniform1f(specular, look.specular);
    glUniform1f(shininess, look.shininess);
    glUniform1f(wrap, look.wrap);
    glUniform1i(two_sided, look.two_sided ? 1 : 0);
    glUniform1f(opacity, look.opacity);
    glUniform1i(pattern, int(look.pattern));
  }

  // The parts `which` picks, with whatever program is bound; `shade` sets their materials.
  void DrawRanges(bool (*which)(Material), bool shade) const {
    glBindVertexArray(mesh_vao);
    for (size_t m = 0; m < kMaterialCount; ++m) {
      if (!which(Material(m)) || materials[m].index_count == 0) continue;
      if (shade) SetMaterial(Material(m));
      glDrawElements(GL_TRIANGLES,
                     materials[m].index_count,
                     GL_UNSIGNED_INT,
                     reinterpret_cast<const void*>(size_t(materials[m].first_index) * sizeof(GLuint)));
    }
  }

  void DrawMuscles(const FaceFrame& frame) {
    size_t vertex_bytes = 0;
    size_t index_bytes = 0;
    for (const auto& m : frame.muscles) {
      vertex_bytes += m.positions_mm.size_bytes();
      index_bytes += m.triangles.size_bytes();
    }
    glBindVertexArray(overlay_vao);
    overlay_positions.Reserve(GL_ARRAY_BUFFER, vertex_bytes);
    overlay_indices.Reserve(GL_ELEMENT_ARRAY_BUFFER, index_bytes);
    size_t vertex_offset = 0;
    size_t index_offset = 0;
    for (const auto& m : frame.muscles) {
      glBufferSubData(GL_ARRAY_BUFFER,
                      GLintptr(vertex_offset),
                      GLsizeiptr(m.positions_mm.size_bytes()),
                      m.positions_mm.data());
      glBufferSubData(GL_ELEMENT_ARRAY_BUFFER,
                      GLintptr(index_offset),
                      GLsizeiptr(m.triangles.size_bytes()),
                      m.triangles.data());
      vertex_offset += m.positions_mm.size_bytes();
      index_offset += m.triangles.size_bytes();
    }

    // Muscles lie under the skin: they get a depth buffer of their own and blend over the image.
    // Highlighted ones go first, so pale ones cover them only where they are nearer.
    glClear(GL_DEPTH_BUFFER_BIT);
    glEnable(GL_BLEND);
    glBlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ZERO, GL_ONE);
    glUniform1i(flat_normals, 1);
    glUniform1f(specular, 0.25f);
    glUniform1f(shininess, 24.0f);
    glUniform1f(wrap, 0.3f);
    glUniform1i(two_sided, 1);
    glUniform1i(pattern, int(Pattern::kPlain));
    for (const bool highlighted : {true, false}) {
      const float yellow[3] = {SrgbToLinear(1.0f), SrgbToLinear(0.86f), SrgbToLinear(0.10f)};
      const float pale[3] = {SrgbToLinear(0.95f), SrgbToLinear(0.80f), SrgbToLinear(0.76f)};
      glUniform3fv(albedo, 1, highlighted ? yellow : pale);
      glUniform1f(opacity, highlighted ? 0.9f : 0.28f);
      vertex_offset = 0;
      index_offset = 0;
      for (const auto& m : frame.muscles) {
        if (m.highlighted == highlighted && !m.triangles.empty()) {
          glDrawElementsBaseVertex(GL_TRIANGLES,
                                   GLsizei(m.triangles.size() * 3),
                                   GL_UNSIGNED_INT,
                                   reinterpret_cast<const void*>(index_offset),
                                   GLint(vertex_offset / sizeof(Eigen::Vector3f)));
        }
        vertex_offset += m.positions_mm.size_bytes();
        index_offset += m.triangles.size_bytes();
      }
    }
    glDisable(GL_BLEND);
    glUniform1i(flat_normals, 0);
  }

  // Lines never write depth, so dots drawn after them stay whole.
  void DrawLines(std::span<const std::array<Eigen::Vector3f, 2>> lines_mm, const Camera& camera) {
    glBindVertexArray(line_vao);
    glUseProgram(line_program);
    glUniformMatrix4fv(line_view_from_face, 1, GL_FALSE, camera.view_from_face().data());
    glUniformMatrix4fv(line_clip_from_view, 1, GL_FALSE, camera.clip_from_view().data());
    line_positions.Upload(GL_ARRAY_BUFFER, lines_mm.data(), lines_mm.size_bytes());
    glEnable(GL_BLEND);
    glBlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ZERO, GL_ONE);
    glDepthMask(GL_FALSE);
    const auto vertices = GLsizei(lines_mm.size() * 2);
    glDepthFunc(GL_GREATER);  // behind the skin: faint
    glUniform4f(line_colour, kLineColour[0], kLineColour[1], kLineColour[2], kHiddenLineOpacity);
    glDrawArrays(GL_LINES, 0, vertices);
    glDepthFunc(GL_LEQUAL);
    glUniform4f(line_colour, kLineColour[0], kLineColour[1], kLineColour[2], kLineOpacity);
    glDrawArrays(GL_LINES, 0, vertices);
    glDepthFunc(GL_LESS);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
  }

  // With the marker program bound.
  void DrawDots(std::span<const Eigen::Vector3f> points_mm, const DotLook& look) {
    if (points_mm.empty()) return;
    marker_positions.Upload(GL_ARRAY_BUFFER, points_mm.data(), points_mm.size_bytes());
    glUniform3fv(dot_colour, 1, look.colour.data());
    glUniform1f(dot_radius_mm, look.radius_mm);
    glDrawArrays(GL_POINTS, 0, GLsizei(points_mm.size()));
  }
};

FaceRenderer::FaceRenderer(std::unique_ptr<Gl> gl) : gl_(std::move(gl)) {}
FaceRenderer::~FaceRenderer() = default;

Result<std::unique_ptr<FaceRenderer>> FaceRenderer::Create(const face::FaceMesh& mesh) {
  const GLubyte* version = glGetString(GL_VERSION);
  if (version == nullptr) return FailedPrecondition("viewer: FaceRenderer needs a current GL context");
  GLint major = 0;
  GLint minor = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &major);
  glGetIntegerv(GL_MINOR_VERSION, &minor);
  if (major * 10 + minor < 33) {
    return FailedPrecondition(std::string("viewer: FaceRenderer needs GL 3.3 core, the context is ") +
                              reinterpret_cast<const char*>(version));
  }

  const auto vertex_count = uint32_t(mesh.rest_positions_mm.size());
  std::vector<Material> vertex_material(vertex_count, Material::kSkin);
  std::vector<float> iris_mm(vertex_count, kNotIris);
  for (const auto& part : mesh.parts) {
    const Material m = MaterialOfPart(part.name);
    const uint32_t end = std::min(vertex_count, part.first_vertex + part.vertex_count);
    for (uint32_t v = part.first_vertex; v < end; ++v) {
      vertex_material[v] =
          m == Material::kEyeball && v - part.first_vertex < kEyeballCoatVertices ? Material::kCornea : m;
    }
    if (m == Material::kEyeball) PaintEyeball(mesh, part, &iris_mm);
  }
  // One static index buffer, triangles grouped by the material of their first corner.
  std::array<std::vector<GLuint>, kMaterialCount> by_material;
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    if (tri[0] >= vertex_count || tri[1] >= vertex_count || tri[2] >= vertex_count) {
      return InvalidArgument("viewer: triangle " + std::to_string(t) + " indexes past the mesh's " +
                             std::to_string(vertex_count) + " vertices");
    }
    by_material[size_t(vertex_material[tri[0]])].insert(
        by_material[size_t(vertex_material[tri[0]])].end(), tri.begin(), tri.end());
  }

  auto gl = std::make_unique<Gl>();
  gl->vertex_count = vertex_count;
  for (size_t m = 0; m < kMaterialCount; ++m) {
    for (size_t c = 0; c < 3; ++c) gl->albedo_linear[m][c] = SrgbToLinear(kLooks[m].srgb[c]);
  }
  auto mesh_program = LinkProgram(kMeshVertexShader, kMeshFragmentShader, "mesh");
  if (!mesh_program.ok()) return mesh_program.status();
  gl->mesh_program = *mesh_program;
  auto marker_program = LinkProgram(kMarkerVertexShader, kMarkerFragmentShader, "marker");
  if (!marker_program.ok()) return marker_program.status();
  gl->marker_program = *marker_program;
  auto background_program = LinkProgram(kBackgroundVertexShader, kBackgroundFragmentShader, "background");
  if (!background_program.ok()) return background_program.status();
  gl->background_program = *background_program;
  auto line_program = LinkProgram(kLineVertexShader, kLineFragmentShader, "line");
  if (!line_program.ok()) return line_program.status();
  gl->line_program = *line_program;

  const GLuint p = gl->mesh_program;
  gl->mesh_view_from_face = glGetUniformLocation(p, "view_from_face");
  gl->mesh_clip_from_view = glGetUniformLocation(p, "clip_from_view");
  gl->albedo = glGetUniformLocation(p, "albedo");
  gl->specular = glGetUniformLocation(p, "specular");
  gl->shininess = glGetUniformLocation(p, "shininess");
  gl->wrap = glGetUniformLocation(p, "wrap");
  gl->two_sided = glGetUniformLocation(p, "two_sided");
  gl->flat_normals = glGetUniformLocation(p, "flat_normals");
  gl->opacity = glGetUniformLocation(p, "opacity");
  gl->pattern = glGetUniformLocation(p, "pattern");
  gl->marker_view_from_face = glGetUniformLocation(gl->marker_program, "view_from_face");
  gl->marker_clip_from_view = glGetUniformLocation(gl->marker_program, "clip_from_view");
  gl->pixels_per_mm = glGetUniformLocation(gl->marker_program, "pixels_per_mm_at_1mm");
  gl->dot_colour = glGetUniformLocation(gl->marker_program, "dot_colour");
  gl->dot_radius_mm = glGetUniformLocation(gl->marker_program, "radius_mm");
  gl->line_view_from_face = glGetUniformLocation(gl->line_program, "view_from_face");
  gl->line_clip_from_view = glGetUniformLocation(gl->line_program, "clip_from_view");
  gl->line_colour = glGetUniformLocation(gl->line_program, "line_colour");

  GLuint buffers[8];
  glGenBuffers(8, buffers);
  gl->positions.id = buffers[0];
  gl->normals.id = buffers[1];
  gl->iris_mm = buffers[2];
  gl->mesh_indices = buffers[3];
  gl->overlay_positions.id = buffers[4];
  gl->overlay_indices.id = buffers[5];
  gl->marker_positions.id = buffers[6];
  gl->line_positions.id = buffers[7];
  GLuint arrays[5];
  glGenVertexArrays(5, arrays);
  gl->mesh_vao = arrays[0];
  gl->overlay_vao = arrays[1];
  gl->marker_vao = arrays[2];
  gl->line_vao = arrays[3];
  gl->background_vao = arrays[4];

  const auto position_attribute = [](GLuint index, GLuint buffer) {
    glBindBuffer(GL_ARRAY_BUFFER, buffer);
    glEnableVertexAttribArray(index);
    glVertexAttribPointer(index, 3, GL_FLOAT, GL_FALSE, sizeof(Eigen::Vector3f), nullptr);
  };
  glBindVertexArray(gl->mesh_vao);
  gl->positions.Reserve(GL_ARRAY_BUFFER, vertex_count * sizeof(Eigen::Vector3f));
  position_attribute(0, gl->positions.id);
  gl->normals.Reserve(GL_ARRAY_BUFFER, vertex_count * sizeof(Eigen::Vector3f));
  position_attribute(1, gl->normals.id);
  glBindBuffer(GL_ARRAY_BUFFER, gl->iris_mm);
  glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(iris_mm.size() * sizeof(float)), iris_mm.data(), GL_STATIC_DRAW);
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 1, GL_FLOAT, GL_FALSE, sizeof(float), nullptr);
  std::vector<GLuint> indices;
  indices.reserve(mesh.triangles.size() * 3);
  for (size_t m = 0; m < kMaterialCount; ++m) {
    gl->materials[m] = {GLsizei(indices.size()), GLsizei(by_material[m].size())};
    indices.insert(indices.end(), by_material[m].begin(), by_material[m].end());
  }
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, gl->mesh_indices);
  glBufferData(
      GL_ELEMENT_ARRAY_BUFFER, GLsizeiptr(indices.size() * sizeof(GLuint)), indices.data(), GL_STATIC_DRAW);

  glBindVertexArray(gl->overlay_vao);
  position_attribute(0, gl->overlay_positions.id);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, gl->overlay_indices.id);
  glBindVertexArray(gl->marker_vao);
  position_attribute(0, gl->marker_positions.id);
  glBindVertexArray(gl->line_vao);
  position_attribute(0, gl->line_positions.id);
  glBindVertexArray(0);

  if (const GLenum error = glGetError(); error != GL_NO_ERROR) {
    return FailedPrecondition("viewer: GL error " + std::to_string(error) + " while uploading the mesh");
  }
  return std::unique_ptr<FaceRenderer>(new FaceRenderer(std::move(gl)));
}

void FaceRenderer::Draw(const FaceFrame& frame, const Camera& camera, int width, int height) {
  Gl& gl = *gl_;
  const bool head = !frame.positions_mm.empty();
  const size_t bytes = size_t(gl.vertex_count) * sizeof(Eigen::Vector3f);
  assert(head ? frame.positions_mm.size() == gl.vertex_count && frame.normals.size() == gl.vertex_count
              : frame.normals.empty());
  const bool dots = !frame.markers_mm.empty() || !frame.captured_markers_mm.empty();
  const bool lines = !frame.lines_mm.empty();

  glViewport(0, 0, width, height);
  glDisable(GL_CULL_FACE);
  glDisable(GL_BLEND);
  glDepthMask(GL_TRUE);
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  glClear(GL_DEPTH_BUFFER_BIT);

  glDisable(GL_DEPTH_TEST);
  glUseProgram(gl.background_program);
  glBindVertexArray(gl.background_vao);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);

  glUseProgram(gl.mesh_program);
  glUniformMatrix4fv(gl.mesh_view_from_face, 1, GL_FALSE, camera.view_from_face().data());
  glUniformMatrix4fv(gl.mesh_clip_from_view, 1, GL_FALSE, camera.clip_from_view().data());
  glUniform1i(gl.flat_normals, 0);
  if (head) {
    glBindVertexArray(gl.mesh_vao);
    gl.positions.Upload(GL_ARRAY_BUFFER, frame.positions_mm.data(), bytes);
    gl.normals.Upload(GL_ARRAY_BUFFER, frame.normals.data(), bytes);
    gl.DrawRanges(IsOpaque, true);
    // See-through parts over the opaque ones, leaving depth as the opaque parts laid it.
    glEnable(GL_BLEND);
    glBlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ZERO, GL_ONE);
    glDepthMask(GL_FALSE);
    gl.DrawRanges(IsBlended, true);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
  }

  if (!frame.muscles.empty()) {
    gl.DrawMuscles(frame);
    if (dots || lines) {
      // Lines and markers are hidden by the skin only, not by the muscles: lay the skin's depth
      // again.
      glClear(GL_DEPTH_BUFFER_BIT);
      if (head) {
        glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
        gl.DrawRanges(IsOpaque, false);
        glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
      }
    }
  }

  if (lines) gl.DrawLines(frame.lines_mm, camera);
  if (dots) {
    glBindVertexArray(gl.marker_vao);
    glUseProgram(gl.marker_program);
    glUniformMatrix4fv(gl.marker_view_from_face, 1, GL_FALSE, camera.view_from_face().data());
    glUniformMatrix4fv(gl.marker_clip_from_view, 1, GL_FALSE, camera.clip_from_view().data());
    glUniform1f(gl.pixels_per_mm, camera.clip_from_view()(1, 1) * float(height) * 0.5f);
    glEnable(GL_PROGRAM_POINT_SIZE);
    // Captured dots leave depth alone, so the markers' dots cover them wherever the two meet.
    glDepthMask(GL_FALSE);
    gl.DrawDots(frame.captured_markers_mm, kCapturedDot);
    glDepthMask(GL_TRUE);
    gl.DrawDots(frame.markers_mm, kMarkerDot);
  }
  glBindVertexArray(0);
}

}  // namespace mimic::viewer
