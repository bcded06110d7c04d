#include "mimic/speech/utterance.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <initializer_list>

#include "text.h"

namespace mimic::speech {
namespace {

// How far a time may stray past the audio or a boundary into a phone: aligners and resampling round
// times to a few samples.
constexpr double kSlack = 1e-3;

std::string Seconds(double t) {
  char buffer[32];
  const auto written = std::to_chars(buffer, buffer + sizeof buffer, t);
  return std::string(buffer, written.ptr) + " s";
}
std::string Span(double start, double end) { return "(" + Seconds(start) + " to " + Seconds(end) + ")"; }

std::string TierRef(const TextGrid& grid, size_t index) {
  return "tier " + std::to_string(index + 1) + " \"" + grid.tiers[index].name + "\"";
}

std::string IntervalRef(const TextGridTier& tier, size_t index) {
  const TextGridInterval& interval = tier.intervals[index];
  return "interval " + std::to_string(index + 1) + " " + Span(interval.xmin, interval.xmax);
}

std::string TierList(const TextGrid& grid) {
  if (grid.tiers.empty()) return "the grid has no tiers";
  std::string list = "tiers here:";
  for (size_t t = 0; t < grid.tiers.size(); ++t)
    list += (t == 0 ? " \"" : ", \"") + grid.tiers[t].name + "\"";
  return list;
}

// The tier for one role; tier == nullptr when an optional role has none.
struct RoleTier {
  const TextGridTier* tier = nullptr;
  size_t index = 0;
};

Result<RoleTier> FindRoleTier(const TextGrid& grid,
                              std::string_view source,
                              const std::string& requested,
                              std::initializer_list<std::string_view> names,
                              std::string_view role,
                              bool required) {
  std::vector<size_t> candidates;
  for (size_t t = 0; t < grid.tiers.size(); ++t) {
    if (!requested.empty()) {
      if (grid.tiers[t].name == requested) candidates.push_back(t);
      continue;
    }
    const std::string name = AsciiLower(grid.tiers[t].name);
    for (std::string_view wanted : names) {
      // MFA names a speaker's tiers "<speaker> - words", "<speaker> - phones".
      if (name == wanted || name.ends_with(" - " + std::string(wanted))) {
        candidates.push_back(t);
        break;
      }
    }
  }
  if (candidates.empty()) {
    if (!requested.empty()) {
      return NotFound(std::string(source) + ": no tier named \"" + requested + "\" for the " +
                      std::string(role) + " (" + TierList(grid) + ")");
    }
    if (!required) return RoleTier{};
    std::string expected;
    for (std::string_view wanted : names)
      expected += (expected.empty() ? "\"" : ", \"") + std::string(wanted) + "\"";
    return NotFound(std::string(source) + ": no " + std::string(role) + " tier: expected one named " +
                    expected + " or \"<speaker> - " + std::string(*names.begin()) + "\" (" + TierList(grid) +
                    ")");
  }
  if (candidates.size() > 1) {
    return InvalidArgument(std::string(source) + ": " + TierRef(grid, candidates[0]) + " and " +
                           TierRef(grid, candidates[1]) + " could both be the " + std::string(role) +
                           " tier; name the one to use");
  }
  const size_t index = candidates[0];
  if (grid.tiers[index].kind != TextGridTier::Kind::kInterval) {
    return DataLoss(std::string(source) + ": " + TierRef(grid, index) + " is a point tier; the " +
                    std::string(role) + " need an interval tier");
  }
  return RoleTier{&grid.tiers[index], index};
}

Status CheckWithinAudio(const TextGrid& grid, double duration, std::string_view source) {
  const auto outside = [&](double start, double end) { return start < -kSlack || end > duration + kSlack; };
  const std::string audio = " lies outside the audio " + Span(0, duration);
  for (size_t t = 0; t < grid.tiers.size(); ++t) {
    const TextGridTier& tier = grid.tiers[t];
    const std::string where = std::string(source) + ": " + TierRef(grid, t) + ": ";
    for (size_t i = 0; i < tier.intervals.size(); ++i) {
      if (outside(tier.intervals[i].xmin, tier.intervals[i].xmax)) {
        return DataLoss(where + IntervalRef(tier, i) + audio);
      }
    }
    for (size_t i = 0; i < tier.points.size(); ++i) {
      if (outside(tier.points[i].time, tier.points[i].time)) {
        return DataLoss(where + "point " + std::to_string(i + 1) + " (" + Seconds(tier.points[i].time) + ")" +
                        audio);
      }
    }
    if (outside(tier.xmin, tier.xmax))
      return DataLoss(where + "its time range " + Span(tier.xmin, tier.xmax) + audio);
  }
  if (outside(grid.xmin, grid.xmax)) {
    return DataLoss(std::string(source) + ": the grid's time range " + Span(grid.xmin, grid.xmax) + audio);
  }
  return Status::Ok();
}

// A boundary of `role` strictly inside a phone splits it between two words or syllables.
Status CheckNoPhoneCut(const TextGrid& grid,
                       const RoleTier& role,
                       const RoleTier& phone_tier,
                       const std::vector<Phone>& phones,
                       std::string_view source) {
  for (size_t i = 0; i < role.tier->intervals.size(); ++i) {
    const TextGridInterval& interval = role.tier->intervals[i];
    for (const bool at_start : {true, false}) {
      const double boundary = at_start ? interval.xmin : interval.xmax;
      const auto after = std::upper_bound(
          phones.begin(), phones.end(), boundary, [](double t, const Phone& p) { return t < p.start; });
      if (after == phones.begin()) continue;
      const Phone& phone = *(after - 1);
      if (phone.start < boundary - kSlack && phone.end > boundary + kSlack) {
        const auto p = size_t(after - 1 - phones.begin());
        return DataLoss(std::string(source) + ": " + TierRef(grid, role.index) + ": " +
                        IntervalRef(*role.tier, i) + (at_start ? " starts" : " ends") + " inside phone " +
                        IntervalRef(*phone_tier.tier, p) + " '" + phone.label + "' of " +
                        TierRef(grid, phone_tier.index));
      }
    }
  }
  return Status::Ok();
}

// The index of the item (sorted, not overlapping) whose [start, end) holds t, or -1.
template <typename Item>
int Containing(const std::vector<Item>& items, double t) {
  const auto after = std::upper_bound(
      items.begin(), items.end(), t, [](double time, const Item& item) { return time < item.start; });
  if (after == items.begin() || t >= (after - 1)->end) return -1;
  return int(after - 1 - items.begin());
}

// [first, end) of the members whose `owner` is each group; an empty range sits where the group
// starts. Members of a group are contiguous because both are sorted and assigned by midpoint.
template <typename Group, typename Member, typename Index>
void FillRanges(const std::vector<Member>& members,
                int Member::*owner,
                Index Group::*first,
                Index Group::*end,
                std::vector<Group>* groups) {
  for (Group& group : *groups) {
    const auto at = std::lower_bound(
        members.begin(), members.end(), group.start, [](const Member& m, double t) { return m.start < t; });
    group.*first = group.*end = Index(at - members.begin());
  }
  std::vector<bool> seen(groups->size(), false);
  for (size_t i = 0; i < members.size(); ++i) {
    const int g = members[i].*owner;
    if (g < 0) continue;
    Group& group = (*groups)[size_t(g)];
    if (!seen[size_t(g)]) group.*first = Index(i);
    seen[size_t(g)] = true;
    group.*end = Index(i + 1);
  }
}

int StressDigit(std::string_view label) {
  const size_t digit = label.find_last_of("0123456789");
  if (digit == std::string_view::npos || label[digit] > '2') return -1;
  return label[digit] - '0';
}

}  // namespace

Result<Utterance> BuildUtterance(const TextGrid& grid,
                                 double audio_duration,
                                 std::string_view source,
                                 const UtteranceTiers& tiers) {
  if (!std::isfinite(audio_duration) || audio_duration <= 0) {
    return InvalidArgument(std::string(source) + ": the audio's duration " + Seconds(audio_duration) +
                           " is not positive");
  }
  MIMIC_RETURN_IF_ERROR(ValidateTextGrid(grid, source));
  Result<RoleTier> phone_tier =
      FindRoleTier(grid, source, tiers.phones, {"phones", "phone", "phonemes", "segments"}, "phones", true);
  if (!phone_tier.ok()) return phone_tier.status();
  Result<RoleTier> word_tier = FindRoleTier(grid, source, tiers.words, {"words", "word"}, "words", false);
  if (!word_tier.ok()) return word_tier.status();
  Result<RoleTier> syllable_tier =
      FindRoleTier(grid, source, tiers.syllables, {"syllables", "syllable"}, "syllables", false);
  if (!syllable_tier.ok()) return syllable_tier.status();
  MIMIC_RETURN_IF_ERROR(CheckWithinAudio(grid, audio_duration, source));

  const TextGridTier& phone_intervals = *phone_tier->tier;
  const std::string phone_where = std::string(source) + ": " + TierRef(grid, phone_tier->index) + ": ";
  std::vector<std::string> labels;
  for (size_t i = 0; i < phone_intervals.intervals.size(); ++i) {
    labels.push_back(std::string(TrimLabel(phone_intervals.intervals[i].text)));
    if (IsPauseLabel(labels.back())) continue;
    const bool known =
        std::ranges::any_of(std::array{PhoneSet::kArpabet, PhoneSet::kXSampa, PhoneSet::kIpa},
                            [&](PhoneSet set) { return ClassifyPhone(labels.back(), set).ok(); });
    if (!known) {
      return NotFound(phone_where + IntervalRef(phone_intervals, i) + ": unknown phone label '" +
                      labels.back() + "': no ARPAbet, X-SAMPA or IPA phone mimic knows");
    }
  }
  Result<PhoneSet> phone_set = DetectPhoneSet(labels);
  if (!phone_set.ok()) return NotFound(phone_where + phone_set.status().message());

  Utterance utterance;
  utterance.phone_set = *phone_set;
  utterance.duration = audio_duration;
  for (size_t i = 0; i < labels.size(); ++i) {
    Phone phone;
    phone.start = phone_intervals.intervals[i].xmin;
    phone.end = phone_intervals.intervals[i].xmax;
    phone.label = labels[i];
    phone.info = ClassifyPhone(labels[i], *phone_set).value();
    utterance.phones.push_back(std::move(phone));
  }

  if (word_tier->tier != nullptr) {
    MIMIC_RETURN_IF_ERROR(CheckNoPhoneCut(grid, *word_tier, *phone_tier, utterance.phones, source));
    for (const TextGridInterval& interval : word_tier->tier->intervals) {
      if (IsPauseLabel(interval.text)) continue;
      Word word;
      word.start = interval.xmin;
      word.end = interval.xmax;
      word.text = std::string(TrimLabel(interval.text));
      utterance.words.push_back(std::move(word));
    }
  }
  std::vector<int> label_stress;  // from each syllable's label
  if (syllable_tier->tier != nullptr) {
    MIMIC_RETURN_IF_ERROR(CheckNoPhoneCut(grid, *syllable_tier, *phone_tier, utterance.phones, source));
    for (const TextGridInterval& interval : syllable_tier->tier->intervals) {
      if (IsPauseLabel(interval.text)) continue;
      Syllable syllable;
      syllable.start = interval.xmin;
      syllable.end = interval.xmax;
      syllable.text = std::string(TrimLabel(interval.text));
      syllable.word = Containing(utterance.words, 0.5 * (interval.xmin + interval.xmax));
      utterance.syllables.push_back(syllable);
      label_stress.push_back(StressDigit(interval.text));
    }
  }
  for (Phone& phone : utterance.phones) {
    const double middle = 0.5 * (phone.start + phone.end);
    phone.word = Containing(utterance.words, middle);
    phone.syllable = Containing(utterance.syllables, middle);
  }
  FillRanges(utterance.phones, &Phone::word, &Word::first_phone, &Word::phone_end, &utterance.words);
  FillRanges(
      utterance.phones, &Phone::syllable, &Syllable::first_phone, &Syllable::phone_end, &utterance.syllables);
  if (syllable_tier->tier != nullptr) {
    FillRanges(
        utterance.syllables, &Syllable::word, &Word::first_syllable, &Word::syllable_end, &utterance.words);
  }
  for (size_t s = 0; s < utterance.syllables.size(); ++s) {
    Syllable& syllable = utterance.syllables[s];
    syllable.stress = label_stress[s];
    for (size_t p = syllable.first_phone; p < syllable.phone_end; ++p) {
      const PhoneInfo& info = utterance.phones[p].info;
      if (info.phone_class == PhoneClass::kVowel && info.stress >= 0) {
        syllable.stress = info.stress;
        break;
      }
    }
  }
  return utterance;
}

}  // namespace mimic::speech
