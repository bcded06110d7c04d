#include "mimic/face/obj_mesh.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <iterator>

namespace mimic::face {
namespace {

constexpr size_t kMaxPolygonVertices = 64;

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r'; }

// Splits a line into whitespace-separated fields without allocating.
class Fields {
 public:
  explicit Fields(std::string_view line) : rest_(line) {}
  bool Next(std::string_view* field) {
    while (!rest_.empty() && IsSpace(rest_.front())) rest_.remove_prefix(1);
    if (rest_.empty()) return false;
    size_t n = 0;
    while (n < rest_.size() && !IsSpace(rest_[n])) ++n;
    *field = rest_.substr(0, n);
    rest_.remove_prefix(n);
    return true;
  }

 private:
  std::string_view rest_;
};

bool ParseFloat(std::string_view s, float* out) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(*out);
}

bool ParseIndex(std::string_view s, long* out) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

class ObjParser {
 public:
  explicit ObjParser(std::string_view source) : source_(source) {}

  Result<ObjMesh> Parse(std::string_view text) {
    size_t line_number = 0;
    while (!text.empty()) {
      ++line_number;
      const size_t end = std::min(text.find('\n'), text.size());
      const std::string_view line = text.substr(0, end);
      text.remove_prefix(std::min(end + 1, text.size()));
      Status s = ParseLine(line);
      if (!s.ok()) return Status(s.code(), source_ + ":" + std::to_string(line_number) + ": " + s.message());
    }
    if (mesh_.triangle_uvs.size() != mesh_.triangles.size()) mesh_.triangle_uvs.clear();
    return std::move(mesh_);
  }

 private:
  Status ParseLine(std::string_view line) {
    Fields fields(line);
    std::string_view keyword;
    if (!fields.Next(&keyword) || keyword.front() == '#') return Status::Ok();
    if (keyword == "v")
      return ParseVector<3>(fields, &mesh_.positions, "vertex needs three finite coordinates");
    if (keyword == "vt")
      return ParseVector<2>(fields, &mesh_.uvs, "texture coordinate needs two finite values");
    if (keyword == "f") return ParseFace(fields);
    if (keyword == "usemtl") {
      std::string_view name;
      if (!fields.Next(&name)) return DataLoss("usemtl without a material name");
      const auto it = std::find(mesh_.materials.begin(), mesh_.materials.end(), name);
      current_material_ = uint16_t(it - mesh_.materials.begin());
      if (it == mesh_.materials.end()) {
        if (mesh_.materials.size() >= 65535) return DataLoss("more than 65535 materials");
        mesh_.materials.emplace_back(name);
      }
      return Status::Ok();
    }
    // Normals are recomputed from the surface; groups, smoothing and libraries carry nothing the
    // face needs.
    return Status::Ok();
  }

  // Reads N finite numbers into a new element of `out`; trailing values (w, vt's third) are ignored.
  template <int N>
  static Status ParseVector(Fields& fields, std::vector<Eigen::Matrix<float, N, 1>>* out, const char* what) {
    Eigen::Matrix<float, N, 1> v;
    for (int k = 0; k < N; ++k) {
      std::string_view f;
      if (!fields.Next(&f) || !ParseFloat(f, &v[k])) return DataLoss(what);
    }
    out->push_back(v);
    return Status::Ok();
  }

  // OBJ indices are 1-based, negative ones count back from the last element defined so far.
  static bool Resolve(long index, size_t count, uint32_t* out) {
    if (index > 0 && size_t(index) <= count) {
      *out = uint32_t(index - 1);
      return true;
    }
    if (index < 0 && index >= -long(count)) {
      *out = uint32_t(long(count) + index);
      return true;
    }
    return false;
  }

  Status ParseFace(Fields& fields) {
    corner_positions_.clear();
    corner_uvs_.clear();
    std::string_view corner;
    while (fields.Next(&corner)) {
      if (corner_positions_.size() == kMaxPolygonVertices) {
        return DataLoss("face has more than " + std::to_string(kMaxPolygonVertices) + " corners");
      }
      const size_t slash = corner.find('/');
      long index = 0;
      uint32_t position = 0;
      if (!ParseIndex(corner.substr(0, slash), &index) ||
          !Resolve(index, mesh_.positions.size(), &position)) {
        return DataLoss("face corner '" + std::string(corner) + "' names no vertex defined so far (" +
                        std::to_string(mesh_.positions.size()) + " defined)");
      }
      corner_positions_.push_back(position);
      if (slash != std::string_view::npos) {
        const std::string_view rest = corner.substr(slash + 1);
        const std::string_view uv_text = rest.substr(0, rest.find('/'));
        uint32_t uv = 0;
        if (!uv_text.empty()) {
          if (!ParseIndex(uv_text, &index) || !Resolve(index, mesh_.uvs.size(), &uv)) {
            return DataLoss("face corner '" + std::string(corner) +
                            "' names no texture coordinate defined so far");
          }
          corner_uvs_.push_back(uv);
        }
      }
    }
    if (corner_positions_.size() < 3) return DataLoss("face has fewer than three corners");
    const bool has_uvs = corner_uvs_.size() == corner_positions_.size();
    if (mesh_.materials.empty()) mesh_.materials.emplace_back("default");
    // Fan triangulation: the faces of scanned and sculpted heads are convex quads and triangles.
    for (size_t i = 1; i + 1 < corner_positions_.size(); ++i) {
      mesh_.triangles.push_back({corner_positions_[0], corner_positions_[i], corner_positions_[i + 1]});
      if (has_uvs) mesh_.triangle_uvs.push_back({corner_uvs_[0], corner_uvs_[i], corner_uvs_[i + 1]});
      mesh_.triangle_materials.push_back(current_material_);
    }
    ++mesh_.polygon_count;
    return Status::Ok();
  }

  std::string source_;
  ObjMesh mesh_;
  uint16_t current_material_ = 0;
  std::vector<uint32_t> corner_positions_, corner_uvs_;
};

}  // namespace

Result<ObjMesh> ParseObj(std::string_view text, std::string_view source_name) {
  return ObjParser(source_name).Parse(text);
}

Result<ObjMesh> ReadObj(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound(path.string() + ": cannot open");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return IoError(path.string() + ": read failed");
  return ParseObj(text, path.string());
}

}  // namespace mimic::face
