#include "mimic/speech/textgrid.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <optional>
#include <system_error>

#include "mimic/core/text_file.h"

namespace mimic::speech {
namespace {

// Intervals closer than this count as touching (Praat writes times to 15-17 digits, other tools to
// fewer).
constexpr double kTimeTolerance = 1e-6;

// The fewest significant digits, 15 to 17, that read back to the same double: what Praat writes.
std::string FormatNumber(double value) {
  char buffer[32];
  int precision = 15;
  while (true) {
    const auto written =
        std::to_chars(buffer, buffer + sizeof buffer, value, std::chars_format::general, precision);
    double back = 0;
    std::from_chars(buffer, written.ptr, back);
    if (back == value || precision == 17) return std::string(buffer, written.ptr);
    ++precision;
  }
}

std::string Quote(std::string_view text) {
  std::string quoted = "\"";
  for (char c : text) {
    quoted += c;
    if (c == '"') quoted += '"';
  }
  return quoted + "\"";
}

std::string Seconds(double t) { return FormatNumber(t) + " s"; }
std::string Span(double xmin, double xmax) { return "(" + Seconds(xmin) + " to " + Seconds(xmax) + ")"; }

void AppendUtf8(uint32_t code_point, std::string* out) {
  if (code_point < 0x80) {
    *out += char(code_point);
  } else if (code_point < 0x800) {
    *out += char(0xC0 | (code_point >> 6));
    *out += char(0x80 | (code_point & 0x3F));
  } else if (code_point < 0x10000) {
    *out += char(0xE0 | (code_point >> 12));
    *out += char(0x80 | ((code_point >> 6) & 0x3F));
    *out += char(0x80 | (code_point & 0x3F));
  } else {
    *out += char(0xF0 | (code_point >> 18));
    *out += char(0x80 | ((code_point >> 12) & 0x3F));
    *out += char(0x80 | ((code_point >> 6) & 0x3F));
    *out += char(0x80 | (code_point & 0x3F));
  }
}

// UTF-16 after its byte-order mark, to UTF-8. Offsets in errors count from the file's first byte.
Result<std::string> Utf16ToUtf8(std::string_view bytes, bool big_endian, std::string_view source) {
  if (bytes.size() % 2 != 0) {
    return DataLoss(std::string(source) + ": UTF-16 text with an odd number of bytes (cut short?)");
  }
  const auto unit_at = [&](size_t i) {
    const auto hi = uint8_t(bytes[big_endian ? i : i + 1]);
    const auto lo = uint8_t(bytes[big_endian ? i + 1 : i]);
    return uint32_t(hi << 8 | lo);
  };
  std::string utf8;
  utf8.reserve(bytes.size() / 2);
  for (size_t i = 0; i < bytes.size(); i += 2) {
    uint32_t unit = unit_at(i);
    if (unit >= 0xD800 && unit <= 0xDBFF && i + 3 < bytes.size()) {
      const uint32_t low = unit_at(i + 2);
      if (low >= 0xDC00 && low <= 0xDFFF) {
        AppendUtf8(0x10000 + ((unit - 0xD800) << 10) + (low - 0xDC00), &utf8);
        i += 2;
        continue;
      }
    }
    if (unit >= 0xD800 && unit <= 0xDFFF) {
      return DataLoss(std::string(source) + ": byte " + std::to_string(i + 2) +
                      ": unpaired UTF-16 surrogate; the file is damaged");
    }
    AppendUtf8(unit, &utf8);
  }
  return utf8;
}

// The byte offset of the first invalid UTF-8 sequence (overlong forms, surrogates and code points
// past U+10FFFF included), or nullopt.
std::optional<size_t> InvalidUtf8At(std::string_view text) {
  size_t i = 0;
  while (i < text.size()) {
    const auto lead = uint8_t(text[i]);
    size_t length = 0;
    uint32_t code_point = 0, minimum = 0;
    if (lead < 0x80) {
      ++i;
      continue;
    } else if ((lead & 0xE0) == 0xC0) {
      length = 2, code_point = lead & 0x1F, minimum = 0x80;
    } else if ((lead & 0xF0) == 0xE0) {
      length = 3, code_point = lead & 0x0F, minimum = 0x800;
    } else if ((lead & 0xF8) == 0xF0) {
      length = 4, code_point = lead & 0x07, minimum = 0x10000;
    } else {
      return i;
    }
    if (i + length > text.size()) return i;
    for (size_t k = 1; k < length; ++k) {
      const auto next = uint8_t(text[i + k]);
      if ((next & 0xC0) != 0x80) return i;
      code_point = code_point << 6 | (next & 0x3F);
    }
    if (code_point < minimum || code_point > 0x10FFFF || (code_point >= 0xD800 && code_point <= 0xDFFF)) {
      return i;
    }
    i += length;
  }
  return std::nullopt;
}

// The text as UTF-8 without a byte-order mark.
Result<std::string> DecodeText(std::string_view bytes, std::string_view source) {
  if (bytes.starts_with("\xFE\xFF")) return Utf16ToUtf8(bytes.substr(2), true, source);
  if (bytes.starts_with("\xFF\xFE")) return Utf16ToUtf8(bytes.substr(2), false, source);
  size_t skipped = 0;
  if (bytes.starts_with("\xEF\xBB\xBF")) skipped = 3;
  if (const auto bad = InvalidUtf8At(bytes.substr(skipped))) {
    return DataLoss(std::string(source) + ": byte " + std::to_string(*bad + skipped) +
                    ": not valid UTF-8, and no UTF-16 byte-order mark");
  }
  return std::string(bytes.substr(skipped));
}

struct Token {
  enum class Kind { kEnd, kNumber, kBadNumber, kString, kFlag };
  Kind kind = Kind::kEnd;
  double number = 0;
  std::string text;     // kString: unescaped; kBadNumber: as written
  bool exists = false;  // kFlag: <exists> rather than <absent>
  int line = 0;
};

std::string Describe(const Token& token) {
  switch (token.kind) {
    case Token::Kind::kEnd: return "the end of the file";
    case Token::Kind::kNumber: return "number " + FormatNumber(token.number);
    case Token::Kind::kBadNumber: return "'" + token.text.substr(0, 40) + "', which is not a number";
    case Token::Kind::kString: return "text " + Quote(token.text.substr(0, 40));
    case Token::Kind::kFlag: return token.exists ? "<exists>" : "<absent>";
  }
  return {};
}

// Praat's text-file tokens: free-standing numbers, "strings" ("" inside is a quote), the flags
// <exists> and <absent>. `!` starts a comment to the end of the line and all other text ("xmin =",
// "item [1]:") is commentary, which is what lets one reader take the long and the short format.
class Tokenizer {
 public:
  Tokenizer(std::string_view text, std::string_view source) : text_(text), source_(source) {}

