// 8-bit RGBA images: what the renderer reads back, PNG files, and contact sheets of several views.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "mimic/core/status.h"

namespace mimic::viewer {

// Rows top first, 4 bytes a pixel (R, G, B, A), no padding.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgba;

  const uint8_t* Pixel(int x, int y) const { return &rgba[(size_t(y) * size_t(width) + size_t(x)) * 4]; }
};

// Writes an 8-bit RGBA PNG; the error names the file.
Status WritePng(const std::filesystem::path& path, const Image& image);

// Reads any PNG libpng decodes (grey, palette, 16-bit, with or without alpha) as 8-bit RGBA.
Result<Image> ReadPng(const std::filesystem::path& path);

struct ContactSheetOptions {
  int gap_px = 0;                                   // between tiles and around the sheet
  std::array<uint8_t, 4> background{0, 0, 0, 255};  // RGBA shown in the gaps and empty cells

  Status Validate() const;
};

// Lays tiles of one size out left to right, then top to bottom, `columns` to a row. Tiles of
// another size than the first are an error.
Result<Image> ContactSheet(std::span<const Image> tiles,
                           int columns,
                           const ContactSheetOptions& options = {});

}  // namespace mimic::viewer
