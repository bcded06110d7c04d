#include "mimic/face/rig.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "mimic/face/triangle_queries.h"

namespace mimic::face {
namespace {

constexpr float kDegToRad = std::numbers::pi_v<float> / 180.0f;

std::string ForSide(std::string pattern, MuscleSide side) {
  const auto at = pattern.find("{side}");
  if (at != std::string::npos) pattern.replace(at, 6, side == MuscleSide::kRight ? "r" : "l");
  return pattern;
}

Result<const MeshPart*> RequirePart(const FaceMesh& mesh, const std::string& name, std::string_view entry) {
  const MeshPart* part = mesh.FindPart(name);
  if (part == nullptr) {
    return InvalidArgument("rig " + std::string(entry) + ": the mesh has no part '" + name + "'");
  }
  return part;
}

// Full strength out to `full_mm`, then linear down to zero at `radius_mm`.
float Falloff(float distance_mm, float full_mm, float radius_mm) {
  if (distance_mm <= full_mm) return 1.0f;
  return std::max(0.0f, (radius_mm - distance_mm) / (radius_mm - full_mm));
}

bool Compatible(LipSide a, LipSide b) { return a == LipSide::kNone || b == LipSide::kNone || a == b; }

// Whether a vertex on lip side `side` may hang on triangle `t` of `m`: none of its corners is on the
// other lip.
bool Reachable(const Muscle& m, const std::array<uint32_t, 3>& t, LipSide side) {
  for (uint32_t v : t) {
    if (!Compatible(side, m.lip_side[v])) return false;
  }
  return true;
}

// The closest point on `m` that a vertex on lip side `side` may attach to.
SurfacePoint ClosestOnMuscle(const Muscle& m, const Eigen::Vector3f& p, LipSide side) {
  SurfacePoint best;
  for (uint32_t t = 0; t < m.triangles.size(); ++t) {
    const auto& tri = m.triangles[t];
    if (!Reachable(m, tri, side)) continue;
    const Eigen::Vector3f bc =
        ClosestPointBarycentric(p, m.rest_mm[tri[0]], m.rest_mm[tri[1]], m.rest_mm[tri[2]]);
    const float d =
        (bc.x() * m.rest_mm[tri[0]] + bc.y() * m.rest_mm[tri[1]] + bc.z() * m.rest_mm[tri[2]] - p).norm();
    if (d < best.distance) best = {t, bc, d};
  }
  return best;
}

Eigen::Vector3f Interpolate(const std::vector<Eigen::Vector3f>& values,
                            const std::array<uint32_t, 3>& t,
                            const Eigen::Vector3f& bc) {
  return bc.x() * values[t[0]] + bc.y() * values[t[1]] + bc.z() * values[t[2]];
}

struct SkinSurface {
  const FaceMesh& mesh;
  const std::vector<Eigen::Vector3f>& normals;
  const std::vector<std::array<uint32_t, 3>>& triangles;
  TriangleGrid grid;
};

// A skin point farther than this from the skin is a typo in the rig, not a point to project.
constexpr float kMaxSkinPointOffSkinMm = 15.0f;

// Builds one muscle sheet: the rows of skin points, refined `subdivisions` times, each point put on
// the skin and sunk `offset_mm` along the skin normal.
Result<Muscle> BuildMuscle(const MuscleDefinition& def, const SkinSurface& skin, const FaceRig& rig) {
  Muscle m;
  m.name = def.name;
  m.side = def.side;
  m.driving = def.driving;
  m.influence_mm = def.influence_mm;
  m.full_influence_mm = def.full_influence_mm;
  m.offset_mm = def.offset_mm;
  const int scale = 1 << def.subdivisions;
  const int rows0 = int(def.skin_points_mm.size());
  const int cols0 = int(def.skin_points_mm.front().size());
  const int rows = (rows0 - 1) * scale + 1;
  const int cols = def.closed ? cols0 * scale : (cols0 - 1) * scale + 1;
  if (def.closed && cols0 < 3) {
    return InvalidArgument("rig muscle '" + def.name + "': a closed muscle needs rows of at least 3 points");
  }
  // Bilinear in the grid of skin points; the refined grid has `scale` steps per original one.
  auto grid_point = [&](int r, int c) {
    const int r0 = std::min(r / scale, rows0 - 2);
    const int c0 = def.closed ? (c / scale) % cols0 : std::min(c / scale, cols0 - 2);
    const int c1 = def.closed ? (c0 + 1) % cols0 : c0 + 1;
    const float u = float(r - r0 * scale) / float(scale);
    const float v = float(def.closed ? c % scale : c - c0 * scale) / float(scale);
    const auto& p = def.skin_points_mm;
    return Eigen::Vector3f((1 - u) * (1 - v) * p[r0][c0] + (1 - u) * v * p[r0][c1] +
                           u * (1 - v) * p[r0 + 1][c0] + u * v * p[r0 + 1][c1]);
  };
  const auto& weights = def.contraction.row_weights;
  auto row_weight = [&](int r) {
    const float t = float(r) / float(rows - 1);
    if (weights.empty()) return t;
    const float f = t * float(rows0 - 1);
    const int i = std::min(int(f), rows0 - 2);
    return weights[i] + (f - float(i)) * (weights[i + 1] - weights[i]);
  };
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const Eigen::Vector3f wanted = grid_point(r, c);
      const SurfacePoint on_skin = skin.grid.Closest(wanted);
      if (!on_skin.found() || on_skin.distance > kMaxSkinPointOffSkinMm) {
        return InvalidArgument("rig muscle '" + def.name + "': skin point row " + std::to_string(r / scale) +
                               " is " + (on_skin.found() ? std::to_string(on_skin.distance) : "infinitely") +
                               " mm from the skin; skin points must lie on the face");
      }
      const auto& tri = skin.triangles[on_skin.triangle];
      const Eigen::Vector3f surface = Interpolate(skin.mesh.rest_positions_mm, tri, on_skin.barycentric);
      const Eigen::Vector3f normal = Interpolate(skin.normals, tri, on_skin.barycentric).normalized();
      const Eigen::Vector3f p = surface - def.offset_mm * normal;
      m.rest_mm.push_back(p);
      m.lip_side.push_back(rig.LipSideOf(surface));
      const float w = row_weight(r);
      const auto& k = def.contraction;
      // Linear muscles bulge most in the middle of their belly, sphincters as much as they squeeze.
      const float belly = k.kind == ContractionKind::kLinear
                              ? std::sin(std::numbers::pi_v<float> * float(r) / float(rows - 1))
                              : std::abs(w);
      const bool rotates = def.name == kJawName;  // the jaw turns on its hinge instead of pulling
      Eigen::Vector3f pull = Eigen::Vector3f::Zero();
      if (!rotates && k.kind == ContractionKind::kLinear) {
        pull = w * k.pull_mm * (k.origin_mm - p).normalized();
      } else if (!rotates) {
        pull = w * (k.squeeze.cwiseProduct(k.centre_mm - p) + k.protrude_mm * Eigen::Vector3f::UnitZ());
      }
      m.pull_mm.push_back(pull + k.bulge_mm * belly * normal);
      m.bulge_mm.push_back(def.bulge_mm * belly * normal);
    }
  }
  auto index = [&](int r, int c) { return uint32_t(r * cols + (c % cols)); };
  for (int r = 0; r + 1 < rows; ++r) {
    for (int c = 0; c + (def.closed ? 0 : 1) < cols; ++c) {
      m.triangles.push_back({index(r, c), index(r, c + 1), index(r + 1, c + 1)});
      m.triangles.push_back({index(r, c), index(r + 1, c + 1), index(r + 1, c)});
    }
  }
  return m;
}

