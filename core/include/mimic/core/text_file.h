// Small text files: whole-file reading and writing, and line-and-field reading for the CSV formats
// (template, head track, landmark hints), so they all report errors the same way:
// "<source>: line L, column C (<name>): ...".
#pragma once

#include <charconv>
#include <cmath>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/core/status.h"

namespace mimic {

class CsvLines {
 public:
  CsvLines(std::string_view text, std::string_view source) : text_(text), source_(source) {
    if (text_.starts_with("\xEF\xBB\xBF")) text_.remove_prefix(3);  // a UTF-8 byte-order mark
  }

  // The next non-blank line split at commas, fields trimmed; false at the end of the text.
  bool Next(std::vector<std::string_view>* fields) {
    while (pos_ < text_.size()) {
      size_t end = text_.find('\n', pos_);
      if (end == std::string_view::npos) end = text_.size();
      std::string_view line = text_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++line_;
      line = Trim(line);
      if (line.empty()) continue;
      fields->clear();
      size_t start = 0;
      while (true) {
        const size_t comma = line.find(',', start);
        fields->push_back(
            Trim(line.substr(start, comma == std::string_view::npos ? line.npos : comma - start)));
        if (comma == std::string_view::npos) break;
        start = comma + 1;
      }
      return true;
    }
    return false;
  }

  int line() const { return line_; }

  Status Error(std::string what) const {
    return DataLoss(std::string(source_) + ": line " + std::to_string(line_) + ": " + what);
  }
  Status FieldError(size_t column, std::string_view name, std::string what) const {
    return Error("column " + std::to_string(column + 1) + " (" + std::string(name) + "): " + what);
  }

  // A finite number, or an error naming the field.
  Status Number(std::string_view field, size_t column, std::string_view name, double* value) const {
    const char* begin = field.data();
    const char* end = field.data() + field.size();
    if (!field.empty() && *begin == '+') ++begin;
    const auto [ptr, ec] = std::from_chars(begin, end, *value);
    if (field.empty() || ec != std::errc() || ptr != end || !std::isfinite(*value)) {
      return FieldError(column, name, "not a finite number: '" + std::string(field.substr(0, 40)) + "'");
    }
    return Status::Ok();
  }

 private:
  static std::string_view Trim(std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
    return s;
  }

  std::string_view text_;
  std::string_view source_;
  size_t pos_ = 0;
  int line_ = 0;
};

// The whole file, or an error naming it.
Result<std::string> ReadTextFile(const std::filesystem::path& path);
// Replaces the file so a reader never sees half of it: the bytes go to `<path>.partial`, which is
// flushed and renamed over `path` (and removed on failure). Errors name the file.
Status WriteFileAtomically(const std::filesystem::path& path, std::string_view bytes);
// Replaces the file with `text`, atomically as above.
Status WriteTextFile(const std::filesystem::path& path, std::string_view text);

// Reads `path` and parses it with `parse`, which names the file in its errors.
template <typename T>
Result<T> ParseTextFile(const std::filesystem::path& path,
                        Result<T> (*parse)(std::string_view, std::string_view)) {
  Result<std::string> text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  return parse(*text, path.string());
}

}  // namespace mimic
