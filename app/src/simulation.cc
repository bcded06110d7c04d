#include "mimic/app/simulation.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <random>
#include <span>
#include <sstream>
#include <unordered_set>

#include "mimic/app/asset_dir.h"
#include "mimic/face/animation.h"
#include "mimic/face/pose_library.h"

namespace mimic::app {
namespace {

// ---------------------------------------------------------------------------------------------
// Random numbers whose sequence is fixed by the seed alone: mt19937_64's output is specified by
// the standard, the distributions built on it here are our own.

class Random {
 public:
  explicit Random(uint64_t seed) : engine_(seed) {}
  double Uniform() { return double(engine_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // [lo, hi], inclusive.
  int64_t Int(int64_t lo, int64_t hi) {
    const uint64_t span = uint64_t(hi) - uint64_t(lo) + 1;  // 0: the whole 64-bit range
    return int64_t(uint64_t(lo) + (span == 0 ? engine_() : engine_() % span));
  }
  bool Chance(double p) { return Uniform() < p; }
  double Normal() {  // Box-Muller; the second value is dropped so the stream stays simple
    const double u = 1.0 - Uniform(), v = Uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * std::numbers::pi * v);
  }
  Eigen::Vector3d Normal3() {
    const double x = Normal(), y = Normal();
    return {x, y, Normal()};
  }
  Eigen::Vector3d Direction() {
    Eigen::Vector3d d = Normal3();
    while (d.norm() < 1e-9) d = Normal3();
    return d.normalized();
  }
  // Mean `mean`, for the time between independent events.
  double Exponential(double mean) { return -mean * std::log(1.0 - Uniform()); }

 private:
  std::mt19937_64 engine_;
};

// Independent streams from one seed (SplitMix64), so the performance does not change when the
// faults draw more or fewer numbers.
uint64_t StreamSeed(uint64_t seed, uint64_t stream) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double SmoothStep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

// ---------------------------------------------------------------------------------------------
// The performance: speech (visemes as jaw and lip muscles), expressions and blinks on the rig.

struct MuscleValue {
  const char* muscle;  // a paired muscle without its side sets both
  float value;
};

struct Expression {
  const char* name;
  std::vector<MuscleValue> muscles;
};

const std::vector<Expression>& Expressions() {
  static const std::vector<Expression> kExpressions = {
      {"smile", {{"zygomatic_major", 0.9f}, {"risorius", 0.3f}, {"orbicularis_oculi", 0.35f}}},
      {"frown", {{"procerus", 0.8f}, {"orbicularis_oculi", 0.3f}, {"triangularis", 0.3f}}},
      {"sad", {{"inner_frontalis", 0.8f}, {"triangularis", 0.7f}, {"mentalis", 0.4f}}},
      {"surprise", {{"inner_frontalis", 0.9f}, {"outer_frontalis", 0.9f}, {"jaw", 0.35f}}},
      {"disgust",
       {{"levator_labii_superioris", 0.9f}, {"procerus", 0.5f}, {"depressor_labii_inferioris", 0.3f}}},
      {"fear", {{"inner_frontalis", 0.7f}, {"outer_frontalis", 0.4f}, {"risorius", 0.7f}, {"jaw", 0.15f}}},
      {"pucker", {{"orbicularis_oris_outer", 0.9f}, {"orbicularis_oris_inner", 0.5f}}},
  };
  return kExpressions;
}

// The rig muscles a name stands for: itself, or both sides of a pair.
Result<std::vector<uint32_t>> ResolveMuscle(const face::FaceRig& rig, std::string_view name) {
  std::vector<uint32_t> muscles = rig.FindMuscles(name);
  if (muscles.empty())
    return NotFound("the rig has no muscle '" + std::string(name) +
                    "', which the simulated performance drives");
  return muscles;
}

// Per-muscle keys gathered in time order, then turned into tracks.
class KeyCollector {
 public:
  void Add(uint32_t muscle, double time_s, float value) {
    auto& keys = keys_[muscle];
    if (!keys.empty() && time_s <= keys.back().time_s) return;  // keys must increase strictly
    keys.push_back({time_s, value});
  }
  face::KeyedAnimation Finish(double duration_s) {
    face::KeyedAnimation animation;
    animation.duration_s = duration_s;
    for (auto& [muscle, keys] : keys_) animation.tracks.push_back({muscle, false, std::move(keys)});
    return animation;
  }

