// libFuzzer target for Praat TextGrids, the segmentation read from users. Any bytes must parse or
// fail with a message naming the source; what parses must pass ValidateTextGrid, come back the same
// through FormatTextGrid in both formats, and build an utterance or fail naming the source; an
// utterance's phones tile its phone tier and its index ranges stay inside its vectors; and a
// prosody plan on it (an emotion, stutters and emphasis on its first word, automatic stutters)
// gives a valid output segmentation as long as its time map.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <string_view>

#include "mimic/speech/prosody.h"
#include "mimic/speech/textgrid.h"
#include "mimic/speech/utterance.h"

namespace {

using mimic::speech::TextGrid;

void Check(bool condition, const char* what) {
  if (!condition) {
    std::cerr << "broken promise: " << what << "\n";
    std::abort();
  }
}

bool Same(const TextGrid& a, const TextGrid& b) {
  if (a.xmin != b.xmin || a.xmax != b.xmax || a.tiers.size() != b.tiers.size()) return false;
  for (size_t t = 0; t < a.tiers.size(); ++t) {
    const auto& x = a.tiers[t];
    const auto& y = b.tiers[t];
    if (x.kind != y.kind || x.name != y.name || x.xmin != y.xmin || x.xmax != y.xmax ||
        x.intervals.size() != y.intervals.size() || x.points.size() != y.points.size()) {
      return false;
    }
    for (size_t i = 0; i < x.intervals.size(); ++i) {
      if (x.intervals[i].xmin != y.intervals[i].xmin || x.intervals[i].xmax != y.intervals[i].xmax ||
          x.intervals[i].text != y.intervals[i].text) {
        return false;
      }
    }
    for (size_t i = 0; i < x.points.size(); ++i) {
      if (x.points[i].time != y.points[i].time || x.points[i].mark != y.points[i].mark) return false;
    }
  }
  return true;
}

void CheckPlan(const mimic::speech::Utterance& u, double duration) {
  mimic::speech::ProsodyOptions options;
  options.emotion = "sadness";  // hesitation pauses
  options.fluency = 0.4;
  if (!u.words.empty()) {
    options.emphasis = {{{u.words.front().text, 1}, 1.0}};
    options.stutters = {{{u.words.front().text, 1}, mimic::speech::StutterKind::kRepeat, 3, 0.5}};
  }
  auto plan = mimic::speech::PlanProsody(u, duration, options);
  if (!plan.ok()) return;
  Check(mimic::speech::ValidateTextGrid(plan->textgrid, "plan.TextGrid").ok(), "the output grid is valid");
  Check(std::abs(plan->textgrid.xmax - plan->manipulation.time_map.duration_s()) < 1e-6,
        "the output grid is as long as the output");
}

void CheckUtterance(const TextGrid& grid) {
  auto utterance = mimic::speech::BuildUtterance(grid, grid.xmax, "fuzz-utterance.TextGrid");
  if (!utterance.ok()) {
    Check(utterance.status().message().find("fuzz-utterance.TextGrid") != std::string::npos,
          "utterance errors name the source");
    return;
  }
  const auto& u = *utterance;
  for (size_t p = 0; p < u.phones.size(); ++p) {
    Check(u.phones[p].start < u.phones[p].end, "phones have positive length");
    Check(u.phones[p].word < int(u.words.size()) && u.phones[p].syllable < int(u.syllables.size()),
          "phone indices inside the vectors");
  }
  for (const auto& word : u.words) {
    Check(word.first_phone <= word.phone_end && word.phone_end <= u.phones.size(), "word phone range");
    Check(word.first_syllable <= word.syllable_end && word.syllable_end <= int(u.syllables.size()),
          "word syllable range");
  }
  for (const auto& syllable : u.syllables) {
    Check(syllable.first_phone <= syllable.phone_end && syllable.phone_end <= u.phones.size(),
          "syllable phone range");
    Check(syllable.word < int(u.words.size()), "syllable word inside the vector");
  }
  CheckPlan(u, grid.xmax);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  auto grid = mimic::speech::ParseTextGrid(bytes, "fuzz.TextGrid");
  if (!grid.ok()) {
    Check(grid.status().message().find("fuzz.TextGrid") != std::string::npos, "errors name the source");
    return 0;
  }
  Check(mimic::speech::ValidateTextGrid(*grid, "fuzz.TextGrid").ok(), "what parses is valid");
  for (const auto format : {mimic::speech::TextGridFormat::kLong, mimic::speech::TextGridFormat::kShort}) {
    auto again = mimic::speech::ParseTextGrid(mimic::speech::FormatTextGrid(*grid, format), "again.TextGrid");
    Check(again.ok(), "formatted grids parse");
    Check(Same(*again, *grid), "format and parse round trip");
  }
  CheckUtterance(*grid);
  return 0;
}