Eigen::AlignedBox3f Bounds(const Muscle& m) {
  Eigen::AlignedBox3f box;
  for (const auto& p : m.rest_mm) box.extend(p);
  return box;
}

// The skin map over one frame's muscle deltas: per skin vertex, the sum of its packed weights times
// the deltas (padded to four lanes), scaled by its row's scale, added to its position. The
// frame's cost is this loop, so it also has an AVX2/FMA form, chosen at run time where the
// processor has it (two weights per instruction); both give the same sums up to rounding.
struct PackedSkinMap {
  const uint32_t* packed;
  const uint32_t* row_offsets;
  const float* row_scales;
  const uint32_t* vertices;
  size_t rows;
};

float PackedWeight(uint32_t entry) { return float(int16_t(entry >> 16)); }

void ApplySkinMapPortable(const PackedSkinMap& map,
                          const Eigen::Vector4f* delta,
                          Eigen::Vector3f* positions) {
  for (size_t i = 0; i < map.rows; ++i) {
    // Two sums so the additions overlap.
    Eigen::Vector4f d0 = Eigen::Vector4f::Zero(), d1 = Eigen::Vector4f::Zero();
    uint32_t k = map.row_offsets[i];
    const uint32_t end = map.row_offsets[i + 1];
    for (; k + 1 < end; k += 2) {
      const uint32_t a = map.packed[k], b = map.packed[k + 1];
      d0 += PackedWeight(a) * delta[a & 0xFFFFu];
      d1 += PackedWeight(b) * delta[b & 0xFFFFu];
    }
    if (k < end) d0 += PackedWeight(map.packed[k]) * delta[map.packed[k] & 0xFFFFu];
    positions[map.vertices[i]] += map.row_scales[i] * (d0 + d1).head<3>();
  }
}

#if defined(__x86_64__)
__attribute__((target("avx2,fma"))) inline __m256 TwoDeltas(const float* d, uint32_t a, uint32_t b) {
  return _mm256_insertf128_ps(
      _mm256_castps128_ps256(_mm_loadu_ps(d + 4 * (a & 0xFFFFu))), _mm_loadu_ps(d + 4 * (b & 0xFFFFu)), 1);
}

__attribute__((target("avx2,fma"))) void ApplySkinMapAvx2(const PackedSkinMap& map,
                                                          const Eigen::Vector4f* delta,
                                                          Eigen::Vector3f* positions) {
  const float* d = delta->data();
  // Which of four weights fills each lane: the first two for one register, the last two for the other.
  const __m256i first_pair = _mm256_setr_epi32(0, 0, 0, 0, 1, 1, 1, 1);
  const __m256i second_pair = _mm256_setr_epi32(2, 2, 2, 2, 3, 3, 3, 3);
  for (size_t i = 0; i < map.rows; ++i) {
    __m256 s0 = _mm256_setzero_ps(), s1 = _mm256_setzero_ps();
    uint32_t k = map.row_offsets[i];
    const uint32_t end = map.row_offsets[i + 1];
    for (; k + 3 < end; k += 4) {
      const uint32_t* e = map.packed + k;
      // Four weights at once: the high halves, sign-extended, as floats.
      const __m128i entries = _mm_loadu_si128(reinterpret_cast<const __m128i*>(e));
      const __m256 weights = _mm256_castps128_ps256(_mm_cvtepi32_ps(_mm_srai_epi32(entries, 16)));
      s0 = _mm256_fmadd_ps(_mm256_permutevar8x32_ps(weights, first_pair), TwoDeltas(d, e[0], e[1]), s0);
      s1 = _mm256_fmadd_ps(_mm256_permutevar8x32_ps(weights, second_pair), TwoDeltas(d, e[2], e[3]), s1);
    }
    const __m256 s = _mm256_add_ps(s0, s1);
    __m128 sum = _mm_add_ps(_mm256_castps256_ps128(s), _mm256_extractf128_ps(s, 1));
    for (; k < end; ++k) {
      sum = _mm_fmadd_ps(
          _mm_set1_ps(PackedWeight(map.packed[k])), _mm_loadu_ps(d + 4 * (map.packed[k] & 0xFFFFu)), sum);
    }
    alignas(16) float out[4];
    _mm_store_ps(out, _mm_mul_ps(sum, _mm_set1_ps(map.row_scales[i])));
    positions[map.vertices[i]] += Eigen::Vector3f(out[0], out[1], out[2]);
  }
}
#endif