 private:
  std::map<uint32_t, std::vector<face::Key>> keys_;
};

struct Performance {
  face::KeyedAnimation speech;
  face::KeyedAnimation expressions;
};

Result<Performance> MakePerformance(const face::FaceRig& rig, double seconds, Random& random) {
  // The report's 14 visemes as the shipped pose library has them (jaw and lip muscles). Every
  // muscle a viseme uses is keyed at every viseme, so each returns to rest between uses.
  auto library = face::ReadPoseLibrary(AssetDir() / "face" / "ict" / "poses.json", rig);
  if (!library.ok()) return library.status();
  std::vector<std::vector<std::pair<uint32_t, float>>> visemes;
  std::vector<uint32_t> speech_muscles;
  for (std::string_view name : face::kVisemes) {
    const face::FacePose* pose = library->Find(name, "neutral");
    if (pose == nullptr)
      return NotFound("the shipped pose library has no viseme '" + std::string(name) + "'");
    auto& resolved = visemes.emplace_back();
    for (const auto& [muscle, value] : pose->contraction) {
      auto muscles = ResolveMuscle(rig, muscle);
      if (!muscles.ok()) return muscles.status();
      for (uint32_t m : muscles.value()) {
        resolved.emplace_back(m, value);
        if (std::find(speech_muscles.begin(), speech_muscles.end(), m) == speech_muscles.end())
          speech_muscles.push_back(m);
      }
    }
  }
  // The first half second stays neutral: frame 0 is the reference the template is taken from.
  KeyCollector speech;
  for (double t = 0.8 + random.Uniform(0.0, 0.5); t < seconds - 0.6;) {
    const double phrase_end = std::min(t + random.Uniform(1.5, 3.5), seconds - 0.3);
    for (uint32_t m : speech_muscles) speech.Add(m, t, 0.0f);
    double k = t + random.Uniform(0.1, 0.2);
    for (; k < phrase_end - 0.15; k += random.Uniform(0.12, 0.25)) {
      const auto& viseme = visemes[size_t(random.Int(0, int64_t(visemes.size()) - 1))];
      const float strength = float(random.Uniform(0.7, 1.0));
      for (uint32_t m : speech_muscles) {
        float value = 0.0f;
        for (const auto& [vm, vv] : viseme) value = vm == m ? vv * strength : value;
        speech.Add(m, k, value);
      }
    }
    for (uint32_t m : speech_muscles) speech.Add(m, k + 0.1, 0.0f);
    t = k + 0.1 + random.Uniform(0.5, 2.0);
  }

  // Expressions one after another, each in a shuffled round so all of them appear, sometimes
  // stronger on one side.
  KeyCollector expressions;
  std::vector<size_t> order;
  for (double t = 1.0 + random.Uniform(0.0, 1.0); t < seconds - 1.0;) {
    if (order.empty()) {
      for (size_t e = 0; e < Expressions().size(); ++e) order.push_back(e);
      for (size_t i = order.size(); i > 1; --i)
        std::swap(order[i - 1], order[size_t(random.Int(0, int64_t(i) - 1))]);
    }
    const Expression& e = Expressions()[order.back()];
    order.pop_back();
    const double onset = random.Uniform(0.25, 0.5), hold = random.Uniform(0.6, 2.0),
                 release = random.Uniform(0.3, 0.6);
    const double intensity = random.Uniform(0.6, 1.0);
    const double left = random.Uniform(0.8, 1.0), right = random.Uniform(0.8, 1.0);
    for (const MuscleValue& mv : e.muscles) {
      auto muscles = ResolveMuscle(rig, mv.muscle);
      if (!muscles.ok()) return muscles.status();
      for (uint32_t m : muscles.value()) {
        const double side = rig.muscles()[m].side == face::MuscleSide::kRight ? right : left;
        const float value = float(std::min(1.0, mv.value * intensity * side));
        expressions.Add(m, t, 0.0f);
        expressions.Add(m, t + onset, value);
        expressions.Add(m, t + onset + hold, value);
        expressions.Add(m, t + onset + hold + release, 0.0f);
      }
    }
    t += onset + hold + release + random.Uniform(0.3, 1.5);
  }
  return Performance{speech.Finish(seconds), expressions.Finish(seconds)};
}

// ---------------------------------------------------------------------------------------------
// Head motion, in the face frame, about a pivot in the upper neck.

const Eigen::Vector3d kNeckPivotMm(0.0, -60.0, -10.0);
// Caps that keep the head within 30 degrees and 100 mm of travel of frame 0: the headband is
// about 190 mm from the pivot, so 25 degrees move it 83 mm, and the pivot itself moves 12 mm at most.
constexpr double kMaxHeadRotationDeg = 25.0;
constexpr double kMaxPivotTravelMm = 12.0;

struct Wave {
  double amplitude, frequency_hz, phase;
  double At(double t) const {
    return amplitude * std::sin(2.0 * std::numbers::pi * frequency_hz * t + phase);
  }
};

struct Nod {
  double start_s, duration_s, pitch_deg;
};

// Sways (slow turns and tilts), idle motion (small, faster) and nods, faded in after the neutral
// start so frame 0 is the reference pose.
class HeadMotion {
 public:
  HeadMotion(double seconds, Random& random) {
    auto wave = [&](double amplitude, double f_lo, double f_hi) {
      return Wave{amplitude * random.Uniform(0.7, 1.0),
                  random.Uniform(f_lo, f_hi),
                  random.Uniform(0.0, 2.0 * std::numbers::pi)};
    };
    for (int axis = 0; axis < 3; ++axis) {
      // Yaw (about Y) sways widest, pitch and roll less.
      const double sway_deg = axis == 1 ? 18.0 : axis == 0 ? 6.0 : 7.0;
      rotation_[axis] = {wave(sway_deg, 0.05, 0.15), wave(sway_deg * 0.3, 0.2, 0.4), wave(1.0, 0.6, 1.2)};
      const double sway_mm = axis == 1 ? 3.0 : 8.0;
      translation_[axis] = {wave(sway_mm, 0.05, 0.2), wave(sway_mm * 0.3, 0.3, 0.6), wave(0.5, 0.8, 1.5)};
    }
    for (double t = 2.0 + random.Uniform(0.0, 2.0); t < seconds - 1.0; t += random.Uniform(2.5, 6.0)) {
      const int count = random.Chance(0.4) ? 2 : 1;  // a double nod now and then
      const double duration = random.Uniform(0.35, 0.7);
      const double pitch = random.Uniform(4.0, 10.0);
      for (int n = 0; n < count; ++n) nods_.push_back({t + n * duration, duration, pitch});
    }
  }

