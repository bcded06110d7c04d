// Praat TextGrid: interval tiers (words, syllables, phones) and point tiers, read from and written to
// Praat's long and short text formats.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/core/status.h"

namespace mimic::speech {

struct TextGridInterval {
  double xmin = 0, xmax = 0;  // seconds
  std::string text;           // UTF-8
};

struct TextGridPoint {
  double time = 0;  // seconds
  std::string mark;
};

struct TextGridTier {
  enum class Kind { kInterval, kPoint };
  Kind kind = Kind::kInterval;
  std::string name;
  double xmin = 0, xmax = 0;
  std::vector<TextGridInterval> intervals;  // kInterval
  std::vector<TextGridPoint> points;        // kPoint
};

struct TextGrid {
  double xmin = 0, xmax = 0;
  std::vector<TextGridTier> tiers;

  const TextGridTier* FindTier(std::string_view name) const;  // exact name; null when absent
};

// Long and short text formats, UTF-8 (with or without BOM) or UTF-16 LE/BE with BOM, any line
// ending. `source` (a file name) starts every error message. Reading errors name the line; the
// checks of ValidateTextGrid follow.
Result<TextGrid> ParseTextGrid(std::string_view bytes, std::string_view source);
Result<TextGrid> ReadTextGrid(const std::filesystem::path& path);

// Finite times; the grid and every tier of positive length, tiers within the grid; intervals of
// positive length, sorted, contiguous within 1e-6 s and within their tier's bounds; points strictly
// increasing and within bounds. Errors name `source`, the tier (1-based index and name) and the
// interval or point (1-based, as Praat numbers them) with its times.
Status ValidateTextGrid(const TextGrid& grid, std::string_view source);

enum class TextGridFormat { kLong, kShort };

// UTF-8, laid out as Praat writes it; numbers in the fewest digits (15 to 17) that read back exactly.
std::string FormatTextGrid(const TextGrid& grid, TextGridFormat format = TextGridFormat::kLong);
// Written to PATH.partial, then renamed.
Status WriteTextGrid(const std::filesystem::path& path,
                     const TextGrid& grid,
                     TextGridFormat format = TextGridFormat::kLong);

}  // namespace mimic::speech