  Result<Token> Next() {
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '\n' || c == '\r') {
        SkipLineEnd();
      } else if (c == ' ' || c == '\t' || c == '\f' || c == '\v') {
        ++pos_;
      } else if (c == '!') {
        while (pos_ < text_.size() && text_[pos_] != '\n' && text_[pos_] != '\r') ++pos_;
      } else if (c == '"') {
        return ReadString();
      } else {
        std::optional<Token> token = ReadWord();
        if (token) return *token;
      }
    }
    Token end;
    end.line = line_;
    return end;
  }

 private:
  void SkipLineEnd() {
    // CR LF, LF and a lone CR each end one line.
    if (text_[pos_] == '\r' && pos_ + 1 < text_.size() && text_[pos_ + 1] == '\n') ++pos_;
    ++pos_;
    ++line_;
  }

  Result<Token> ReadString() {
    Token token;
    token.kind = Token::Kind::kString;
    token.line = line_;
    ++pos_;
    while (true) {
      if (pos_ >= text_.size()) {
        return DataLoss(std::string(source_) + ": line " + std::to_string(token.line) +
                        ": text in quotes never ends (file cut short?)");
      }
      const char c = text_[pos_];
      if (c == '"') {
        if (pos_ + 1 < text_.size() && text_[pos_ + 1] == '"') {
          token.text += '"';
          pos_ += 2;
          continue;
        }
        ++pos_;
        return token;
      }
      if (c == '\n' || (c == '\r' && (pos_ + 1 >= text_.size() || text_[pos_ + 1] != '\n'))) ++line_;
      token.text += c;
      ++pos_;
    }
  }