void ApplySkinMap(const PackedSkinMap& map, const Eigen::Vector4f* delta, Eigen::Vector3f* positions) {
#if defined(__x86_64__)
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  if (avx2) return ApplySkinMapAvx2(map, delta, positions);
#endif
  ApplySkinMapPortable(map, delta, positions);
}

}  // namespace

std::optional<uint32_t> FaceRig::FindMuscle(std::string_view name) const {
  for (uint32_t i = 0; i < muscles_.size(); ++i) {
    if (muscles_[i].name == name) return i;
  }
  return std::nullopt;
}

std::vector<uint32_t> FaceRig::FindMuscles(std::string_view name) const {
  if (auto m = FindMuscle(name)) return {*m};
  std::vector<uint32_t> sides;
  for (const char* side : {"_l", "_r"}) {
    if (auto sided = FindMuscle(std::string(name) + side)) sides.push_back(*sided);
  }
  return sides;
}

float FaceRig::LipLineY(float x_mm) const {
  const auto& line = definition_.lips.line_xy_mm;
  const float x = std::clamp(x_mm, line.front().x(), line.back().x());
  size_t i = 1;
  while (i + 1 < line.size() && line[i].x() < x) ++i;
  const float u = (x - line[i - 1].x()) / (line[i].x() - line[i - 1].x());
  return line[i - 1].y() + u * (line[i].y() - line[i - 1].y());
}

LipSide FaceRig::LipSideOf(const Eigen::Vector3f& p) const {
  const LipMarks& lips = definition_.lips;
  if (std::abs(p.x()) > lips.half_width_mm || p.z() < lips.min_z_mm) return LipSide::kNone;
  const float line_y = LipLineY(p.x());
  if (p.y() > line_y + lips.above_mm || p.y() < line_y - lips.below_mm) return LipSide::kNone;
  return p.y() > line_y ? LipSide::kUpper : LipSide::kLower;
}