  // The face-frame motion at `t_s`: x' = rotation (x - pivot) + pivot + pivot_travel.
  void At(double t_s, Eigen::Matrix3d* rotation, Eigen::Vector3d* translation) const {
    const double fade = SmoothStep((t_s - 0.5) / 1.0);
    Eigen::Vector3d angles_deg = Eigen::Vector3d::Zero(), travel = Eigen::Vector3d::Zero();
    for (int axis = 0; axis < 3; ++axis) {
      for (const Wave& w : rotation_[axis]) angles_deg[axis] += w.At(t_s);
      for (const Wave& w : translation_[axis]) travel[axis] += w.At(t_s);
    }
    for (const Nod& n : nods_) {
      const double s = (t_s - n.start_s) / n.duration_s;
      // A nod dips the face (about +X the face turns down) and comes back.
      if (s > 0.0 && s < 1.0)
        angles_deg.x() += n.pitch_deg * 0.5 * (1.0 - std::cos(2.0 * std::numbers::pi * s));
    }
    angles_deg *= fade;
    travel *= fade;
    if (angles_deg.norm() > kMaxHeadRotationDeg) angles_deg *= kMaxHeadRotationDeg / angles_deg.norm();
    if (travel.norm() > kMaxPivotTravelMm) travel *= kMaxPivotTravelMm / travel.norm();
    const double angle = angles_deg.norm() * std::numbers::pi / 180.0;
    *rotation = angle > 0.0 ? Eigen::AngleAxisd(angle, angles_deg.normalized()).toRotationMatrix()
                            : Eigen::Matrix3d::Identity();
    *translation = kNeckPivotMm + travel - *rotation * kNeckPivotMm;
  }