  // A run of text up to a space, quote or comment: a flag, a number, or commentary (nullopt).
  std::optional<Token> ReadWord() {
    const size_t start = pos_;
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v' || c == '"' || c == '!') {
        break;
      }
      ++pos_;
    }
    const std::string_view word = text_.substr(start, pos_ - start);
    Token token;
    token.line = line_;
    if (word == "<exists>" || word == "<absent>") {
      token.kind = Token::Kind::kFlag;
      token.exists = word == "<exists>";
      return token;
    }
    const auto is_digit = [](char c) { return c >= '0' && c <= '9'; };
    size_t digits_from = 0;
    if (word[0] == '+' || word[0] == '-') digits_from = 1;
    if (digits_from < word.size() && word[digits_from] == '.') ++digits_from;
    if (digits_from >= word.size() || !is_digit(word[digits_from])) return std::nullopt;
    const char* begin = word.data() + (word[0] == '+' ? 1 : 0);
    const char* end = word.data() + word.size();
    const auto [ptr, ec] = std::from_chars(begin, end, token.number);
    if (ec == std::errc() && ptr == end && std::isfinite(token.number)) {
      token.kind = Token::Kind::kNumber;
    } else {
      token.kind = Token::Kind::kBadNumber;
      token.text = std::string(word);
    }
    return token;
  }

  std::string_view text_;
  std::string_view source_;
  size_t pos_ = 0;
  int line_ = 1;
};

std::string TierName(size_t index, std::string_view name) {
  return "tier " + std::to_string(index + 1) + " " + Quote(name);
}

// The token grammar of a TextGrid, the same for both formats:
//   "ooTextFile" "TextGrid" xmin xmax <exists> ntiers tier{ntiers}   (or <absent> and the end)
//   tier := "IntervalTier" name xmin xmax n (xmin xmax text){n} | "TextTier" name xmin xmax n (time mark){n}
class Parser {
 public:
  Parser(std::string_view text, std::string_view source) : tokens_(text, source), source_(source) {}

  Result<TextGrid> Parse() {
    Token token;
    MIMIC_RETURN_IF_ERROR(Next(&token));
    if (token.kind == Token::Kind::kString && token.text == "Praat chronological TextGrid text file") {
      return Unsupported(std::string(source_) +
                         ": Praat's chronological TextGrid format; save it from Praat as a text file");
    }
    if (token.kind != Token::Kind::kString ||
        (token.text != "ooTextFile" && token.text != "ooTextFile short")) {
      return Expected(token, "File type = \"ooTextFile\" first (not a Praat text file?)");
    }
    MIMIC_RETURN_IF_ERROR(Next(&token));
    if (token.kind != Token::Kind::kString) return Expected(token, "the object class");
    if (token.text != "TextGrid") {
      return Unsupported(std::string(source_) + ": a Praat " + Quote(token.text) + " file, not a TextGrid");
    }
    TextGrid grid;
    MIMIC_RETURN_IF_ERROR(Number("the grid's start time (xmin)", &grid.xmin));
    MIMIC_RETURN_IF_ERROR(Number("the grid's end time (xmax)", &grid.xmax));
    MIMIC_RETURN_IF_ERROR(Next(&token));
    if (token.kind != Token::Kind::kFlag) return Expected(token, "tiers? <exists> or <absent>");
    if (token.exists) {
      size_t tier_count = 0;
      MIMIC_RETURN_IF_ERROR(Count("the number of tiers", &tier_count));
      for (size_t t = 0; t < tier_count; ++t) {
        TextGridTier tier;
        MIMIC_RETURN_IF_ERROR(Tier(t, tier_count, grid.tiers.empty() ? nullptr : &grid.tiers.back(), &tier));
        grid.tiers.push_back(std::move(tier));
      }
    }
    where_.clear();
    MIMIC_RETURN_IF_ERROR(Next(&token));
    if (token.kind != Token::Kind::kEnd) {
      std::string what = "unexpected " + Describe(token) + " after the last tier";
      if (!grid.tiers.empty()) what = CountMismatch(grid.tiers.size() - 1, grid.tiers.back()) + "? " + what;
      return Error(token, what);
    }
    MIMIC_RETURN_IF_ERROR(ValidateTextGrid(grid, source_));
    return grid;
  }

