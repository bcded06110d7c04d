#include "mimic/calib/calibration.h"

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <nlohmann/json.hpp>
#include <set>

#include "mimic/core/json_text.h"
#include "mimic/core/text_file.h"

namespace mimic::calib {
namespace {

using nlohmann::json;

// Field readers: each names `where.field` in its error.
class Fields {
 public:
  Fields(const json& object, std::string where) : object_(object), where_(std::move(where)) {}

  const std::string& where() const { return where_; }
  std::string Name(const char* field) const { return where_ + "." + field; }
  Status Error(const char* field, const std::string& what) const {
    return DataLoss(Name(field) + ": " + what);
  }

  const json* Find(const char* field) const {
    const auto it = object_.find(field);
    return it == object_.end() ? nullptr : &*it;
  }
  Status Number(const char* field, double* value) const {
    const json* v = Find(field);
    if (!v) return Error(field, "missing");
    if (!v->is_number() || !std::isfinite(v->get<double>())) return Error(field, "must be a finite number");
    *value = v->get<double>();
    return Status::Ok();
  }
  Status Integer(const char* field, int64_t min, int64_t max, int* value) const {
    const json* v = Find(field);
    if (!v) return Error(field, "missing");
    if (!v->is_number_integer() || v->get<int64_t>() < min || v->get<int64_t>() > max) {
      return Error(field, "must be an integer within " + std::to_string(min) + ".." + std::to_string(max));
    }
    *value = int(v->get<int64_t>());
    return Status::Ok();
  }
  template <size_t N>
  Status Numbers(const json& array, const std::string& name, std::array<double, N>* values) const {
    if (!array.is_array() || array.size() != N) {
      return DataLoss(name + ": must be an array of " + std::to_string(N) + " numbers");
    }
    for (size_t i = 0; i < N; ++i) {
      if (!array[i].is_number() || !std::isfinite(array[i].get<double>())) {
        return DataLoss(name + ": must be an array of " + std::to_string(N) + " finite numbers");
      }
      (*values)[i] = array[i].get<double>();
    }
    return Status::Ok();
  }