 private:
  std::array<std::array<Wave, 3>, 3> rotation_{};
  std::array<std::array<Wave, 3>, 3> translation_{};
  std::vector<Nod> nods_;
};

// The face frame (Y up, Z out of the face) into the capture volume's (Z up): the performer stands
// away from the origin, the head about 1.6 m high, turned and tilted a few degrees so no axis
// lines up at frame 0.
Eigen::Isometry3d FaceToWorld() {
  const double deg = std::numbers::pi / 180.0;
  Eigen::Isometry3d w = Eigen::Isometry3d::Identity();
  w.linear() = (Eigen::AngleAxisd(17.0 * deg, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(3.0 * deg, Eigen::Vector3d::UnitX()) *
                Eigen::AngleAxisd(-4.0 * deg, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(90.0 * deg, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  w.translation() = Eigen::Vector3d(320.0, 480.0, 1590.0);
  return w;
}

// ---------------------------------------------------------------------------------------------
// Faults.

struct FaultRates {
  double breaks_per_marker_s = 0.0;  // mean, over markers weighted by how exposed they are
  double zero_gap_share = 0.0;       // of breaks, those with no frame missing
  double long_gap_share = 0.0;       // of the rest, gaps of 21..max_gap_frames rather than 1..20
  int64_t max_gap_frames = 0;
  double duplicates_per_s = 0.0;
  double ghosts_per_s = 0.0;
  double swaps_per_s = 0.0;
  double jitter_marker_share = 0.0;  // markers with a ~3 mm spike every ~30 frames
  double noise_mm = 0.0;             // Gaussian, per axis, on every observation
  bool headband_hidden_episode = false;
};

FaultRates RatesFor(FaultLevel level) {
  FaultRates r;
  switch (level) {
    case FaultLevel::kNone: break;
    case FaultLevel::kDefault:
      // 30 s of 106 markers: ~600 breaks, ~170 duplicates, ~30 ghosts, ~900 trajectories in all.
      r = {0.19, 0.15, 0.1, 40, 5.7, 1.0, 0.5, 0.1, 0.2, false};
      break;
    case FaultLevel::kHeavy: r = {0.57, 0.15, 0.2, 60, 17.0, 3.0, 1.5, 0.3, 0.4, true}; break;
  }
  return r;
}

// How often a marker is lost relative to the mean: the lips, lids and the sides of the face and
// headband are hidden more than the forehead and nose.
double Exposure(std::string_view label) {
  auto has = [&](std::string_view part) { return label.find(part) != std::string_view::npos; };
  if (has("Lip") || has("Lid")) return 2.0;
  if (has("Jaw") || has("Ear") || has("Temple") || has("HeadBack") || has("HeadL2") || has("HeadR2"))
    return 1.6;
  if (has("Forehead") || has("Nose") || has("Brow") || has("Glabella")) return 0.6;
  return 0.9;
}

struct Observation {
  Eigen::Vector3d position_mm;
  double residual_mm;
  uint16_t camera_mask;
};

// Cameras that saw a point: at least two, as triangulation needs.
uint16_t CameraMask(Random& random) {
  for (;;) {
    const auto mask = uint16_t(random.Int(1, 127));
    if (std::popcount(unsigned(mask)) >= 2) return mask;
  }
}

MarkerPoint ToPoint(const Observation& o) {
  MarkerPoint p = MarkerPoint::Measured(o.position_mm, o.residual_mm);
  p.camera_mask = o.camera_mask;
  return p;
}

struct ExtraTrajectory {  // a duplicate or a ghost
  TrajectoryKind kind;
  uint32_t marker;  // duplicates: the marker doubled
  int64_t first_frame;
  std::vector<Observation> points;  // one per frame from first_frame on
};

}  // namespace

// ---------------------------------------------------------------------------------------------

Result<MarkerLayout> ParseMarkerLayoutCsv(std::string_view text,
                                          std::string_view source,
                                          size_t vertex_count) {
  MarkerLayout layout;
  std::unordered_set<std::string> labels;
  size_t line_number = 0;
  bool header_seen = false;
  while (!text.empty()) {
    const size_t eol = text.find('\n');
    std::string_view line = text.substr(0, eol);
    text = eol == std::string_view::npos ? std::string_view() : text.substr(eol + 1);
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::string where = std::string(source) + ":" + std::to_string(line_number) + ": ";
    if (line.empty()) continue;
    std::vector<std::string_view> fields;
    for (size_t start = 0;;) {
      const size_t comma = line.find(',', start);
      fields.push_back(line.substr(start, comma - start));
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    if (!header_seen) {
      if (line != "label,vertex,offset_mm,role")
        return DataLoss(where + "the header must be label,vertex,offset_mm,role");
      header_seen = true;
      continue;
    }
    if (fields.size() != 4)
      return DataLoss(where + "expected 4 fields (label,vertex,offset_mm,role), found " +
                      std::to_string(fields.size()));
    LayoutMarker m;
    m.label = std::string(fields[0]);
    if (m.label.empty()) return DataLoss(where + "label: empty");
    if (!labels.insert(m.label).second) return DataLoss(where + "label '" + m.label + "' appears twice");
    const auto v = std::from_chars(fields[1].data(), fields[1].data() + fields[1].size(), m.vertex);
    if (v.ec != std::errc() || v.ptr != fields[1].data() + fields[1].size() || m.vertex >= vertex_count) {
      return DataLoss(where + "vertex '" + std::string(fields[1]) + "': expected a vertex index below " +
                      std::to_string(vertex_count));
    }
    const auto o = std::from_chars(fields[2].data(), fields[2].data() + fields[2].size(), m.offset_mm);
    if (o.ec != std::errc() || o.ptr != fields[2].data() + fields[2].size() || !std::isfinite(m.offset_mm) ||
        m.offset_mm < 0.0 || m.offset_mm > 100.0) {
      return DataLoss(where + "offset_mm '" + std::string(fields[2]) + "': expected a number from 0 to 100");
    }
    if (fields[3] == "face") {
      m.role = tracking::MarkerRole::kFace;
    } else if (fields[3] == "head") {
      m.role = tracking::MarkerRole::kHead;
    } else {
      return DataLoss(where + "role '" + std::string(fields[3]) + "': expected face or head");
    }
    layout.markers.push_back(std::move(m));
  }
  if (!header_seen)
    return DataLoss(std::string(source) + ": empty, expected the header label,vertex,offset_mm,role");
  if (layout.markers.empty()) return DataLoss(std::string(source) + ": no markers");
  return layout;
}

Result<MarkerLayout> ReadMarkerLayoutCsv(const std::filesystem::path& path, size_t vertex_count) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound(path.string() + ": cannot open the marker layout");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return IoError(path.string() + ": read failed");
  return ParseMarkerLayoutCsv(text.str(), path.string(), vertex_count);
}

retarget::MarkerSet MarkerSetFromLayout(const face::FaceMesh& mesh,
                                        std::string mesh_name,
                                        const MarkerLayout& layout) {
  retarget::MarkerSet set;
  set.mesh = std::move(mesh_name);
  set.mesh_vertex_count = uint32_t(mesh.rest_positions_mm.size());
  for (const LayoutMarker& m : layout.markers) {
    if (m.role == tracking::MarkerRole::kHead) continue;
    for (uint32_t t = 0; t < mesh.triangles.size(); ++t) {
      const auto& tri = mesh.triangles[t];
      const auto corner = std::find(tri.begin(), tri.end(), m.vertex);
      if (corner == tri.end()) continue;
      retarget::VirtualMarker vm;
      vm.label = m.label;
      vm.triangle = t;
      vm.barycentric = Eigen::Vector3f::Zero();
      vm.barycentric[corner - tri.begin()] = 1.0f;
      vm.offset_mm = float(m.offset_mm);
      set.markers.push_back(std::move(vm));
      break;
    }
  }
  return set;
}

Result<FaultLevel> ParseFaultLevel(std::string_view name) {
  for (FaultLevel level : {FaultLevel::kNone, FaultLevel::kDefault, FaultLevel::kHeavy}) {
    if (name == FaultLevelName(level)) return level;
  }
  return InvalidArgument("fault level '" + std::string(name) + "': expected none, default or heavy");
}

const char* FaultLevelName(FaultLevel level) {
  switch (level) {
    case FaultLevel::kNone: return "none";
    case FaultLevel::kDefault: return "default";
    case FaultLevel::kHeavy: return "heavy";
  }
  return "";
}

Status SimulationOptions::Validate() const {
  auto number = [](double x) {
    std::ostringstream text;
    text << x;
    return text.str();
  };
  if (!(seconds > 0.0) || !(seconds <= 3600.0))
    return InvalidArgument("seconds: " + number(seconds) + " must be above 0 and at most 3600");
  if (!(rate_hz >= 1.0) || !(rate_hz <= 1000.0))
    return InvalidArgument("rate_hz: " + number(rate_hz) + " must be from 1 to 1000");
  return Status::Ok();
}

Result<SimulatedCapture> SimulateCapture(const face::FaceRig& rig,
                                         const MarkerLayout& layout,
                                         const SimulationOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  const face::FaceMesh& mesh = rig.mesh();
  const size_t marker_count = layout.markers.size();
  if (marker_count == 0) return InvalidArgument("marker layout: no markers");
  for (const LayoutMarker& m : layout.markers) {
    if (m.vertex >= mesh.rest_positions_mm.size())
      return InvalidArgument("marker " + m.label + ": vertex " + std::to_string(m.vertex) +
                             " is not on the mesh");
  }
  const int64_t frames = std::max<int64_t>(1, std::llround(options.seconds * options.rate_hz));
  const double dt = 1.0 / options.rate_hz;

  // --- Ground truth: the performance sampled at every frame. -----------------------------------
  Random performance_random(StreamSeed(options.seed, 0));
  auto performance = MakePerformance(rig, options.seconds, performance_random);
  if (!performance.ok()) return performance.status();
  const HeadMotion head_motion(options.seconds, performance_random);
  face::EyeMotion eyes(uint32_t(StreamSeed(options.seed, 1)));

  // A marker's normal from its vertex's triangles (area-weighted, as ComputeVertexNormals does),
  // so a frame needs no normals for the whole head.
  std::vector<std::vector<uint32_t>> marker_triangles(marker_count);
  for (uint32_t t = 0; t < mesh.triangles.size(); ++t) {
    for (size_t m = 0; m < marker_count; ++m) {
      const auto& tri = mesh.triangles[t];
      const uint32_t v = layout.markers[m].vertex;
      if (tri[0] == v || tri[1] == v || tri[2] == v) marker_triangles[m].push_back(t);
    }
  }
  auto marker_in_face = [&](size_t m, std::span<const Eigen::Vector3f> positions) -> Eigen::Vector3d {
    Eigen::Vector3f normal = Eigen::Vector3f::Zero();
    for (uint32_t t : marker_triangles[m]) {
      const auto& tri = mesh.triangles[t];
      normal += (positions[tri[1]] - positions[tri[0]]).cross(positions[tri[2]] - positions[tri[0]]);
    }
    const uint32_t v = layout.markers[m].vertex;
    const Eigen::Vector3f n = normal.norm() > 0.0f ? normal.normalized() : Eigen::Vector3f::Zero();
    return (positions[v] + float(layout.markers[m].offset_mm) * n).cast<double>();
  };
  std::vector<Eigen::Vector3d> headband_in_face(marker_count);
  for (size_t m = 0; m < marker_count; ++m) headband_in_face[m] = marker_in_face(m, mesh.rest_positions_mm);

  SimulatedCapture capture;
  Session& truth = capture.truth;
  truth.point_rate_hz = options.rate_hz;
  for (const LayoutMarker& m : layout.markers) {
    truth.labels.push_back(m.label);
    truth.descriptions.push_back(tracking::MarkerRoleName(m.role));
  }
  truth.ResizeFrames(frames);
  capture.head.Resize(size_t(frames));
  const Eigen::Isometry3d face_to_world = FaceToWorld();
  face::RigState state;
  face::RigPose pose = rig.NeutralPose();
  const face::RigPose neutral = rig.NeutralPose();
  face::RigPose expression = neutral;
  for (int64_t f = 0; f < frames; ++f) {
    const double t = double(f) * dt;
    pose = neutral;
    expression = neutral;
    performance->speech.SampleMuscles(t, &pose);
    performance->expressions.SampleMuscles(t, &expression);
    for (size_t i = 0; i < pose.muscles.size(); ++i) {
      pose.muscles[i].contraction =
          std::min(1.0f, pose.muscles[i].contraction + expression.muscles[i].contraction);
    }
    const auto eye = eyes.At(t);
    pose.blink_l = pose.blink_r = eye.blink;
    pose.gaze_target_mm = face::EyeMotion::GazeTarget(eye);
    rig.Evaluate(pose, &state);

    Eigen::Matrix3d rotation;
    Eigen::Vector3d translation;
    head_motion.At(t, &rotation, &translation);
    Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
    motion.linear() = rotation;
    motion.translation() = translation;
    const Eigen::Isometry3d world = face_to_world * motion;
    // In world terms: x_f = W M_f W^-1 x_0 with M_0 = I.
    const Eigen::Isometry3d head = world * face_to_world.inverse();
    capture.head.poses[size_t(f)].rotation = Eigen::Quaterniond(head.linear()).normalized();
    capture.head.poses[size_t(f)].translation = head.translation();
    capture.head.valid[size_t(f)] = true;
    for (size_t m = 0; m < marker_count; ++m) {
      const bool on_headband = layout.markers[m].role == tracking::MarkerRole::kHead;
      const Eigen::Vector3d p = on_headband ? headband_in_face[m] : marker_in_face(m, state.positions_mm);
      truth.At(f, m) = MarkerPoint::Measured(world * p);
    }
    if (options.progress &&
        ((f + 1) % std::max<int64_t>(1, std::llround(options.rate_hz)) == 0 || f + 1 == frames))
      options.progress(f + 1, frames);
  }
  for (size_t m = 0; m < marker_count; ++m) {
    capture.marker_template.markers.push_back(
        {layout.markers[m].label, truth.At(0, m).position_mm, layout.markers[m].role});
  }

  // --- Faults. ----------------------------------------------------------------------------------
  const FaultRates rates = RatesFor(options.faults);
  Random random(StreamSeed(options.seed, 2));
  FaultCounts& counts = capture.counts;
  std::vector<std::vector<uint8_t>> hidden(marker_count, std::vector<uint8_t>(size_t(frames), 0));
  std::vector<std::vector<uint8_t>> breaks(marker_count, std::vector<uint8_t>(size_t(frames), 0));
  if (rates.breaks_per_marker_s > 0.0) {
    double exposure_sum = 0.0;
    for (const LayoutMarker& m : layout.markers) exposure_sum += Exposure(m.label);
    for (size_t m = 0; m < marker_count; ++m) {
      const double per_frame = rates.breaks_per_marker_s * Exposure(layout.markers[m].label) *
                               double(marker_count) / exposure_sum / options.rate_hz;
      // Frame 0 is the reference: every marker is seen there.
      for (int64_t f = 1;;) {
        f += int64_t(random.Exponential(1.0 / per_frame));
        if (f >= frames) break;
        int64_t gap = 0;
        if (!random.Chance(rates.zero_gap_share)) {
          const double u = random.Uniform();
          gap = random.Chance(rates.long_gap_share) ? random.Int(21, rates.max_gap_frames)
                                                    : 1 + int64_t(20.0 * u * u);  // mostly short
        }
        breaks[m][size_t(f)] = 1;
        for (int64_t g = f; g < std::min(frames, f + gap); ++g) hidden[m][size_t(g)] = 1;
        f += gap + 2;  // a trajectory lasts at least two frames
      }
    }
  }
  if (rates.headband_hidden_episode && frames > int64_t(4.0 * options.rate_hz)) {
    // The performer's hand or a turn hides the headband for 1-2 s: at most two of its markers stay.
    std::vector<size_t> band = capture.marker_template.IndicesWithRole(tracking::MarkerRole::kHead);
    const int64_t length = int64_t(random.Uniform(1.0, 2.0) * options.rate_hz);
    const int64_t start = random.Int(frames / 4, std::max(frames / 4, frames * 3 / 4 - length));
    for (size_t i = band.size(); i > 1; --i)
      std::swap(band[i - 1], band[size_t(random.Int(0, int64_t(i) - 1))]);
    for (size_t i = 0; i + 2 < band.size(); ++i) {
      for (int64_t f = start; f < std::min(frames, start + length); ++f) hidden[band[i]][size_t(f)] = 1;
    }
  }

  // Observations: noise on every sample, spikes on the jittery markers.
  std::vector<uint8_t> jittery(marker_count, 0);
  for (int64_t chosen = 0; chosen < std::llround(rates.jitter_marker_share * double(marker_count));) {
    uint8_t& j = jittery[size_t(random.Int(0, int64_t(marker_count) - 1))];
    chosen += j == 0;
    j = 1;
  }
  std::vector<std::vector<Observation>> observed(marker_count, std::vector<Observation>(size_t(frames)));
  const bool perfect = options.faults == FaultLevel::kNone;
  for (size_t m = 0; m < marker_count; ++m) {
    for (int64_t f = 0; f < frames; ++f) {
      Observation& o = observed[m][size_t(f)];
      o.position_mm = truth.At(f, m).position_mm;
      if (!perfect) o.position_mm += rates.noise_mm * random.Normal3();
      o.residual_mm = random.Uniform(0.3, 1.0);
      o.camera_mask = CameraMask(random);
    }
    if (jittery[m]) {
      for (int64_t f = random.Int(1, 30); f < frames; f += random.Int(20, 40)) {
        if (hidden[m][size_t(f)]) continue;
        observed[m][size_t(f)].position_mm += random.Uniform(2.5, 3.5) * random.Direction();
        observed[m][size_t(f)].residual_mm = random.Uniform(1.0, 2.0);
        ++counts.jitter_spikes;
      }
    }
  }

  // Trajectory ids: a new one wherever a marker reappears or the system restarts it.
  std::vector<std::vector<int32_t>> ids(marker_count, std::vector<int32_t>(size_t(frames), -1));
  int32_t next_id = 0;
  for (size_t m = 0; m < marker_count; ++m) {
    for (int64_t f = 0; f < frames; ++f) {
      if (hidden[m][size_t(f)]) {
        ++counts.occluded_samples;
        if (f == 0 || !hidden[m][size_t(f - 1)]) ++counts.occlusions;
        continue;
      }
      const bool starts = f == 0 || hidden[m][size_t(f - 1)] || breaks[m][size_t(f)];
      if (starts && f > 0 && !hidden[m][size_t(f - 1)]) ++counts.zero_gap_breaks;
      ids[m][size_t(f)] = starts ? next_id++ : ids[m][size_t(f - 1)];
    }
  }
  counts.marker_trajectories = next_id;

  // Swaps: two neighbouring markers' trajectories exchange them at a frame, both seen on either
  // side of it, until each trajectory's end.
  const int64_t swap_target = std::llround(rates.swaps_per_s * options.seconds);
  std::vector<int64_t> swap_frames;
  for (int64_t s = 0; s < swap_target && frames > 2; ++s) swap_frames.push_back(random.Int(1, frames - 2));
  std::sort(swap_frames.begin(), swap_frames.end());
  for (int64_t f : swap_frames) {
    for (int attempt = 0; attempt < 50; ++attempt) {
      const auto a = size_t(random.Int(0, int64_t(marker_count) - 1));
      std::vector<size_t> near;
      for (size_t b = 0; b < marker_count; ++b) {
        if (b != a && (truth.At(f, a).position_mm - truth.At(f, b).position_mm).norm() < 15.0)
          near.push_back(b);
      }
      if (near.empty()) continue;
      const size_t b = near[size_t(random.Int(0, int64_t(near.size()) - 1))];
      auto seen = [&](size_t m) {
        return ids[m][size_t(f - 1)] >= 0 && ids[m][size_t(f)] == ids[m][size_t(f - 1)];
      };
      if (!seen(a) || !seen(b)) continue;
      const int32_t id_a = ids[a][size_t(f)], id_b = ids[b][size_t(f)];
      for (int64_t g = f; g < frames && ids[a][size_t(g)] == id_a; ++g) ids[a][size_t(g)] = id_b;
      for (int64_t g = f; g < frames && ids[b][size_t(g)] == id_b; ++g) ids[b][size_t(g)] = id_a;
      ++counts.swaps;
      break;
    }
  }

  // Duplicates: a second point 0.1-0.9 mm from a seen marker for 5-200 frames, never past its
  // visibility.
  std::vector<ExtraTrajectory> extras;
  const int64_t duplicate_target = std::llround(rates.duplicates_per_s * options.seconds);
  for (int64_t d = 0; d < duplicate_target; ++d) {
    for (int attempt = 0; attempt < 20; ++attempt) {
      const auto m = uint32_t(random.Int(0, int64_t(marker_count) - 1));
      const int64_t first = random.Int(1, frames - 1);
      const int64_t wanted = int64_t(std::exp(random.Uniform(std::log(5.0), std::log(200.0))));
      int64_t last = first;
      while (last + 1 < frames && last + 1 < first + wanted && !hidden[m][size_t(last + 1)]) ++last;
      if (hidden[m][size_t(first)] || last - first + 1 < 5) continue;
      ExtraTrajectory dup{TrajectoryKind::kDuplicate, m, first, {}};
      Eigen::Vector3d direction = random.Direction();
      double distance = random.Uniform(0.1, 0.9);
      for (int64_t f = first; f <= last; ++f) {
        // The false point wanders a little around its marker.
        direction = (direction + 0.05 * random.Normal3()).normalized();
        distance = std::clamp(distance + 0.03 * random.Normal(), 0.1, 0.9);
        dup.points.push_back({observed[m][size_t(f)].position_mm + distance * direction,
                              random.Uniform(0.5, 1.5),
                              CameraMask(random)});
      }
      extras.push_back(std::move(dup));
      ++counts.duplicate_trajectories;
      break;
    }
  }

  // Ghosts: short-lived points 20-50 mm off the face, kept well clear of every real point (8 mm of
  // any true marker, which also keeps them over 1 mm from any observation or duplicate).
  const int64_t ghost_target = std::llround(rates.ghosts_per_s * options.seconds);
  const std::vector<size_t> face_markers =
      capture.marker_template.IndicesWithRole(tracking::MarkerRole::kFace);
  for (int64_t g = 0; g < ghost_target && !face_markers.empty() && frames > 32; ++g) {
    for (int attempt = 0; attempt < 20; ++attempt) {
      const int64_t life = random.Int(2, 30);
      const int64_t first = random.Int(1, frames - life);
      const size_t anchor = face_markers[size_t(random.Int(0, int64_t(face_markers.size()) - 1))];
      // Out from the head's centre through the anchor marker.
      Eigen::Vector3d centre = Eigen::Vector3d::Zero();
      for (size_t m : face_markers) centre += truth.At(first, m).position_mm;
      centre /= double(face_markers.size());
      const Eigen::Vector3d anchor_mm = truth.At(first, anchor).position_mm;
      const Eigen::Vector3d start =
          anchor_mm + random.Uniform(20.0, 50.0) * (anchor_mm - centre).normalized() + 5.0 * random.Normal3();
      const Eigen::Vector3d drift = 0.3 * random.Normal3();  // mm per frame
      ExtraTrajectory ghost{TrajectoryKind::kGhost, 0, first, {}};
      bool clear = true;
      for (int64_t f = first; f < first + life && clear; ++f) {
        const Eigen::Vector3d p = start + double(f - first) * drift;
        for (size_t m = 0; m < marker_count && clear; ++m)
          clear = (truth.At(f, m).position_mm - p).norm() >= 8.0;
        ghost.points.push_back({p, random.Uniform(0.8, 2.5), CameraMask(random)});
      }
      if (!clear) continue;
      extras.push_back(std::move(ghost));
      ++counts.ghost_trajectories;
      break;
    }
  }
  const std::vector<size_t> headband = capture.marker_template.IndicesWithRole(tracking::MarkerRole::kHead);
  for (int64_t f = 0; f < frames; ++f) {
    int seen = 0;
    for (size_t m : headband) seen += !hidden[m][size_t(f)];
    counts.head_hidden_frames += seen < 3;
  }

  // --- The raw take: slots in order of first frame. ------------------------------------------------
  struct Slot {
    int64_t first_frame;
    uint64_t tie;       // shuffles slots that start together, so slot order says nothing about identity
    int32_t marker_id;  // >= 0: a marker trajectory id; else -(extra index) - 1
  };
  std::vector<Slot> slots;
  std::vector<RawTrajectory> marker_trajectories(size_t(counts.marker_trajectories));
  std::vector<int64_t> last_frame(size_t(counts.marker_trajectories), -1);
  for (size_t m = 0; m < marker_count; ++m) {
    for (int64_t f = 0; f < frames; ++f) {
      const int32_t id = ids[m][size_t(f)];
      if (id < 0) continue;
      if (f == 0 || ids[m][size_t(f - 1)] != id)
        marker_trajectories[size_t(id)].pieces.emplace_back(f, uint32_t(m));
      last_frame[size_t(id)] = std::max(last_frame[size_t(id)], f);
    }
  }
  for (int32_t id = 0; id < counts.marker_trajectories; ++id) {
    auto& trajectory = marker_trajectories[size_t(id)];
    std::sort(trajectory.pieces.begin(), trajectory.pieces.end());
    trajectory.first_frame = trajectory.pieces.front().first;
    trajectory.last_frame = last_frame[size_t(id)];
    slots.push_back({trajectory.first_frame, 0, id});
  }
  for (size_t e = 0; e < extras.size(); ++e) slots.push_back({extras[e].first_frame, 0, -int32_t(e) - 1});
  for (Slot& s : slots) s.tie = random.Int(0, INT64_MAX);
  std::sort(slots.begin(), slots.end(), [](const Slot& a, const Slot& b) {
    return a.first_frame != b.first_frame ? a.first_frame < b.first_frame : a.tie < b.tie;
  });

  Session& raw = capture.raw;
  raw.point_rate_hz = options.rate_hz;
  std::vector<int32_t> slot_of_id(size_t(counts.marker_trajectories));
  for (size_t s = 0; s < slots.size(); ++s) {
    raw.labels.push_back("*" + std::to_string(s));
    if (slots[s].marker_id >= 0) {
      slot_of_id[size_t(slots[s].marker_id)] = int32_t(s);
      capture.trajectories.push_back(std::move(marker_trajectories[size_t(slots[s].marker_id)]));
    } else {
      const ExtraTrajectory& extra = extras[size_t(-slots[s].marker_id - 1)];
      RawTrajectory trajectory;
      trajectory.kind = extra.kind;
      trajectory.first_frame = extra.first_frame;
      trajectory.last_frame = extra.first_frame + int64_t(extra.points.size()) - 1;
      if (extra.kind == TrajectoryKind::kDuplicate)
        trajectory.pieces.emplace_back(extra.first_frame, extra.marker);
      capture.trajectories.push_back(std::move(trajectory));
    }
  }
  raw.ResizeFrames(frames);
  for (size_t m = 0; m < marker_count; ++m) {
    for (int64_t f = 0; f < frames; ++f) {
      const int32_t id = ids[m][size_t(f)];
      MarkerPoint& t = truth.At(f, m);
      if (id < 0) {
        t.residual_mm = 0.0;
        t.camera_mask = 0;
        continue;
      }
      const Observation& o = observed[m][size_t(f)];
      raw.At(f, size_t(slot_of_id[size_t(id)])) = ToPoint(o);
      t.residual_mm = o.residual_mm;
      t.camera_mask = o.camera_mask;
    }
  }
  for (size_t s = 0; s < slots.size(); ++s) {
    if (slots[s].marker_id >= 0) continue;
    const ExtraTrajectory& extra = extras[size_t(-slots[s].marker_id - 1)];
    for (size_t i = 0; i < extra.points.size(); ++i)
      raw.At(extra.first_frame + int64_t(i), s) = ToPoint(extra.points[i]);
  }
  counts.raw_trajectories = int64_t(slots.size());
  return capture;
}

}  // namespace mimic::app