 private:
  // "tier 1 "phones" has more intervals than its count of 3", for a count that does not match.
  static std::string CountMismatch(size_t index, const TextGridTier& tier) {
    const bool intervals = tier.kind == TextGridTier::Kind::kInterval;
    return TierName(index, tier.name) + " has more " + (intervals ? "intervals" : "points") +
           " than its count of " + std::to_string(intervals ? tier.intervals.size() : tier.points.size());
  }

  Status Tier(size_t index, size_t tier_count, const TextGridTier* previous, TextGridTier* tier) {
    where_ = "tier " + std::to_string(index + 1) + " of " + std::to_string(tier_count) + ": ";
    Token token;
    MIMIC_RETURN_IF_ERROR(Next(&token));
    if (token.kind == Token::Kind::kNumber && previous != nullptr) {
      where_.clear();
      return Error(token,
                   CountMismatch(index - 1, *previous) + ": found " + Describe(token) + " where tier " +
                       std::to_string(index + 1) + "'s class should be");
    }
    if (token.kind == Token::Kind::kEnd) {
      return Error(token,
                   "the file ends after " + std::to_string(index) + " of " + std::to_string(tier_count) +
                       " tiers (cut short, or a wrong tier count?)");
    }
    if (token.kind != Token::Kind::kString || (token.text != "IntervalTier" && token.text != "TextTier")) {
      return Expected(token, "the tier's class, \"IntervalTier\" or \"TextTier\"");
    }
    tier->kind = token.text == "IntervalTier" ? TextGridTier::Kind::kInterval : TextGridTier::Kind::kPoint;
    MIMIC_RETURN_IF_ERROR(Next(&token));
    if (token.kind != Token::Kind::kString) return Expected(token, "the tier's name");
    tier->name = token.text;
    where_ = TierName(index, tier->name) + ": ";
    MIMIC_RETURN_IF_ERROR(Number("the tier's start time (xmin)", &tier->xmin));
    MIMIC_RETURN_IF_ERROR(Number("the tier's end time (xmax)", &tier->xmax));
    const bool intervals = tier->kind == TextGridTier::Kind::kInterval;
    size_t count = 0;
    MIMIC_RETURN_IF_ERROR(Count(intervals ? "the number of intervals" : "the number of points", &count));
    const std::string tier_where = where_;
    for (size_t i = 0; i < count; ++i) {
      where_ = tier_where + (intervals ? "interval " : "point ") + std::to_string(i + 1) + " of " +
               std::to_string(count) + ": ";
      if (intervals) {
        TextGridInterval interval;
        MIMIC_RETURN_IF_ERROR(Number("the start time (xmin)", &interval.xmin));
        MIMIC_RETURN_IF_ERROR(Number("the end time (xmax)", &interval.xmax));
        MIMIC_RETURN_IF_ERROR(Text("the interval's text", &interval.text));
        tier->intervals.push_back(std::move(interval));
      } else {
        TextGridPoint point;
        MIMIC_RETURN_IF_ERROR(Number("the time (number)", &point.time));
        MIMIC_RETURN_IF_ERROR(Text("the mark", &point.mark));
        tier->points.push_back(std::move(point));
      }
    }
    return Status::Ok();
  }

  Status Next(Token* token) {
    Result<Token> next = tokens_.Next();
    if (!next.ok()) return next.status();
    *token = std::move(next).value();
    return Status::Ok();
  }

  Status Number(std::string_view what, double* value) {
    Token token;
    MIMIC_RETURN_IF_ERROR(Next(&token));
    if (token.kind != Token::Kind::kNumber) return Expected(token, what);
    *value = token.number;
    return Status::Ok();
  }

  Status Count(std::string_view what, size_t* count) {
    Token token;
    MIMIC_RETURN_IF_ERROR(Next(&token));
    // Any count past this is a damaged file; the bound keeps size_t conversion exact.
    constexpr double kMaxCount = 1e12;
    if (token.kind != Token::Kind::kNumber || token.number < 0 || token.number > kMaxCount ||
        token.number != std::floor(token.number)) {
      return Expected(token, std::string(what) + ", a whole number");
    }
    *count = size_t(token.number);
    return Status::Ok();
  }

