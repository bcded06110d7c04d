#include "mimic/calib/board.h"

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
}

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "mimic/core/json_text.h"
#include "mimic/core/text_file.h"

namespace mimic::calib {
namespace {

using nlohmann::json;

// A tag36h11 tag image is 10 bits wide: a white ring, the black ring and 6 x 6 data bits. The
// black square (8 bits) is the tag size, so one bit is tag_size / 8.
constexpr int kBlackBits = 8;

std::string Number(double v) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.9g", v);
  return text;
}

// Whether bit (x, y) of the black square (0..7, y from the top of the printed tag) is black.
bool BitIsBlack(const apriltag_family_t& family, uint64_t code, int x, int y) {
  if (x == 0 || y == 0 || x == kBlackBits - 1 || y == kBlackBits - 1) return true;
  // The family lists its data bits most significant first, at positions counted from the outer
  // corner of the black ring; the ring itself is position 0.
  for (uint32_t i = 0; i < family.nbits; ++i) {
    if (int(family.bit_x[i]) == x && int(family.bit_y[i]) == y) {
      return ((code >> (family.nbits - 1 - i)) & 1u) == 0;
    }
  }
  return true;
}

Status ReadInt(const json& object, const std::string& where, const char* field, int* value) {
  const auto it = object.find(field);
  if (it == object.end()) return DataLoss(where + "." + field + ": missing");
  if (!it->is_number_integer() || it->get<int64_t>() < -1000000 || it->get<int64_t>() > 1000000) {
    return DataLoss(where + "." + field + ": must be an integer");
  }
  *value = int(it->get<int64_t>());
  return Status::Ok();
}

Status ReadNumber(const json& object, const std::string& where, const char* field, double* value) {
  const auto it = object.find(field);
  if (it == object.end()) return DataLoss(where + "." + field + ": missing");
  if (!it->is_number() || !std::isfinite(it->get<double>())) {
    return DataLoss(where + "." + field + ": must be a finite number");
  }
  *value = it->get<double>();
  return Status::Ok();
}

}  // namespace

Status BoardOptions::Validate() const {
  if (columns < 1 || columns > 100 || rows < 1 || rows > 100) {
    return InvalidArgument("board: columns and rows must lie within 1..100, got " + std::to_string(columns) +
                           " x " + std::to_string(rows));
  }
  if (!(tag_size_mm > 0.0) || !std::isfinite(tag_size_mm) || tag_size_mm > 10000.0) {
    return InvalidArgument("board.tag_size_mm: must lie within (0, 10000] mm, got " + Number(tag_size_mm));
  }
  // Each tag needs its one-bit white quiet zone, so neighbouring black squares are two bits apart.
  if (!(spacing >= 2.0 / kBlackBits) || !std::isfinite(spacing) || spacing > 10.0) {
    return InvalidArgument("board.spacing: must lie within [0.25, 10] (two bits of the tag), got " +
                           Number(spacing));
  }
  if (!(margin_mm >= tag_size_mm / kBlackBits) || !std::isfinite(margin_mm) || margin_mm > 10000.0) {
    return InvalidArgument("board.margin_mm: must be at least one bit of the tag (" +
                           Number(tag_size_mm / kBlackBits) + " mm) and at most 10000, got " +
                           Number(margin_mm));
  }
  if (first_id < 0 || first_id + tag_count() > kTag36h11Codes) {
    return InvalidArgument("board.first_id: tags " + std::to_string(first_id) + ".." +
                           std::to_string(first_id + tag_count() - 1) + " do not all exist in tag36h11 (0.." +
                           std::to_string(kTag36h11Codes - 1) + ")");
  }
  return Status::Ok();
}

int BoardOptions::PointId(int tag_id, int corner) const {
  const int tag = tag_id - first_id;
  if (tag < 0 || tag >= tag_count() || corner < 0 || corner > 3) return -1;
  return 4 * tag + corner;
}

std::vector<Eigen::Vector3d> BoardPoints(const BoardOptions& options) {
  std::vector<Eigen::Vector3d> points;
  points.reserve(size_t(std::max(0, options.point_count())));
  const double s = options.tag_size_mm, pitch = options.pitch_mm();
  for (int row = 0; row < options.rows; ++row) {
    for (int col = 0; col < options.columns; ++col) {
      const double x = col * pitch, y = row * pitch;
      points.emplace_back(x, y, 0.0);
      points.emplace_back(x + s, y, 0.0);
      points.emplace_back(x + s, y + s, 0.0);
      points.emplace_back(x, y + s, 0.0);
    }
  }
  return points;
}

std::vector<BoardRect> BoardBlackRects(const BoardOptions& options) {
  std::vector<BoardRect> rects;
  if (!options.Validate().ok()) return rects;
  std::unique_ptr<apriltag_family_t, void (*)(apriltag_family_t*)> family(tag36h11_create(),
                                                                          tag36h11_destroy);
  const double s = options.tag_size_mm, bit = s / kBlackBits, pitch = options.pitch_mm();
  for (int row = 0; row < options.rows; ++row) {
    for (int col = 0; col < options.columns; ++col) {
      const uint64_t code = family->codes[options.first_id + row * options.columns + col];
      const double left = col * pitch, top = row * pitch + s;
      for (int y = 0; y < kBlackBits; ++y) {
        int x = 0;
        while (x < kBlackBits) {
          if (!BitIsBlack(*family, code, x, y)) {
            ++x;
            continue;
          }
          const int start = x;
          while (x < kBlackBits && BitIsBlack(*family, code, x, y)) ++x;
          rects.push_back({left + start * bit, top - (y + 1) * bit, left + x * bit, top - y * bit});
        }
      }
    }
  }
  return rects;
}

