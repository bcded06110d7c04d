// Label text helpers the speech module's readers and controls share.
#pragma once

#include <string>
#include <string_view>

namespace mimic::speech {

// Without leading and trailing spaces, tabs and line ends.
inline std::string_view TrimLabel(std::string_view s) {
  const auto space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!s.empty() && space(s.front())) s.remove_prefix(1);
  while (!s.empty() && space(s.back())) s.remove_suffix(1);
  return s;
}

// ASCII letters lowered, every other byte (UTF-8 included) kept.
inline std::string AsciiLower(std::string_view s) {
  std::string lower(s);
  for (char& c : lower) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return lower;
}

}  // namespace mimic::speech