  Status Text(std::string_view what, std::string* text) {
    Token token;
    MIMIC_RETURN_IF_ERROR(Next(&token));
    if (token.kind != Token::Kind::kString) return Expected(token, std::string(what) + " in quotes");
    *text = std::move(token.text);
    return Status::Ok();
  }

  Status Error(const Token& token, const std::string& what) const {
    return DataLoss(std::string(source_) + ": line " + std::to_string(token.line) + ": " + where_ + what);
  }
  Status Expected(const Token& token, std::string_view what) const {
    return Error(token, "expected " + std::string(what) + ", found " + Describe(token));
  }

  Tokenizer tokens_;
  std::string_view source_;
  std::string where_;  // "tier 2 "phones": interval 3 of 9: ", for errors
};

Status CheckIntervals(const TextGridTier& tier, const std::string& where) {
  for (size_t i = 0; i < tier.intervals.size(); ++i) {
    const TextGridInterval& interval = tier.intervals[i];
    const std::string at =
        where + "interval " + std::to_string(i + 1) + " " + Span(interval.xmin, interval.xmax);
    if (!std::isfinite(interval.xmin) || !std::isfinite(interval.xmax))
      return DataLoss(at + ": a time is not finite");
    if (interval.xmax <= interval.xmin) {
      return DataLoss(at +
                      (interval.xmax == interval.xmin ? ": has zero length" : ": ends before it starts"));
    }
    if (interval.xmin < tier.xmin - kTimeTolerance || interval.xmax > tier.xmax + kTimeTolerance) {
      return DataLoss(at + ": lies outside its tier " + Span(tier.xmin, tier.xmax));
    }
    if (i == 0) continue;
    const TextGridInterval& previous = tier.intervals[i - 1];
    const std::string previous_name =
        "interval " + std::to_string(i) + " " + Span(previous.xmin, previous.xmax);
    if (interval.xmin < previous.xmin)
      return DataLoss(at + ": starts before " + previous_name + "; not sorted");
    if (interval.xmin < previous.xmax - kTimeTolerance) return DataLoss(at + ": overlaps " + previous_name);
    if (interval.xmin > previous.xmax + kTimeTolerance) {
      return DataLoss(at + ": leaves a gap of " + Seconds(interval.xmin - previous.xmax) + " after " +
                      previous_name);
    }
  }
  return Status::Ok();
}

Status CheckPoints(const TextGridTier& tier, const std::string& where) {
  for (size_t i = 0; i < tier.points.size(); ++i) {
    const double time = tier.points[i].time;
    const std::string at = where + "point " + std::to_string(i + 1) + " (" + Seconds(time) + ")";
    if (!std::isfinite(time)) return DataLoss(at + ": the time is not finite");
    if (time < tier.xmin - kTimeTolerance || time > tier.xmax + kTimeTolerance) {
      return DataLoss(at + ": lies outside its tier " + Span(tier.xmin, tier.xmax));
    }
    if (i > 0 && time <= tier.points[i - 1].time) {
      return DataLoss(at + ": is not after point " + std::to_string(i) + " (" +
                      Seconds(tier.points[i - 1].time) + "); points must increase");
    }
  }
  return Status::Ok();
}

void AppendLine(std::string* out, int indent, std::string_view text) {
  out->append(size_t(indent), ' ');
  out->append(text);
  out->push_back('\n');
}

}  // namespace

const TextGridTier* TextGrid::FindTier(std::string_view name) const {
  for (const TextGridTier& tier : tiers) {
    if (tier.name == name) return &tier;
  }
  return nullptr;
}