Result<FaceRig> FaceRig::Build(const FaceMesh& mesh, const RigDefinition& definition) {
  FaceRig rig;
  rig.mesh_ = &mesh;
  rig.definition_ = definition;
  const auto& rest = mesh.rest_positions_mm;

  std::vector<const MeshPart*> skin_parts;
  for (const auto& name : definition.skin_parts) {
    auto part = RequirePart(mesh, name, "skin_parts");
    if (!part.ok()) return part.status();
    skin_parts.push_back(part.value());
  }
  std::vector<Eigen::Vector3f> normals;
  ComputeVertexNormals(rest, mesh.triangles, &normals);
  // Muscles are built under the outer skin, the first skin part.
  std::vector<std::array<uint32_t, 3>> outer;
  for (const auto& t : mesh.triangles) {
    if (skin_parts.front()->Contains(t[0]) && skin_parts.front()->Contains(t[1]) &&
        skin_parts.front()->Contains(t[2])) {
      outer.push_back(t);
    }
  }
  const SkinSurface skin{mesh, normals, outer, TriangleGrid(rest, outer, 8.0f)};

  std::vector<const MuscleDefinition*> defs{&definition.jaw.muscle};
  for (const auto& m : definition.muscles) defs.push_back(&m);
  for (const MuscleDefinition* def : defs) {
    auto muscle = BuildMuscle(*def, skin, rig);
    if (!muscle.ok()) return muscle.status();
    rig.muscles_.push_back(std::move(muscle.value()));
  }
  rig.muscles_.front().rigid = true;

  // Anchors of each muscle's vertices on the muscles that pull it.
  for (uint32_t a = 0; a < rig.muscles_.size(); ++a) {
    for (const auto& name : defs[a]->connections) {
      const uint32_t b = *rig.FindMuscle(name);
      Muscle& pulled = rig.muscles_[b];
      const Muscle& puller = rig.muscles_[a];
      pulled.pulled_by.push_back(a);
      auto& anchors = pulled.anchors.emplace_back(pulled.rest_mm.size());
      for (uint32_t v = 0; v < pulled.rest_mm.size(); ++v) {
        const SurfacePoint sp = ClosestOnMuscle(puller, pulled.rest_mm[v], pulled.lip_side[v]);
        if (!sp.found()) continue;
        anchors[v] = {sp.triangle,
                      sp.barycentric,
                      sp.distance,
                      Falloff(sp.distance, puller.full_influence_mm, puller.influence_mm)};
      }
    }
  }

  // Vertices the jaw carries.
  std::vector<float> jaw_weight(rest.size(), 0.0f);
  for (const auto& name : definition.jaw.rigid_parts) {
    auto part = RequirePart(mesh, name, "jaw.rigid.parts");
    if (!part.ok()) return part.status();
    for (uint32_t v = 0; v < part.value()->vertex_count; ++v)
      jaw_weight[part.value()->first_vertex + v] = 1.0f;
  }
  for (const auto& [first, last] : definition.jaw.rigid_vertex_ranges) {
    if (last >= rest.size()) {
      return InvalidArgument("rig jaw.rigid.vertex_ranges: [" + std::to_string(first) + ", " +
                             std::to_string(last) + "] runs past the mesh's " + std::to_string(rest.size()) +
                             " vertices");
    }
    for (uint32_t v = first; v <= last; ++v) jaw_weight[v] = 1.0f;
  }
  if (definition.jaw.blend_rings > 0) {
    // Rings of neighbours of the painted vertices blend linearly into the skull, within the parts
    // the painted ranges touch, so the gums do not tear where the jaw lets go.
    std::vector<uint8_t> in_ranges(rest.size(), 0);
    for (const auto& [first, last] : definition.jaw.rigid_vertex_ranges) {
      for (const auto& part : mesh.parts) {
        if (part.Contains(first)) std::fill_n(in_ranges.begin() + part.first_vertex, part.vertex_count, 1);
      }
    }
    for (int ring = 1; ring <= definition.jaw.blend_rings; ++ring) {
      const float w = 1.0f - float(ring) / float(definition.jaw.blend_rings + 1);
      std::vector<float> next = jaw_weight;
      for (const auto& t : mesh.triangles) {
        for (int i = 0; i < 3; ++i) {
          for (int j = 0; j < 3; ++j) {
            const uint32_t from = t[i], to = t[j];
            if (in_ranges[to] && jaw_weight[to] == 0.0f && jaw_weight[from] > w)
              next[to] = std::max(next[to], w);
          }
        }
      }
      jaw_weight = std::move(next);
    }
  }
  for (uint32_t v = 0; v < rest.size(); ++v) {
    if (jaw_weight[v] > 0.0f) rig.jaw_bound_.emplace_back(v, jaw_weight[v]);
  }

  // Skin attachment: each skin vertex takes the muscle point its cylindrical projection hits (the
  // nearest hit), else the closest muscle point, never across the lips.
  std::vector<Eigen::AlignedBox3f> boxes;
  for (const auto& m : rig.muscles_) boxes.push_back(Bounds(m));
  for (const MeshPart* part : skin_parts) {
    for (uint32_t v = part->first_vertex; v < part->first_vertex + part->vertex_count; ++v) {
      if (jaw_weight[v] > 0.0f) continue;
      const Eigen::Vector3f& p = rest[v];
      const LipSide side = rig.LipSideOf(p);
      Eigen::Vector3f towards_axis(-p.x(), 0.0f, definition.projection_axis_z_mm - p.z());
      const bool on_axis = !(towards_axis.norm() > 1e-4f);
      towards_axis = on_axis ? Eigen::Vector3f(0, 0, -1) : Eigen::Vector3f(towards_axis.normalized());
      SkinAttachment best_hit, best_closest;
      float best_hit_s = std::numeric_limits<float>::infinity();
      float best_closest_d = std::numeric_limits<float>::infinity();
      for (uint32_t mi = 0; mi < rig.muscles_.size(); ++mi) {
        const Muscle& m = rig.muscles_[mi];
        const float reach = m.influence_mm + m.offset_mm;
        if (boxes[mi].exteriorDistance(p) > reach) continue;
        for (uint32_t t = 0; t < m.triangles.size(); ++t) {
          const auto& tri = m.triangles[t];
          if (!Reachable(m, tri, side)) continue;
          Eigen::Vector3f bc;
          float s;
          if (LineTriangle(
                  p, towards_axis, m.rest_mm[tri[0]], m.rest_mm[tri[1]], m.rest_mm[tri[2]], &bc, &s) &&
              std::abs(s) < best_hit_s) {
            const float w =
                Falloff(std::max(0.0f, std::abs(s) - m.offset_mm), m.full_influence_mm, m.influence_mm);
            if (w > 0.0f) {
              best_hit_s = std::abs(s);
              best_hit = {v, mi, {t, bc, std::abs(s), w}, true};
            }
          }
        }
        const SurfacePoint sp = ClosestOnMuscle(m, p, side);
        if (sp.found() && sp.distance < best_closest_d) {
          const float w =
              Falloff(std::max(0.0f, sp.distance - m.offset_mm), m.full_influence_mm, m.influence_mm);
          if (w > 0.0f) {
            best_closest_d = sp.distance;
            best_closest = {v, mi, {sp.triangle, sp.barycentric, sp.distance, w}, false};
          }
        }
      }
      if (best_hit.projected) {
        rig.skin_.push_back(best_hit);
      } else if (best_closest.anchor.weight > 0.0f) {
        rig.skin_.push_back(best_closest);
      }
    }
  }

  // The skin's displacement map: the attachments, then the smoothing passes applied to the map
  // itself (the smoothing is linear in the muscle deltas). Weights below 1e-4 are dropped.
  {
    uint32_t total = 0;
    for (const Muscle& m : rig.muscles_) {
      rig.muscle_first_.push_back(total);
      total += uint32_t(m.rest_mm.size());
    }
    std::vector<int32_t> local(rest.size(), -1);
    for (const MeshPart* part : skin_parts) {
      for (uint32_t v = part->first_vertex; v < part->first_vertex + part->vertex_count; ++v) {
        if (jaw_weight[v] > 0.0f || local[v] >= 0) continue;
        local[v] = int32_t(rig.skin_vertices_.size());
        rig.skin_vertices_.push_back(v);
      }
    }
    const size_t n = rig.skin_vertices_.size();
    std::vector<std::vector<uint32_t>> neighbours(n);
    for (const auto& t : mesh.triangles) {
      for (int i = 0; i < 3; ++i) {
        const int32_t a = local[t[i]], b = local[t[(i + 1) % 3]];
        if (a < 0 || b < 0) continue;
        neighbours[a].push_back(uint32_t(b));
        neighbours[b].push_back(uint32_t(a));
      }
    }
    for (auto& list : neighbours) {
      std::sort(list.begin(), list.end());
      list.erase(std::unique(list.begin(), list.end()), list.end());
    }
    std::vector<std::vector<SkinWeight>> rows(n);
    for (const SkinAttachment& s : rig.skin_) {
      const auto& tri = rig.muscles_[s.muscle].triangles[s.anchor.triangle];
      for (int k = 0; k < 3; ++k) {
        rows[local[s.vertex]].push_back(
            {rig.muscle_first_[s.muscle] + tri[k], s.anchor.weight * s.anchor.barycentric[k]});
      }
    }
    // Each pass: row_i <- (1 - lambda) row_i + lambda mean(rows of i's neighbours), accumulated in
    // a dense scratch over the muscle vertices.
    std::vector<float> scratch(total, 0.0f);
    std::vector<uint32_t> touched;
    std::vector<std::vector<SkinWeight>> next(n);
    const float lambda = definition.smoothing_strength;
    for (int pass = 0; pass < definition.smoothing_passes; ++pass) {
      for (size_t i = 0; i < n; ++i) {
        auto add = [&](const std::vector<SkinWeight>& row, float scale) {
          for (const SkinWeight& w : row) {
            if (scratch[w.muscle_vertex] == 0.0f) touched.push_back(w.muscle_vertex);
            scratch[w.muscle_vertex] += scale * w.weight;
          }
        };
        const float own = neighbours[i].empty() ? 1.0f : 1.0f - lambda;
        add(rows[i], own);
        for (uint32_t j : neighbours[i]) add(rows[j], lambda / float(neighbours[i].size()));
        next[i].clear();
        for (uint32_t mv : touched) {
          if (std::abs(scratch[mv]) >= 1e-4f) next[i].push_back({mv, scratch[mv]});
          scratch[mv] = 0.0f;
        }
        touched.clear();
      }
      std::swap(rows, next);
    }
    if (total > 0xFFFFu) {
      return InvalidArgument("rig: " + std::to_string(total) +
                             " muscle vertices; the skin map indexes at most 65535");
    }
    rig.skin_row_offsets_.push_back(0);
    for (const auto& row : rows) {
      rig.skin_weights_.insert(rig.skin_weights_.end(), row.begin(), row.end());
      rig.skin_row_offsets_.push_back(uint32_t(rig.skin_weights_.size()));
      // The packed copy the frame runs on: half the bytes to stream, each weight a 16-bit fraction
      // of the row's largest (an error under 1/65534 of it per weight).
      float largest = 0.0f;
      for (const SkinWeight& w : row) largest = std::max(largest, std::abs(w.weight));
      const float scale = largest > 0.0f ? largest / 32767.0f : 1.0f;
      rig.skin_row_scales_.push_back(scale);
      for (const SkinWeight& w : row) {
        const auto q = int16_t(std::lround(w.weight / scale));
        rig.packed_skin_weights_.push_back(uint32_t(w.muscle_vertex) | (uint32_t(uint16_t(q)) << 16));
      }
    }
  }

  // Each driving muscle's field: how its movement spreads when it alone is active. Movement flows
  // outwards in steps: step 0 moves the source, each later step the muscles pulled by those moved
  // before it, and a vertex of a muscle moved at step k follows the nearest (in reach) of its
  // pullers moved before step k. That choice depends only on the graph and the anchors, so it is
  // made here once; a linear source's field is then fixed up to its activation, and the jaw's is
  // its rigid motion carried along the same fixed steps every frame.
  {
    const uint32_t n = uint32_t(rig.muscles_.size());
    std::vector<uint8_t> placed(n, 0);
    while (rig.topological_.size() < n) {
      bool progress = false;
      for (uint32_t i = 0; i < n; ++i) {
        if (placed[i]) continue;
        bool ready = true;
        for (uint32_t from : rig.muscles_[i].pulled_by) ready &= placed[from] != 0;
        if (!ready) continue;
        placed[i] = 1;
        rig.topological_.push_back(i);
        progress = true;
      }
      if (!progress) return InvalidArgument("rig: connections form a cycle");
    }
    const auto& first = rig.muscle_first_;
    const uint32_t total = first.back() + uint32_t(rig.muscles_.back().rest_mm.size());
    std::vector<Eigen::Vector3f> pull(total, Eigen::Vector3f::Zero()), bulge(total, Eigen::Vector3f::Zero());
    std::vector<int> level(n);
    std::vector<uint32_t> now;
    rig.fields_.resize(n);
    for (uint32_t s = 0; s < n; ++s) {
      const Muscle& source = rig.muscles_[s];
      if (!source.driving) continue;
      SourceField& field = rig.fields_[s];
      std::fill(level.begin(), level.end(), -1);
      level[s] = 0;
      field.reached.push_back(s);
      for (int step = 1;; ++step) {
        now.clear();
        for (uint32_t i = 0; i < n; ++i) {
          if (level[i] >= 0) continue;
          for (uint32_t from : rig.muscles_[i].pulled_by) {
            if (level[from] >= 0 && level[from] < step) {
              now.push_back(i);
              break;
            }
          }
        }
        if (now.empty()) break;
        for (uint32_t i : now) {
          level[i] = step;
          field.reached.push_back(i);
          const Muscle& m = rig.muscles_[i];
          for (uint32_t v = 0; v < m.rest_mm.size(); ++v) {
            const MuscleAnchor* best = nullptr;
            uint32_t from = 0;
            for (size_t k = 0; k < m.pulled_by.size(); ++k) {
              const int l = level[m.pulled_by[k]];
              if (l < 0 || l >= step) continue;
              const MuscleAnchor& anchor = m.anchors[k][v];
              if (anchor.weight > 0.0f && (best == nullptr || anchor.distance_mm < best->distance_mm)) {
                best = &anchor;
                from = m.pulled_by[k];
              }
            }
            if (best == nullptr) continue;
            const auto& tri = rig.muscles_[from].triangles[best->triangle];
            field.steps.push_back({first[i] + v,
                                   {first[from] + tri[0], first[from] + tri[1], first[from] + tri[2]},
                                   best->weight * best->barycentric});
          }
        }
      }
      if (source.rigid) continue;
      for (uint32_t v = 0; v < source.rest_mm.size(); ++v) {
        pull[first[s] + v] = source.pull_mm[v];
        bulge[first[s] + v] = source.bulge_mm[v];
      }
      for (const FollowStep& f : field.steps) {
        pull[f.vertex] =
            f.weight[0] * pull[f.from[0]] + f.weight[1] * pull[f.from[1]] + f.weight[2] * pull[f.from[2]];
        bulge[f.vertex] =
            f.weight[0] * bulge[f.from[0]] + f.weight[1] * bulge[f.from[1]] + f.weight[2] * bulge[f.from[2]];
      }
      for (uint32_t m : field.reached) {
        for (uint32_t v = first[m]; v < first[m] + rig.muscles_[m].rest_mm.size(); ++v) {
          if (!pull[v].isZero(0.0f) || !bulge[v].isZero(0.0f))
            field.entries.push_back({v, pull[v], bulge[v]});
          pull[v] = bulge[v] = Eigen::Vector3f::Zero();
        }
      }
      field.steps.clear();
      field.steps.shrink_to_fit();
    }
  }

  // Where the lips touch.
  {
    std::vector<uint32_t> upper, lower;
    for (const MeshPart* part : skin_parts) {
      for (uint32_t v = part->first_vertex; v < part->first_vertex + part->vertex_count; ++v) {
        const LipSide side = rig.LipSideOf(rest[v]);
        if (side == LipSide::kNone ||
            std::abs(rest[v].y() - rig.LipLineY(rest[v].x())) > definition.lips.contact_mm) {
          continue;
        }
        (side == LipSide::kUpper ? upper : lower).push_back(v);
      }
    }
    // Every nearby pair, so no lower vertex slips past an upper one that is not its nearest.
    for (uint32_t u : upper) {
      for (uint32_t l : lower) {
        if ((rest[u] - rest[l]).norm() < definition.lips.contact_mm && rest[u].y() > rest[l].y()) {
          rig.lip_contacts_.push_back({u, l});
        }
      }
    }
  }

  // Eyes and lids.
  for (int e = 0; e < 2; ++e) {
    const MuscleSide side = e == 0 ? MuscleSide::kLeft : MuscleSide::kRight;
    auto eyeball_part = RequirePart(mesh, ForSide(definition.eyes.eyeball_part, side), "eyes.eyeball_part");
    if (!eyeball_part.ok()) return eyeball_part.status();
    auto eye = FitEyeball(mesh, *eyeball_part.value(), definition.eyes.shell_vertices);
    if (!eye.ok()) return eye.status();
    rig.eyes_[e] = eye.value();
    const Eigen::Vector3f c = eye.value().centre_mm;
    const float outward = side == MuscleSide::kLeft ? 1.0f : -1.0f;
    const auto& up = definition.eyes.upper;
    const auto& low = definition.eyes.lower;
    const float split = 0.5f * (up.margin_deg + low.margin_deg);
    auto ramp = [](float x, float full, float none) {
      return std::clamp((x - none) / (full - none), 0.0f, 1.0f);
    };
    auto corner_profile = [](float azimuth, const EyelidDefinition& lid) {
      const float corner = azimuth < 0.0f ? lid.inner_corner_deg : lid.outer_corner_deg;
      const float u = azimuth / corner;
      return std::max(0.0f, 1.0f - u * u);
    };
    for (const auto& pattern : definition.eyes.lid_parts) {
      auto part = RequirePart(mesh, ForSide(pattern, side), "eyes.lid_parts");
      if (!part.ok()) return part.status();
      for (uint32_t v = part.value()->first_vertex;
           v < part.value()->first_vertex + part.value()->vertex_count;
           ++v) {
        const Eigen::Vector3f d = rest[v] - c;
        if (d.norm() > definition.eyes.lid_reach_mm || d.z() <= 0.0f) continue;
        const float elevation = std::atan2(d.y(), d.z()) / kDegToRad;
        const float azimuth = std::atan2(outward * d.x(), d.z()) / kDegToRad;
        LidVertex lid{v, 0.0f, 0.0f};
        if (elevation >= split) {
          lid.upper = ramp(elevation, up.margin_deg, up.fold_deg) * corner_profile(azimuth, up);
        } else {
          lid.lower = ramp(elevation, low.margin_deg, low.fold_deg) * corner_profile(azimuth, low);
        }
        if (lid.upper > 0.0f || lid.lower > 0.0f) rig.lids_[e].push_back(lid);
      }
    }
  }

  // The tongue: the UV island of the seed vertex, weighted from root to tip.
  {
    auto part_or = RequirePart(mesh, definition.tongue.part, "tongue.part");
    if (!part_or.ok()) return part_or.status();
    const MeshPart& part = *part_or.value();
    if (!part.Contains(definition.tongue.seed_vertex)) {
      return InvalidArgument("rig tongue.seed_vertex: " + std::to_string(definition.tongue.seed_vertex) +
                             " is not in part '" + part.name + "'");
    }
    std::vector<uint32_t> parent(mesh.uvs.size());
    std::iota(parent.begin(), parent.end(), 0u);
    auto find = [&](uint32_t x) {
      while (parent[x] != x) x = parent[x] = parent[parent[x]];
      return x;
    };
    std::vector<uint32_t> vertex_uv(rest.size(), UINT32_MAX);
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
      const auto& tri = mesh.triangles[t];
      if (!part.Contains(tri[0]) || t >= mesh.triangle_uvs.size()) continue;
      const auto& uv = mesh.triangle_uvs[t];
      parent[find(uv[1])] = find(uv[0]);
      parent[find(uv[2])] = find(uv[0]);
      for (int i = 0; i < 3; ++i) vertex_uv[tri[i]] = uv[i];
    }
    if (vertex_uv[definition.tongue.seed_vertex] == UINT32_MAX) {
      return InvalidArgument("rig tongue.seed_vertex: " + std::to_string(definition.tongue.seed_vertex) +
                             " is on no textured triangle");
    }
    const uint32_t island = find(vertex_uv[definition.tongue.seed_vertex]);
    const Eigen::Vector3f axis = definition.tongue.tip_mm - definition.tongue.root_mm;
    if (!(axis.norm() > 1.0f)) return InvalidArgument("rig tongue: tip_mm and root_mm must differ");
    rig.tongue_forward_ = axis.normalized();
    for (uint32_t v = part.first_vertex; v < part.first_vertex + part.vertex_count; ++v) {
      if (vertex_uv[v] == UINT32_MAX || find(vertex_uv[v]) != island) continue;
      const float s =
          std::clamp((rest[v] - definition.tongue.root_mm).dot(axis) / axis.squaredNorm(), 0.0f, 1.0f);
      const float tip = std::clamp((s - 0.55f) / 0.45f, 0.0f, 1.0f);
      rig.tongue_vertices_.push_back(v);
      rig.tongue_weights_.push_back(
          {tip * tip * (3.0f - 2.0f * tip), std::sin(std::numbers::pi_v<float> * s)});
    }
  }
  return rig;
}

