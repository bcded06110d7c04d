#include "mimic/viewer/image.h"

#include <png.h>

#include <algorithm>
#include <cstring>
#include <string>

namespace mimic::viewer {
namespace {

// libpng's simplified API owns its setjmp handling and reports through `message`.
struct PngImage {
  png_image image{};
  PngImage() { image.version = PNG_IMAGE_VERSION; }
  ~PngImage() { png_image_free(&image); }
  PngImage(const PngImage&) = delete;
  PngImage& operator=(const PngImage&) = delete;
};

}  // namespace

Status WritePng(const std::filesystem::path& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgba.size() != size_t(image.width) * size_t(image.height) * 4) {
    return InvalidArgument(path.string() + ": image is " + std::to_string(image.width) + "x" +
                           std::to_string(image.height) + " with " + std::to_string(image.rgba.size()) +
                           " bytes, not 4 a pixel");
  }
  PngImage png;
  png.image.width = png_uint_32(image.width);
  png.image.height = png_uint_32(image.height);
  png.image.format = PNG_FORMAT_RGBA;
  if (png_image_write_to_file(
          &png.image, path.c_str(), 0, image.rgba.data(), png_int_32(image.width) * 4, nullptr) == 0) {
    return IoError(path.string() + ": cannot write PNG: " + png.image.message);
  }
  return Status::Ok();
}

Result<Image> ReadPng(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return NotFound(path.string() + ": no such file");
  PngImage png;
  if (png_image_begin_read_from_file(&png.image, path.c_str()) == 0) {
    return DataLoss(path.string() + ": not a readable PNG: " + png.image.message);
  }
  png.image.format = PNG_FORMAT_RGBA;
  Image image;
  image.width = int(png.image.width);
  image.height = int(png.image.height);
  image.rgba.resize(PNG_IMAGE_SIZE(png.image));
  if (png_image_finish_read(&png.image, nullptr, image.rgba.data(), 0, nullptr) == 0) {
    return DataLoss(path.string() + ": cannot decode PNG: " + png.image.message);
  }
  return image;
}

Status ContactSheetOptions::Validate() const {
  if (gap_px < 0) return InvalidArgument("contact sheet: gap_px must not be negative");
  return Status::Ok();
}

Result<Image> ContactSheet(std::span<const Image> tiles, int columns, const ContactSheetOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  if (tiles.empty()) return InvalidArgument("contact sheet: no tiles");
  if (columns <= 0) return InvalidArgument("contact sheet: columns must be positive");
  const int tile_w = tiles[0].width;
  const int tile_h = tiles[0].height;
  for (size_t i = 0; i < tiles.size(); ++i) {
    if (tiles[i].width != tile_w || tiles[i].height != tile_h ||
        tiles[i].rgba.size() != size_t(tile_w) * size_t(tile_h) * 4) {
      return InvalidArgument("contact sheet: tile " + std::to_string(i) + " is " +
                             std::to_string(tiles[i].width) + "x" + std::to_string(tiles[i].height) +
                             ", tile 0 is " + std::to_string(tile_w) + "x" + std::to_string(tile_h));
    }
  }
  const int cols = std::min(columns, int(tiles.size()));
  const int rows = (int(tiles.size()) + cols - 1) / cols;
  const int gap = options.gap_px;
  Image sheet;
  sheet.width = cols * tile_w + (cols + 1) * gap;
  sheet.height = rows * tile_h + (rows + 1) * gap;
  sheet.rgba.resize(size_t(sheet.width) * size_t(sheet.height) * 4);
  for (size_t p = 0; p < sheet.rgba.size(); p += 4) {
    std::memcpy(&sheet.rgba[p], options.background.data(), 4);
  }
  const size_t row_bytes = size_t(tile_w) * 4;
  for (size_t i = 0; i < tiles.size(); ++i) {
    const int x0 = gap + int(i) % cols * (tile_w + gap);
    const int y0 = gap + int(i) / cols * (tile_h + gap);
    for (int y = 0; y < tile_h; ++y) {
      std::memcpy(&sheet.rgba[(size_t(y0 + y) * size_t(sheet.width) + size_t(x0)) * 4],
                  &tiles[i].rgba[size_t(y) * row_bytes],
                  row_bytes);
    }
  }
  return sheet;
}

}  // namespace mimic::viewer