Eigen::Vector2d BoardImage::PixelOf(const Eigen::Vector3d& board_mm) const {
  return {(board_mm.x() + board.margin_mm) * pixels_per_mm - 0.5,
          (board.grid_height_mm() + board.margin_mm - board_mm.y()) * pixels_per_mm - 0.5};
}

Result<BoardImage> RenderBoard(const BoardOptions& options, double pixels_per_mm) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  if (!(pixels_per_mm > 0.0) || !std::isfinite(pixels_per_mm)) {
    return InvalidArgument("board rendering: pixels per mm must be positive, got " + Number(pixels_per_mm));
  }
  const double width = std::ceil(options.sheet_width_mm() * pixels_per_mm - 1e-9);
  const double height = std::ceil(options.sheet_height_mm() * pixels_per_mm - 1e-9);
  if (width < 1.0 || height < 1.0 || width * height > 4e8) {
    return InvalidArgument("board rendering: " + Number(width) + " x " + Number(height) +
                           " pixels is empty or over 400 megapixels");
  }
  BoardImage image;
  image.width = int(width);
  image.height = int(height);
  image.pixels_per_mm = pixels_per_mm;
  image.board = options;
  // Black coverage of each pixel, from the exact overlap of the pixel's square with the rectangles
  // (which never overlap each other).
  std::vector<float> coverage(size_t(image.width) * size_t(image.height), 0.0f);
  for (const BoardRect& r : BoardBlackRects(options)) {
    // Pixel edge coordinates: pixel u spans [u, u + 1].
    const Eigen::Vector2d a = image.PixelOf({r.x0, r.y1, 0.0}).array() + 0.5;
    const Eigen::Vector2d b = image.PixelOf({r.x1, r.y0, 0.0}).array() + 0.5;
    const int u0 = std::max(0, int(std::floor(a.x()))), u1 = std::min(image.width, int(std::ceil(b.x())));
    const int v0 = std::max(0, int(std::floor(a.y()))), v1 = std::min(image.height, int(std::ceil(b.y())));
    for (int v = v0; v < v1; ++v) {
      const double cover_y = std::min(b.y(), v + 1.0) - std::max(a.y(), double(v));
      for (int u = u0; u < u1; ++u) {
        const double cover_x = std::min(b.x(), u + 1.0) - std::max(a.x(), double(u));
        coverage[size_t(v) * size_t(image.width) + size_t(u)] += float(cover_x * cover_y);
      }
    }
  }
  image.pixels.resize(coverage.size());
  for (size_t i = 0; i < coverage.size(); ++i) {
    image.pixels[i] = uint8_t(std::lround(255.0f * (1.0f - std::clamp(coverage[i], 0.0f, 1.0f))));
  }
  return image;
}

nlohmann::ordered_json BoardToJson(const BoardOptions& options) {
  return nlohmann::ordered_json{{"family", "tag36h11"},
                                {"columns", options.columns},
                                {"rows", options.rows},
                                {"tag_size_mm", options.tag_size_mm},
                                {"spacing", options.spacing},
                                {"first_id", options.first_id},
                                {"margin_mm", options.margin_mm}};
}

Result<BoardOptions> BoardFromJson(const json& object, std::string_view where_view) {
  const std::string where(where_view);
  if (!object.is_object()) return DataLoss(where + ": must be an object");
  const auto family = object.find("family");
  if (family == object.end() || *family != "tag36h11") {
    return DataLoss(where + ".family: must be \"tag36h11\"");
  }
  BoardOptions options;
  MIMIC_RETURN_IF_ERROR(ReadInt(object, where, "columns", &options.columns));
  MIMIC_RETURN_IF_ERROR(ReadInt(object, where, "rows", &options.rows));
  MIMIC_RETURN_IF_ERROR(ReadNumber(object, where, "tag_size_mm", &options.tag_size_mm));
  MIMIC_RETURN_IF_ERROR(ReadNumber(object, where, "spacing", &options.spacing));
  MIMIC_RETURN_IF_ERROR(ReadInt(object, where, "first_id", &options.first_id));
  if (object.contains("margin_mm")) {
    MIMIC_RETURN_IF_ERROR(ReadNumber(object, where, "margin_mm", &options.margin_mm));
  }
  if (Status valid = options.Validate(); !valid.ok()) {
    // Validate names the field as "board.<field>"; here the field sits under `where`.
    const std::string& message = valid.message();
    return DataLoss(where + (message.starts_with("board.") ? message.substr(5) : ": " + message));
  }
  return options;
}

Result<BoardOptions> ParseBoardJson(std::string_view text, std::string_view source) {
  const std::string where(source);
  auto parsed = ParseJsonText(text, source, StatusCode::kDataLoss);
  if (!parsed.ok()) return parsed.status();
  const json& doc = *parsed;
  if (!doc.is_object()) return DataLoss(where + ": must be a JSON object");
  const auto format = doc.find("format");
  if (format == doc.end() || *format != "mimic-board") {
    return DataLoss(where + ".format: must be \"mimic-board\"");
  }
  const auto version = doc.find("version");
  if (version == doc.end() || !version->is_number_integer() || version->get<int64_t>() != 1) {
    return Unsupported(where + ".version: only version 1 is known");
  }
  return BoardFromJson(doc, where);
}

Result<BoardOptions> ReadBoardJson(const std::filesystem::path& path) {
  return ParseTextFile<BoardOptions>(path, &ParseBoardJson);
}

Status WriteBoardJson(const std::filesystem::path& path, const BoardOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  nlohmann::ordered_json doc = {{"format", "mimic-board"}, {"version", 1}};
  const nlohmann::ordered_json fields = BoardToJson(options);
  for (const auto& [key, value] : fields.items()) doc[key] = value;
  return WriteFileAtomically(path, doc.dump(2) + "\n");
}

}  // namespace mimic::calib