RigPose FaceRig::NeutralPose() const {
  RigPose pose;
  pose.muscles.resize(muscles_.size());
  return pose;
}

Status FaceRig::Validate(const RigPose& pose) const {
  if (pose.muscles.size() != muscles_.size()) {
    return InvalidArgument("pose has " + std::to_string(pose.muscles.size()) + " activations, the rig has " +
                           std::to_string(muscles_.size()) + " muscles");
  }
  auto in_unit = [](float x) { return x >= 0.0f && x <= 1.0f; };
  for (size_t i = 0; i < muscles_.size(); ++i) {
    const auto& a = pose.muscles[i];
    if (!in_unit(a.contraction) || !in_unit(a.bulge)) {
      return InvalidArgument("pose: " + muscles_[i].name + " must be within [0, 1]");
    }
    if (!muscles_[i].driving && (a.contraction != 0.0f || a.bulge != 0.0f)) {
      return InvalidArgument("pose: " + muscles_[i].name + " is not a driving muscle");
    }
  }
  if (!in_unit(pose.blink_l) || !in_unit(pose.blink_r))
    return InvalidArgument("pose: blink must be within [0, 1]");
  if (pose.gaze_target_mm && !pose.gaze_target_mm->allFinite())
    return InvalidArgument("pose: gaze target is not finite");
  const auto& t = pose.tongue;
  if (!std::isfinite(t.tip_up_mm + t.tip_forward_mm + t.body_up_mm + t.body_back_mm)) {
    return InvalidArgument("pose: tongue is not finite");
  }
  return Status::Ok();
}