Status ValidateTextGrid(const TextGrid& grid, std::string_view source) {
  const std::string prefix = std::string(source) + ": ";
  if (!std::isfinite(grid.xmin) || !std::isfinite(grid.xmax) || grid.xmax <= grid.xmin) {
    return DataLoss(prefix + "the grid's time range " + Span(grid.xmin, grid.xmax) +
                    " is empty or not finite");
  }
  for (size_t t = 0; t < grid.tiers.size(); ++t) {
    const TextGridTier& tier = grid.tiers[t];
    const std::string where = prefix + TierName(t, tier.name) + ": ";
    if (!std::isfinite(tier.xmin) || !std::isfinite(tier.xmax) || tier.xmax <= tier.xmin) {
      return DataLoss(where + "its time range " + Span(tier.xmin, tier.xmax) + " is empty or not finite");
    }
    if (tier.xmin < grid.xmin - kTimeTolerance || tier.xmax > grid.xmax + kTimeTolerance) {
      return DataLoss(where + "its time range " + Span(tier.xmin, tier.xmax) + " lies outside the grid's " +
                      Span(grid.xmin, grid.xmax));
    }
    MIMIC_RETURN_IF_ERROR(tier.kind == TextGridTier::Kind::kInterval ? CheckIntervals(tier, where)
                                                                     : CheckPoints(tier, where));
  }
  return Status::Ok();
}

Result<TextGrid> ParseTextGrid(std::string_view bytes, std::string_view source) {
  if (bytes.starts_with("ooBinaryFile")) {
    return Unsupported(std::string(source) + ": a binary Praat file; save it from Praat as a text file");
  }
  Result<std::string> text = DecodeText(bytes, source);
  if (!text.ok()) return text.status();
  return Parser(*text, source).Parse();
}

Result<TextGrid> ReadTextGrid(const std::filesystem::path& path) {
  return ParseTextFile<TextGrid>(path, &ParseTextGrid);
}

std::string FormatTextGrid(const TextGrid& grid, TextGridFormat format) {
  // Long-format lines that carry a value end in a space, as Praat writes them.
  const bool long_format = format == TextGridFormat::kLong;
  std::string out = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n";
  const auto value = [&](int indent, std::string_view key, const std::string& formatted) {
    if (long_format) {
      AppendLine(&out, indent, std::string(key) + " = " + formatted + " ");
    } else {
      AppendLine(&out, 0, formatted);
    }
  };
  const auto label = [&](int indent, const std::string& text) {
    if (long_format) AppendLine(&out, indent, text);
  };
  value(0, "xmin", FormatNumber(grid.xmin));
  value(0, "xmax", FormatNumber(grid.xmax));
  const std::string flag = grid.tiers.empty() ? "<absent>" : "<exists>";
  if (long_format) {
    AppendLine(&out, 0, "tiers? " + flag + " ");
  } else {
    AppendLine(&out, 0, flag);
  }
  if (grid.tiers.empty()) return out;
  value(0, "size", std::to_string(grid.tiers.size()));
  label(0, "item []: ");
  for (size_t t = 0; t < grid.tiers.size(); ++t) {
    const TextGridTier& tier = grid.tiers[t];
    const bool intervals = tier.kind == TextGridTier::Kind::kInterval;
    label(4, "item [" + std::to_string(t + 1) + "]:");
    value(8, "class", intervals ? "\"IntervalTier\"" : "\"TextTier\"");
    value(8, "name", Quote(tier.name));
    value(8, "xmin", FormatNumber(tier.xmin));
    value(8, "xmax", FormatNumber(tier.xmax));
    if (intervals) {
      value(8, "intervals: size", std::to_string(tier.intervals.size()));
      for (size_t i = 0; i < tier.intervals.size(); ++i) {
        label(8, "intervals [" + std::to_string(i + 1) + "]:");
        value(12, "xmin", FormatNumber(tier.intervals[i].xmin));
        value(12, "xmax", FormatNumber(tier.intervals[i].xmax));
        value(12, "text", Quote(tier.intervals[i].text));
      }
    } else {
      value(8, "points: size", std::to_string(tier.points.size()));
      for (size_t i = 0; i < tier.points.size(); ++i) {
        label(8, "points [" + std::to_string(i + 1) + "]:");
        value(12, "number", FormatNumber(tier.points[i].time));
        value(12, "mark", Quote(tier.points[i].mark));
      }
    }
  }
  return out;
}

Status WriteTextGrid(const std::filesystem::path& path, const TextGrid& grid, TextGridFormat format) {
  return WriteTextFile(path, FormatTextGrid(grid, format));
}

}  // namespace mimic::speech