 private:
  const json& object_;
  std::string where_;
};

Status ReadCamera(const json& item, const std::string& where, CameraModel* camera, CameraQuality* quality) {
  if (!item.is_object()) return DataLoss(where + ": must be an object");
  const Fields f(item, where);
  const json* id = f.Find("id");
  if (!id || !id->is_string() || id->get_ref<const std::string&>().empty()) {
    return f.Error("id", "must be a non-empty string");
  }
  camera->id = id->get<std::string>();
  CameraIntrinsics& k = camera->intrinsics;
  MIMIC_RETURN_IF_ERROR(f.Integer("width", 1, 65535, &k.width));
  MIMIC_RETURN_IF_ERROR(f.Integer("height", 1, 65535, &k.height));
  MIMIC_RETURN_IF_ERROR(f.Number("fx", &k.fx));
  MIMIC_RETURN_IF_ERROR(f.Number("fy", &k.fy));
  if (!(k.fx > 0.0)) return f.Error("fx", "must be a positive number");
  if (!(k.fy > 0.0)) return f.Error("fy", "must be a positive number");
  MIMIC_RETURN_IF_ERROR(f.Number("cx", &k.cx));
  MIMIC_RETURN_IF_ERROR(f.Number("cy", &k.cy));
  const json* distortion = f.Find("distortion");
  if (!distortion) return f.Error("distortion", "missing");
  MIMIC_RETURN_IF_ERROR(f.Numbers(*distortion, f.Name("distortion"), &k.distortion));

  const json* pose = f.Find("world_to_camera");
  if (!pose || !pose->is_object()) return f.Error("world_to_camera", "must be an object");
  const Fields p(*pose, f.Name("world_to_camera"));
  const json* rotation = p.Find("rotation_wxyz");
  if (!rotation) return p.Error("rotation_wxyz", "missing");
  std::array<double, 4> q{};
  MIMIC_RETURN_IF_ERROR(p.Numbers(*rotation, p.Name("rotation_wxyz"), &q));
  Eigen::Quaterniond quaternion(q[0], q[1], q[2], q[3]);
  if (std::abs(quaternion.norm() - 1.0) > 1e-3) {
    return p.Error("rotation_wxyz",
                   "must be a unit quaternion (norm " + std::to_string(quaternion.norm()) + ")");
  }
  quaternion.normalize();
  const json* translation = p.Find("translation_mm");
  if (!translation) return p.Error("translation_mm", "missing");
  std::array<double, 3> t{};
  MIMIC_RETURN_IF_ERROR(p.Numbers(*translation, p.Name("translation_mm"), &t));
  camera->world_to_camera = Eigen::Isometry3d::Identity();
  camera->world_to_camera.linear() = quaternion.toRotationMatrix();
  camera->world_to_camera.translation() = Eigen::Vector3d(t[0], t[1], t[2]);

  *quality = CameraQuality();
  if (const json* q_json = f.Find("quality"); q_json && !q_json->is_null()) {
    if (!q_json->is_object()) return f.Error("quality", "must be an object");
    const Fields qf(*q_json, f.Name("quality"));
    if (const json* rms = qf.Find("reprojection_rms_px"); rms && !rms->is_null()) {
      MIMIC_RETURN_IF_ERROR(qf.Number("reprojection_rms_px", &quality->reprojection_rms_px));
      if (quality->reprojection_rms_px < 0.0) {
        return qf.Error("reprojection_rms_px", "must be non-negative (or null: unknown)");
      }
    }
    if (qf.Find("observations")) {
      MIMIC_RETURN_IF_ERROR(qf.Integer("observations", 0, 2000000000, &quality->observations));
    }
  }
  return Status::Ok();
}

Status ReadWand(const json& wand, const std::string& where, RigCalibration* calibration) {
  if (wand.is_null()) return Status::Ok();
  if (!wand.is_object()) return DataLoss(where + ": must be an object or null");
  const Fields f(wand, where);
  MIMIC_RETURN_IF_ERROR(f.Number("length_mm", &calibration->wand_length_mm));
  if (!(calibration->wand_length_mm > 0.0)) return f.Error("length_mm", "must be a positive number");
  MIMIC_RETURN_IF_ERROR(f.Integer("frames", 0, 2000000000, &calibration->wand_frames));
  MIMIC_RETURN_IF_ERROR(f.Number("length_error_mean_mm", &calibration->wand_length_error_mean_mm));
  if (const json* sd = f.Find("length_error_sd_mm"); sd && !sd->is_null()) {
    MIMIC_RETURN_IF_ERROR(f.Number("length_error_sd_mm", &calibration->wand_length_error_sd_mm));
    if (calibration->wand_length_error_sd_mm < 0.0) {
      return f.Error("length_error_sd_mm", "must be non-negative (or null: unknown)");
    }
  }
  return Status::Ok();
}

nlohmann::ordered_json OptionalNumber(double value) {
  return value < 0.0 ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(value);
}

bool AllFinite(const CameraModel& c) {
  const CameraIntrinsics& k = c.intrinsics;
  bool finite = std::isfinite(k.fx) && std::isfinite(k.fy) && std::isfinite(k.cx) && std::isfinite(k.cy) &&
                c.world_to_camera.matrix().allFinite();
  for (double d : k.distortion) finite = finite && std::isfinite(d);
  return finite;
}

}  // namespace

std::string UtcTimestamp() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof(text), "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

Result<RigCalibration> ParseRigCalibration(std::string_view text, std::string_view source) {
  const std::string where(source);
  auto parsed = ParseJsonText(text, source, StatusCode::kDataLoss);
  if (!parsed.ok()) return parsed.status();
  const json& doc = *parsed;
  if (!doc.is_object()) return DataLoss(where + ": must be a JSON object");
  const Fields f(doc, where);
  const json* format = f.Find("format");
  if (!format || *format != "mimic-calibration") {
    return f.Error("format", "must be \"mimic-calibration\" (is this a calibration file?)");
  }
  const json* version = f.Find("version");
  if (!version || !version->is_number_integer()) return f.Error("version", "must be an integer");
  if (version->get<int64_t>() != kCalibrationFileVersion) {
    return Unsupported(f.Name("version") + ": " + version->dump() + " is not a version this mimic reads (" +
                       std::to_string(kCalibrationFileVersion) + ")");
  }
  RigCalibration calibration;
  if (const json* created = f.Find("created"); created) {
    if (!created->is_string()) return f.Error("created", "must be a string (ISO 8601 UTC)");
    calibration.created = created->get<std::string>();
  }
  const json* cameras = f.Find("cameras");
  if (!cameras || !cameras->is_array() || cameras->empty()) {
    return f.Error("cameras", "must be a non-empty array");
  }
  std::set<std::string> seen;
  for (size_t i = 0; i < cameras->size(); ++i) {
    const std::string item_where = f.Name("cameras") + "[" + std::to_string(i) + "]";
    CameraModel camera;
    CameraQuality quality;
    MIMIC_RETURN_IF_ERROR(ReadCamera((*cameras)[i], item_where, &camera, &quality));
    if (!seen.insert(camera.id).second) {
      return DataLoss(item_where + ".id: \"" + camera.id + "\" appears twice");
    }
    calibration.cameras.push_back(std::move(camera));
    calibration.quality.push_back(quality);
  }
  if (const json* wand = f.Find("wand"); wand) {
    MIMIC_RETURN_IF_ERROR(ReadWand(*wand, f.Name("wand"), &calibration));
  }
  if (const json* board = f.Find("board"); board && !board->is_null()) {
    auto options = BoardFromJson(*board, f.Name("board"));
    if (!options.ok()) return options.status();
    calibration.board = *options;
  }
  return calibration;
}

Result<RigCalibration> ReadRigCalibration(const std::filesystem::path& path) {
  return ParseTextFile<RigCalibration>(path, &ParseRigCalibration);
}

Status WriteRigCalibration(const std::filesystem::path& path, const RigCalibration& calibration) {
  const std::string where = path.string();
  if (calibration.cameras.empty())
    return InvalidArgument(where + ": a calibration needs at least one camera");
  if (calibration.quality.size() != calibration.cameras.size() && !calibration.quality.empty()) {
    return InvalidArgument(where + ": quality for " + std::to_string(calibration.quality.size()) +
                           " cameras, but " + std::to_string(calibration.cameras.size()) + " cameras");
  }
  nlohmann::ordered_json cameras = nlohmann::ordered_json::array();
  std::set<std::string> seen;
  for (size_t i = 0; i < calibration.cameras.size(); ++i) {
    const CameraModel& c = calibration.cameras[i];
    const CameraIntrinsics& k = c.intrinsics;
    const std::string name = where + ": camera \"" + c.id + "\"";
    if (c.id.empty()) return InvalidArgument(where + ": camera " + std::to_string(i) + " has no id");
    if (!seen.insert(c.id).second) return InvalidArgument(name + " appears twice");
    if (k.width < 1 || k.height < 1 || k.width > 65535 || k.height > 65535 || !(k.fx > 0.0) ||
        !(k.fy > 0.0) || !AllFinite(c)) {
      return InvalidArgument(name + ": image size, focal lengths or pose out of range or not finite");
    }
    const Eigen::Matrix3d r = c.world_to_camera.linear();
    if (!(r.transpose() * r).isIdentity(1e-6) || !(r.determinant() > 0.0)) {
      return InvalidArgument(name + ": world_to_camera is not a rotation and translation");
    }
    const Eigen::Quaterniond q(r);
    const Eigen::Vector3d t = c.world_to_camera.translation();
    const CameraQuality quality = calibration.quality.empty() ? CameraQuality() : calibration.quality[i];
    cameras.push_back(
        {{"id", c.id},
         {"width", k.width},
         {"height", k.height},
         {"fx", k.fx},
         {"fy", k.fy},
         {"cx", k.cx},
         {"cy", k.cy},
         {"distortion", k.distortion},
         {"world_to_camera",
          {{"rotation_wxyz", {q.w(), q.x(), q.y(), q.z()}}, {"translation_mm", {t.x(), t.y(), t.z()}}}},
         {"quality",
          {{"reprojection_rms_px", OptionalNumber(quality.reprojection_rms_px)},
           {"observations", quality.observations}}}});
  }
  nlohmann::ordered_json doc = {
      {"format", "mimic-calibration"},
      {"version", kCalibrationFileVersion},
      {"created", calibration.created.empty() ? UtcTimestamp() : calibration.created},
      {"cameras", std::move(cameras)},
  };
  if (calibration.wand_length_mm > 0.0) {
    doc["wand"] = {{"length_mm", calibration.wand_length_mm},
                   {"frames", calibration.wand_frames},
                   {"length_error_mean_mm", calibration.wand_length_error_mean_mm},
                   {"length_error_sd_mm", OptionalNumber(calibration.wand_length_error_sd_mm)}};
  } else {
    doc["wand"] = nullptr;
  }
  if (calibration.board) {
    if (Status valid = calibration.board->Validate(); !valid.ok()) {
      return InvalidArgument(where + ": " + valid.message());
    }
    doc["board"] = BoardToJson(*calibration.board);
  } else {
    doc["board"] = nullptr;
  }
  return WriteFileAtomically(path, doc.dump(2) + "\n");
}

Result<std::vector<size_t>> MatchCameras(const RigCalibration& calibration,
                                         std::span<const std::string> ids,
                                         std::string_view source) {
  std::vector<size_t> indices;
  std::vector<std::string> unknown;
  std::set<std::string> seen;
  for (const std::string& id : ids) {
    if (!seen.insert(id).second) {
      return InvalidArgument(std::string(source) + ": camera \"" + id + "\" is listed twice by the source");
    }
    size_t found = calibration.cameras.size();
    for (size_t i = 0; i < calibration.cameras.size(); ++i) {
      if (calibration.cameras[i].id == id) found = i;
    }
    if (found == calibration.cameras.size()) unknown.push_back(id);
    indices.push_back(found);
  }
  if (!unknown.empty()) {
    std::string message = std::string(source) + ": not calibrated for camera";
    message += unknown.size() > 1 ? "s " : " ";
    for (size_t i = 0; i < unknown.size(); ++i) message += (i ? ", \"" : "\"") + unknown[i] + "\"";
    message += "; it holds ";
    for (size_t i = 0; i < calibration.cameras.size(); ++i) {
      message += (i ? ", \"" : "\"") + calibration.cameras[i].id + "\"";
    }
    if (calibration.cameras.empty()) message += "no cameras";
    return FailedPrecondition(message + " (calibrate these cameras, or use the calibration made for them)");
  }
  return indices;
}

}  // namespace mimic::calib