void FaceRig::Evaluate(const RigPose& pose, RigState* state) const {
  const auto& rest = mesh_->rest_positions_mm;
  const size_t n = muscles_.size();
  auto& all = state->all_muscle_delta_mm;
  all.assign(muscle_first_.back() + muscles_.back().rest_mm.size(), Eigen::Vector3f::Zero());
  state->moved.assign(n, 0);
  state->order.clear();

  // The muscles' movement is the sum of the active muscles' fields. The jaw's (the only rigid
  // muscle, first) is carried along its steps while `all` holds nothing else; the others are
  // their fields scaled by their activations. So a muscle that is active and pulled moves by its
  // own action plus what its pullers bring, and nothing jumps when an activation leaves zero.
  bool any = false;
  for (uint32_t s = 0; s < n; ++s) {
    const Muscle& m = muscles_[s];
    const MuscleActivation& a = pose.muscles[s];
    if (!m.driving || (a.contraction == 0.0f && a.bulge == 0.0f)) continue;
    any = true;
    const SourceField& field = fields_[s];
    for (uint32_t r : field.reached) state->moved[r] = 1;
    if (m.rigid) {
      const Eigen::Isometry3f jaw =
          JawTransform(definition_.jaw.hinge, a.contraction * definition_.jaw.max_opening_deg);
      for (size_t v = 0; v < m.rest_mm.size(); ++v) {
        all[muscle_first_[s] + v] = jaw * m.rest_mm[v] - m.rest_mm[v];
      }
      for (const FollowStep& f : field.steps) {
        all[f.vertex] =
            f.weight[0] * all[f.from[0]] + f.weight[1] * all[f.from[1]] + f.weight[2] * all[f.from[2]];
      }
      continue;
    }
    for (const FieldEntry& e : field.entries) {
      all[e.vertex] += a.contraction * e.pull_mm + a.bulge * e.bulge_mm;
    }
  }
  for (uint32_t i : topological_) {
    if (state->moved[i]) state->order.push_back(i);
  }
  if (any) {
    EvaluateFromMuscleDeltas(pose, state);
  } else {
    state->positions_mm.assign(rest.begin(), rest.end());
    ApplyNonMuscleParts(pose, state);
  }
}

std::span<const FaceRig::SkinWeight> FaceRig::SkinWeightsOf(uint32_t vertex) const {
  const auto row = std::find(skin_vertices_.begin(), skin_vertices_.end(), vertex);
  if (row == skin_vertices_.end()) return {};
  const size_t i = size_t(row - skin_vertices_.begin());
  return {skin_weights_.data() + skin_row_offsets_[i], skin_weights_.data() + skin_row_offsets_[i + 1]};
}

void FaceRig::EvaluateFromMuscleDeltas(const RigPose& pose, RigState* state) const {
  const auto& all = state->all_muscle_delta_mm;
  state->positions_mm.assign(mesh_->rest_positions_mm.begin(), mesh_->rest_positions_mm.end());
  // The skin map, over the deltas padded to four lanes.
  auto& padded = state->padded_delta_mm;
  padded.resize(all.size());
  for (size_t v = 0; v < all.size(); ++v) padded[v] << all[v], 0.0f;
  const Eigen::Vector4f* delta = padded.data();
  const PackedSkinMap map{packed_skin_weights_.data(),
                          skin_row_offsets_.data(),
                          skin_row_scales_.data(),
                          skin_vertices_.data(),
                          skin_vertices_.size()};
  ApplySkinMap(map, delta, state->positions_mm.data());
  ApplyNonMuscleParts(pose, state);
}

void FaceRig::ApplyNonMuscleParts(const RigPose& pose, RigState* state) const {
  const auto& rest = mesh_->rest_positions_mm;
  const auto& all = state->all_muscle_delta_mm;
  const size_t n = muscles_.size();
  state->muscle_delta_mm.resize(n);
  state->muscle_positions_mm.resize(n);
  for (size_t m = 0; m < n; ++m) {
    const auto begin = all.begin() + muscle_first_[m];
    state->muscle_delta_mm[m].assign(begin, begin + muscles_[m].rest_mm.size());
  }

  // The lips press together but do not pass through each other: a contact pair that would cross
  // meets at its midpoint, keeping a sliver of the rest gap.
  for (const auto& [u, l] : lip_contacts_) {
    Eigen::Vector3f& upper = state->positions_mm[u];
    Eigen::Vector3f& lower = state->positions_mm[l];
    const float min_gap = 0.2f * (rest[u].y() - rest[l].y());
    if (upper.y() - lower.y() < min_gap) {
      const float middle = 0.5f * (upper.y() + lower.y());
      upper.y() = middle + 0.5f * min_gap;
      lower.y() = middle - 0.5f * min_gap;
    }
  }

  // Tongue shape in the jaw's frame, then the jaw carries it with the lower teeth and gums.
  const TonguePose& t = pose.tongue;
  const Eigen::Vector3f up = Eigen::Vector3f::UnitY();
  for (size_t k = 0; k < tongue_vertices_.size(); ++k) {
    const auto& w = tongue_weights_[k];
    state->positions_mm[tongue_vertices_[k]] +=
        w.tip * (t.tip_up_mm * up + t.tip_forward_mm * tongue_forward_) +
        w.body * (t.body_up_mm * up - t.body_back_mm * tongue_forward_);
  }
  const float opening = pose.muscles[0].contraction * definition_.jaw.max_opening_deg;
  if (opening != 0.0f) {
    const Eigen::Isometry3f jaw = JawTransform(definition_.jaw.hinge, opening);
    for (const auto& [v, w] : jaw_bound_) {
      const Eigen::Vector3f p = state->positions_mm[v];
      state->positions_mm[v] = p + w * (jaw * p - p);
    }
  }

  const std::array<float, 2> blink{pose.blink_l, pose.blink_r};
  for (int e = 0; e < 2; ++e) {
    if (blink[e] == 0.0f) continue;
    const Eigen::Vector3f c = eyes_[e].centre_mm;
    for (const LidVertex& lid : lids_[e]) {
      const float angle =
          blink[e] *
          (lid.upper * definition_.eyes.upper.close_deg + lid.lower * definition_.eyes.lower.close_deg) *
          kDegToRad;
      const Eigen::AngleAxisf turn(angle, Eigen::Vector3f::UnitX());
      Eigen::Vector3f& p = state->positions_mm[lid.vertex];
      p = c + turn * (p - c);
    }
  }
  if (pose.gaze_target_mm) {
    for (const Eyeball& eye : eyes_) {
      RotateEyeball(eye, GazeRotation(eye, *pose.gaze_target_mm), rest, state->positions_mm);
    }
  }

  for (size_t i = 0; i < muscles_.size(); ++i) {
    auto& out = state->muscle_positions_mm[i];
    out.resize(muscles_[i].rest_mm.size());
    for (size_t v = 0; v < out.size(); ++v) out[v] = muscles_[i].rest_mm[v] + state->muscle_delta_mm[i][v];
  }
}

}  // namespace mimic::face
