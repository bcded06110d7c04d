#include "mimic/speech/prosody.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <random>

#include "mimic/speech/emotion.h"
#include "text.h"

namespace mimic::speech {
namespace {

// Klatt's incompressibility: a rate change acts on the part of a segment above its minimum, and
// that minimum is a larger share of a consonant than of a vowel, so at a faster rate vowels
// compress more than consonants (the report's rule; Allen, Hunnicutt & Klatt 1987).
double IncompressibleShare(PhoneClass phone_class) {
  switch (phone_class) {
    case PhoneClass::kVowel: return 0.2;
    case PhoneClass::kContinuant: return 0.4;
    case PhoneClass::kStop: return 0.6;
    case PhoneClass::kPause: return 0.0;
  }
  return 0.0;
}

// A stretch of output: a source stretch at its new length, or silence, with its prosody.
struct Piece {
  double source_begin_s = 0.0, source_end_s = 0.0;
  double output_s = 0.0;
  bool silent = false;
  std::string label;
  PhoneInfo info;
  int phone = -1;  // in the input; a held sound is several pieces of one phone
  int word = -1;
  int syllable = -1;
  double pitch_st = 0.0;
  double gain_db = 0.0;
  double range_scale = 1.0;
};

// The words a selector picks, or an error naming it.
Result<std::vector<size_t>> SelectWords(const Utterance& utterance,
                                        const WordSelector& selector,
                                        std::string_view what) {
  const std::string wanted = AsciiLower(selector.word);
  std::vector<size_t> chosen;
  int seen = 0;
  for (size_t w = 0; w < utterance.words.size(); ++w) {
    if (AsciiLower(utterance.words[w].text) != wanted) continue;
    ++seen;
    if (selector.occurrence == 0 || selector.occurrence == seen) chosen.push_back(w);
  }
  if (chosen.empty()) {
    std::string message = std::string(what) + ": the segmentation has no word \"" + selector.word + "\"";
    if (selector.occurrence > 0 && seen > 0) {
      message += " #" + std::to_string(selector.occurrence) + " (it has " + std::to_string(seen) + ")";
    }
    return NotFound(message);
  }
  return chosen;
}

// A step function of output time with ramps of `transition_s` at each change, as tier points.
Tier RampedSteps(const std::vector<Piece>& pieces, double (*value)(const Piece&), double transition_s) {
  Tier tier;
  double start = 0.0;
  for (size_t k = 0; k < pieces.size(); ++k) {
    const double v = value(pieces[k]);
    if (k == 0) {
      tier.Add(0.0, v);
    } else if (v != value(pieces[k - 1])) {
      const double half =
          std::min({transition_s / 2.0, pieces[k - 1].output_s / 2.0, pieces[k].output_s / 2.0});
      // A piece shorter than two transitions: its ramps meet, and must not cross by rounding.
      tier.Add(std::max(start - half, tier.points().back().first), value(pieces[k - 1]));
      tier.Add(start + half, v);
    }
    start += pieces[k].output_s;
  }
  if (!pieces.empty()) tier.Add(start, value(pieces.back()));
  return tier;
}

// The syllable that carries a word's accent: the stressed one, else the word's first.
int AccentedSyllable(const Utterance& utterance, const Word& word) {
  if (word.first_syllable < 0 || word.first_syllable >= word.syllable_end) return -1;
  for (int s = word.first_syllable; s < word.syllable_end; ++s) {
    if (utterance.syllables[static_cast<size_t>(s)].stress == 1) return s;
  }
  return word.first_syllable;
}

bool InAccent(const Utterance& utterance, const Word& word, size_t phone_index) {
  const Phone& phone = utterance.phones[phone_index];
  const int accented = AccentedSyllable(utterance, word);
  if (accented >= 0) return phone.syllable == accented;
  // No syllable tier: the primary-stressed vowel, or every vowel when none is marked.
  bool any_stress = false;
  for (size_t i = word.first_phone; i < word.phone_end; ++i) {
    any_stress = any_stress || utterance.phones[i].info.stress == 1;
  }
  return phone.info.phone_class == PhoneClass::kVowel && (!any_stress || phone.info.stress == 1);
}

// A weak vowel to build repetition units from ("buh-buh-baby"): the longest schwa-like vowel of
// the recording, else none.
std::optional<size_t> WeakVowelDonor(const Utterance& utterance) {
  std::optional<size_t> best;
  for (size_t i = 0; i < utterance.phones.size(); ++i) {
    const Phone& phone = utterance.phones[i];
    if (!phone.info.weak_vowel) continue;
    if (!best || phone.end - phone.start > utterance.phones[*best].end - utterance.phones[*best].start)
      best = i;
  }
  return best;
}

// The output segmentation as Praat tiers: words and syllables (when there are any) between
// unlabelled gaps, and every phone.
TextGrid ToTextGrid(const Utterance& utterance) {
  TextGrid grid;
  grid.xmax = utterance.duration;
  auto tier = [&](std::string name) {
    TextGridTier t;
    t.name = std::move(name);
    t.xmax = utterance.duration;
    return t;
  };
  auto add = [](TextGridTier* t, double start, double end, std::string text) {
    const double from = t->intervals.empty() ? 0.0 : t->intervals.back().xmax;
    if (start > from + 1e-9) t->intervals.push_back({from, start, ""});
    t->intervals.push_back({std::max(from, start), end, std::move(text)});
  };
  auto close = [&](TextGridTier* t) {
    const double from = t->intervals.empty() ? 0.0 : t->intervals.back().xmax;
    if (utterance.duration > from + 1e-9) t->intervals.push_back({from, utterance.duration, ""});
  };
  if (!utterance.words.empty()) {
    TextGridTier words = tier("words");
    for (const Word& word : utterance.words) {
      if (word.end > word.start) add(&words, word.start, word.end, word.text);
    }
    close(&words);
    grid.tiers.push_back(std::move(words));
  }
  if (!utterance.syllables.empty()) {
    TextGridTier syllables = tier("syllables");
    for (const Syllable& syllable : utterance.syllables) {
      if (syllable.end > syllable.start) add(&syllables, syllable.start, syllable.end, syllable.text);
    }
    close(&syllables);
    grid.tiers.push_back(std::move(syllables));
  }
  TextGridTier phones = tier("phones");
  for (const Phone& phone : utterance.phones) add(&phones, phone.start, phone.end, phone.label);
  close(&phones);
  grid.tiers.push_back(std::move(phones));
  return grid;
}

std::string FormatSeconds(double seconds) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.2f s", seconds);
  return text;
}

// An utterance built in code may not hold together: every index must point inside its vectors.
Status CheckUtterance(const Utterance& u) {
  const int phones = static_cast<int>(u.phones.size()), words = static_cast<int>(u.words.size()),
            syllables = static_cast<int>(u.syllables.size());
  for (size_t i = 0; i < u.phones.size(); ++i) {
    const Phone& p = u.phones[i];
    if (p.word >= words || p.syllable >= syllables || !(p.end > p.start)) {
      return InvalidArgument("utterance: phone " + std::to_string(i) + " has no length or points outside");
    }
  }
  for (size_t w = 0; w < u.words.size(); ++w) {
    const Word& word = u.words[w];
    if (word.first_phone > word.phone_end || static_cast<int>(word.phone_end) > phones ||
        word.first_syllable > word.syllable_end || word.syllable_end > syllables) {
      return InvalidArgument("utterance: word " + std::to_string(w) + " points outside");
    }
  }
  for (size_t s = 0; s < u.syllables.size(); ++s) {
    const Syllable& syllable = u.syllables[s];
    if (syllable.first_phone > syllable.phone_end || static_cast<int>(syllable.phone_end) > phones ||
        syllable.word >= words) {
      return InvalidArgument("utterance: syllable " + std::to_string(s) + " points outside");
    }
  }
  return Status::Ok();
}

}  // namespace

Status ProsodyOptions::Validate() const {
  // Ranges a voice survives; beyond them PSOLA has nothing sensible to copy.
  auto within = [](double value, double low, double high) { return value >= low && value <= high; };
  auto word_error = [](const WordSelector& selector, const std::string& what) {
    return InvalidArgument("\"" + selector.word + "\": " + what);
  };
  for (const WordEmphasis& e : emphasis) {
    if (!within(e.emphasis, 0.0, 1.0)) return word_error(e.selector, "emphasis must be within 0..1");
    if (e.selector.occurrence < 0)
      return word_error(e.selector, "the occurrence is 1, 2, ... (0: every one)");
  }
  for (const WordStutter& s : stutters) {
    if (s.kind == StutterKind::kRepeat && (s.repetitions < 1 || s.repetitions > 10)) {
      return word_error(s.selector, "stutter repetitions must be 1..10");
    }
    if (s.kind != StutterKind::kRepeat && !(s.seconds > 0.0 && s.seconds <= 5.0)) {
      return word_error(s.selector, "stutter seconds must be within (0, 5]");
    }
    if (s.selector.occurrence < 0)
      return word_error(s.selector, "the occurrence is 1, 2, ... (0: every one)");
  }
  if (!within(fluency, 0.0, 1.0)) return InvalidArgument("fluency must be within 0..1");
  if (!within(pitch_factor, 0.25, 4.0)) return InvalidArgument("the pitch factor must be within 0.25..4");
  if (!within(range_factor, 0.0, 4.0)) return InvalidArgument("the range factor must be within 0..4");
  if (!within(duration_factor, 0.1, 10.0))
    return InvalidArgument("the duration factor must be within 0.1..10");
  if (!within(gain_db, -40.0, 40.0)) return InvalidArgument("the gain must be within +-40 dB");
  if (!within(repetition_rise_st, -12.0, 12.0) || !within(repetition_rise_db, -12.0, 12.0)) {
    return InvalidArgument("the rise across repetitions must be within +-12 semitones and +-12 dB");
  }
  if (!within(repetition_gap_s, 0.0, 2.0)) return InvalidArgument("the repetition gap must be within 0..2 s");
  for (const PhoneOverride& o : phone_overrides) {
    const std::string phone = "phone override " + std::to_string(o.phone) + ": ";
    if (!within(o.duration_factor, 0.1, 10.0))
      return InvalidArgument(phone + "the duration factor must be 0.1..10");
    if (!within(o.pitch_st, -24.0, 24.0))
      return InvalidArgument(phone + "the pitch must be within +-24 semitones");
    if (!within(o.gain_db, -40.0, 40.0)) return InvalidArgument(phone + "the gain must be within +-40 dB");
  }
  return Status::Ok();
}

Result<ProsodyPlan> PlanProsody(const Utterance& utterance,
                                double source_duration_s,
                                const ProsodyOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  MIMIC_RETURN_IF_ERROR(CheckUtterance(utterance));
  Result<const EmotionPreset*> found = FindEmotion(options.emotion);
  if (!found.ok()) return found.status();
  const EmotionPreset& preset = **found;
  const size_t word_count = utterance.words.size();
  const size_t phone_count = utterance.phones.size();

  std::vector<double> emphasis(word_count, 0.0);
  for (const WordEmphasis& e : options.emphasis) {
    Result<std::vector<size_t>> words = SelectWords(utterance, e.selector, "emphasis");
    if (!words.ok()) return words.status();
    for (size_t w : *words) emphasis[w] = e.emphasis;
  }
  std::vector<std::optional<WordStutter>> stutter(word_count);
  for (const WordStutter& s : options.stutters) {
    Result<std::vector<size_t>> words = SelectWords(utterance, s.selector, "stutter");
    if (!words.ok()) return words.status();
    for (size_t w : *words) stutter[w] = s;
  }
  for (const PhoneOverride& o : options.phone_overrides) {
    if (o.phone >= phone_count) {
      return InvalidArgument("phone override: phone " + std::to_string(o.phone) + " is past the last (" +
                             std::to_string(phone_count) + " phones)");
    }
  }

  // Choices left to chance are drawn once, in word order, so a seed always gives the same speech.
  std::mt19937 random(options.seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const double disfluency = 1.0 - options.fluency;
  std::vector<double> pause_before(word_count, 0.0);
  std::vector<std::string> pause_reason(word_count);
  for (size_t w = 0; w < word_count; ++w) {
    const double hesitation = uniform(random), automatic = uniform(random), length = uniform(random);
    // Hesitations: the emotion's own, and more and longer ones as fluency falls.
    if (w > 0 && hesitation < preset.hesitation_rate + 0.3 * disfluency) {
      pause_before[w] =
          std::max(preset.hesitation_s, disfluency > 0.0 ? 0.2 + 0.8 * disfluency * length : 0.0);
      pause_reason[w] = "hesitation";
    }
    if (disfluency > 0.0 && !stutter[w] && automatic < 0.6 * disfluency) {
      const Word& word = utterance.words[w];
      size_t sounding = word.first_phone;
      while (sounding < word.phone_end && utterance.phones[sounding].info.phone_class == PhoneClass::kPause)
        ++sounding;
      if (sounding >= word.phone_end) continue;  // a word of silence has nothing to stutter on
      WordStutter s;
      const PhoneClass first = utterance.phones[sounding].info.phone_class;
      if (first == PhoneClass::kContinuant) {
        s.kind = StutterKind::kProlong;
        s.seconds = 0.3 + disfluency * (0.6 + 0.6 * length);
      } else {
        s.kind = StutterKind::kRepeat;
        s.repetitions = 1 + static_cast<int>(std::lround(disfluency * (2.0 + 2.0 * length)));
      }
      stutter[w] = s;
    }
  }
  if (preset.focus_pause_s > 0.0) {
    const auto focus = std::max_element(emphasis.begin(), emphasis.end());
    if (focus != emphasis.end() && *focus > 0.0) {
      const size_t w = static_cast<size_t>(focus - emphasis.begin());
      pause_before[w] = std::max(pause_before[w], preset.focus_pause_s);
      pause_reason[w] = "focus pause";
    }
  }

  // Durations: the emotion's rate by class, scaled back so the speech as a whole runs at the
  // preset's rate; then emphasis, overrides and the plain factor.
  std::vector<double> factor(phone_count, 1.0);
  double speech = 0.0, speech_scaled = 0.0;
  for (size_t i = 0; i < phone_count; ++i) {
    const Phone& phone = utterance.phones[i];
    const double d = phone.end - phone.start;
    if (phone.info.phone_class == PhoneClass::kPause) {
      factor[i] = preset.pause_factor;
      continue;
    }
    const double share = IncompressibleShare(phone.info.phone_class);
    factor[i] = share + (1.0 - share) * preset.duration;
    speech += d;
    speech_scaled += d * factor[i];
  }
  const double normalise = speech_scaled > 0.0 ? preset.duration * speech / speech_scaled : 1.0;
  for (size_t i = 0; i < phone_count; ++i) {
    const Phone& phone = utterance.phones[i];
    if (phone.info.phone_class == PhoneClass::kPause) continue;
    factor[i] *= normalise;
    if (phone.word < 0) continue;
    const Word& word = utterance.words[static_cast<size_t>(phone.word)];
    const double e = emphasis[static_cast<size_t>(phone.word)];
    const bool stretchable =
        phone.info.phone_class == PhoneClass::kVowel || phone.info.phone_class == PhoneClass::kContinuant;
    if (e > 0.0 && stretchable) {
      factor[i] *= 1.0 + e * preset.accent_stretch * (InAccent(utterance, word, i) ? 1.0 : 0.5);
    }
  }
  std::vector<double> override_st(phone_count, 0.0), override_db(phone_count, 0.0);
  for (const PhoneOverride& o : options.phone_overrides) {
    factor[o.phone] *= o.duration_factor;
    override_st[o.phone] += o.pitch_st;
    override_db[o.phone] += o.gain_db;
  }

  // The plain duration factor scales everything, inserted pauses and stutters too.
  const double global = options.duration_factor;
  // Without a segmentation the emotion's rate applies to the whole recording.
  const double outside = phone_count == 0 ? global * preset.duration : global;
  auto phone_piece = [&](size_t i) {
    const Phone& phone = utterance.phones[i];
    Piece piece;
    piece.source_begin_s = phone.start;
    piece.source_end_s = phone.end;
    piece.output_s = (phone.end - phone.start) * factor[i] * global;
    piece.label = phone.label;
    piece.info = phone.info;
    piece.phone = static_cast<int>(i);
    piece.word = phone.word;
    piece.syllable = phone.syllable;
    piece.pitch_st = override_st[i];
    piece.gain_db = override_db[i];
    if (phone.word >= 0) {
      const size_t w = static_cast<size_t>(phone.word);
      const double e = emphasis[w];
      const Word& word = utterance.words[w];
      piece.pitch_st += 12.0 * std::log2(preset.pitch_level.At(e) / preset.pitch_level.value);
      piece.range_scale = preset.pitch_range.At(e) / preset.pitch_range.value;
      piece.gain_db += preset.gain_db.At(e) - preset.gain_db.value;
      if (InAccent(utterance, word, i)) {
        piece.pitch_st += e * preset.accent_st;
        piece.gain_db += e * preset.accent_db;
      }
    }
    return piece;
  };
  auto silence = [&](double seconds) {
    Piece piece;
    piece.silent = true;
    piece.output_s = seconds;
    return piece;
  };

  ProsodyPlan plan;
  std::vector<Piece> pieces;
  const std::optional<size_t> donor = WeakVowelDonor(utterance);
  if (phone_count > 0 && utterance.phones.front().start > 0.0) {
    Piece head;
    head.source_end_s = utterance.phones.front().start;
    head.output_s = head.source_end_s * outside;
    pieces.push_back(head);
  }
  for (size_t w = 0, i = 0; i < phone_count; ++i) {
    const Phone& phone = utterance.phones[i];
    const bool starts_word =
        phone.word >= 0 && utterance.words[static_cast<size_t>(phone.word)].first_phone == i;
    if (starts_word) {
      w = static_cast<size_t>(phone.word);
      WordChange change;
      change.word = w;
      change.emphasis = emphasis[w];
      if (pause_before[w] > 0.0) {
        pieces.push_back(silence(pause_before[w] * global));
        change.stutter = pause_reason[w] + " " + FormatSeconds(pause_before[w] * global);
      }
      const Word& word = utterance.words[w];
      if (stutter[w] && stutter[w]->kind == StutterKind::kRepeat) {
        // Each unit: the onset consonants as spoken, then a short weak vowel, then a gap.
        size_t vowel = word.first_phone;
        while (vowel < word.phone_end && utterance.phones[vowel].info.phone_class != PhoneClass::kVowel)
          ++vowel;
        const int units = stutter[w]->repetitions;
        for (int u = 0; u < units; ++u) {
          const double rise_st = options.repetition_rise_st * u, rise_db = options.repetition_rise_db * u;
          for (size_t c = word.first_phone; c < std::min(vowel, word.phone_end); ++c) {
            if (utterance.phones[c].info.phone_class == PhoneClass::kPause) continue;
            Piece onset = phone_piece(c);
            onset.syllable = -1;
            onset.pitch_st += rise_st;
            onset.gain_db += rise_db;
            pieces.push_back(onset);
          }
          const size_t nucleus = (donor && vowel > word.first_phone) ? *donor : vowel;
          if (nucleus < word.phone_end || (donor && nucleus == *donor)) {
            // The vowel's middle, held to a short but clearly voiced 80 ms.
            const Phone& v = utterance.phones[nucleus];
            const double length = std::min(0.07, v.end - v.start);
            const double middle = 0.5 * (v.start + v.end);
            Piece weak = phone_piece(nucleus);
            weak.source_begin_s = middle - length / 2.0;
            weak.source_end_s = middle + length / 2.0;
            weak.output_s = 0.08 * global;
            weak.word = static_cast<int>(w);
            weak.syllable = -1;
            weak.pitch_st = rise_st;
            weak.gain_db = rise_db;
            pieces.push_back(weak);
          }
          pieces.push_back(silence(options.repetition_gap_s * global));
        }
        change.stutter +=
            (change.stutter.empty() ? "" : ", ") + std::string("repeat x") + std::to_string(units);
      } else if (stutter[w] && stutter[w]->kind == StutterKind::kBlock) {
        pieces.push_back(silence(stutter[w]->seconds * global));
        change.stutter += (change.stutter.empty() ? "" : ", ") + std::string("block ") +
                          FormatSeconds(stutter[w]->seconds * global);
      } else if (stutter[w] && stutter[w]->kind == StutterKind::kProlong &&
                 phone.info.phone_class == PhoneClass::kStop) {
        // A stop cannot be held as sound: the speaker holds the closure, a silent block.
        pieces.push_back(silence(stutter[w]->seconds * global));
        change.stutter += (change.stutter.empty() ? "" : ", ") + std::string("block ") +
                          FormatSeconds(stutter[w]->seconds * global) + " (a stop cannot be prolonged)";
      } else if (stutter[w] && stutter[w]->kind == StutterKind::kProlong) {
        const bool held = phone.info.phone_class != PhoneClass::kPause &&
                          stutter[w]->seconds * global > phone_piece(i).output_s;
        change.stutter += (change.stutter.empty() ? "" : ", ") + std::string("prolong ") +
                          FormatSeconds(stutter[w]->seconds * global) +
                          (held ? "" : " (no longer than the sound: unchanged)");
      }
      if (change.emphasis > 0.0 || !change.stutter.empty()) plan.changes.push_back(change);
    }
    Piece piece = phone_piece(i);
    if (starts_word && stutter[w] && stutter[w]->kind == StutterKind::kProlong &&
        phone.info.phone_class != PhoneClass::kStop && phone.info.phone_class != PhoneClass::kPause &&
        stutter[w]->seconds * global > piece.output_s) {
      // The held sound rises in pitch and loudness as it goes on, by as much as a repetition's
      // unit: in steps the pitch transition smooths.
      constexpr int kSteps = 4;
      const double source_step = (piece.source_end_s - piece.source_begin_s) / kSteps;
      for (int k = 0; k < kSteps; ++k) {
        Piece held = piece;
        held.source_begin_s = piece.source_begin_s + k * source_step;
        held.source_end_s = held.source_begin_s + source_step;
        held.output_s = stutter[w]->seconds * global / kSteps;
        held.pitch_st += options.repetition_rise_st * k / (kSteps - 1);
        held.gain_db += options.repetition_rise_db * k / (kSteps - 1);
        pieces.push_back(held);
      }
      continue;
    }
    pieces.push_back(piece);
  }
  const double covered = phone_count > 0 ? utterance.phones.back().end : 0.0;
  if (source_duration_s > covered) {
    Piece tail;
    tail.source_begin_s = covered;
    tail.source_end_s = source_duration_s;
    tail.output_s = (source_duration_s - covered) * outside;
    pieces.push_back(tail);
  }
  std::erase_if(pieces, [](const Piece& p) { return !(p.output_s > 0.0); });
  if (pieces.empty()) return InvalidArgument("nothing to say: the recording and its segmentation are empty");

  // The manipulation.
  Manipulation& m = plan.manipulation;
  for (const Piece& p : pieces) {
    if (p.silent) {
      m.time_map.AppendSilence(p.output_s);
    } else {
      m.time_map.Append(p.source_begin_s, p.source_end_s, p.output_s);
    }
  }
  m.pitch_level = preset.pitch_level.value * options.pitch_factor;
  m.pitch_range = preset.pitch_range.value * options.range_factor;
  const double total = m.time_map.duration_s();
  const Tier steps = RampedSteps(
      pieces, [](const Piece& p) { return p.pitch_st; }, preset.transition_s);
  const Tier gains = RampedSteps(
      pieces, [](const Piece& p) { return p.gain_db; }, 0.01);
  m.range_scale = RampedSteps(
      pieces, [](const Piece& p) { return p.range_scale; }, preset.transition_s);
  // Contour: declination over the speech, the final movement over the last word, and jitter.
  double speech_begin = 0.0, speech_end = total, last_word_begin = total;
  {
    double t = 0.0;
    bool seen = false;
    int last_word = -1;
    for (const Piece& p : pieces) {
      if (p.word >= 0) {
        if (!seen) speech_begin = t;
        seen = true;
        speech_end = t + p.output_s;
        if (p.word != last_word) last_word_begin = t;
        last_word = p.word;
      }
      t += p.output_s;
    }
  }
  std::normal_distribution<double> jitter(0.0, preset.jitter_st > 0.0 ? preset.jitter_st : 1.0);
  double next_jitter = 0.0, jitter_now = 0.0;
  for (double t = 0.0;; t = std::min(total, t + 0.005)) {
    if (preset.jitter_st > 0.0 && t >= next_jitter) {
      jitter_now = jitter(random);
      next_jitter += 0.04;
    }
    const double along = speech_end > speech_begin
                             ? std::clamp((t - speech_begin) / (speech_end - speech_begin), 0.0, 1.0)
                             : 0.0;
    const double final_along =
        speech_end > last_word_begin
            ? std::clamp((t - last_word_begin) / (speech_end - last_word_begin), 0.0, 1.0)
            : 0.0;
    m.pitch_shift_st.Add(
        t, steps.At(t) + preset.declination_st * along + preset.final_st * final_along + jitter_now);
    m.gain_db.Add(t, gains.At(t) + preset.gain_db.value + options.gain_db);
    if (t >= total) break;
  }

  // The segmentation at its new times.
  Utterance& out = plan.output;
  out.phone_set = utterance.phone_set;
  out.duration = total;
  out.words = utterance.words;
  out.syllables = utterance.syllables;
  for (Word& word : out.words) word.start = total, word.end = 0.0, word.first_phone = 0, word.phone_end = 0;
  for (Syllable& syllable : out.syllables) syllable.start = total, syllable.end = 0.0;
  double t = 0.0;
  int previous_phone = -1;
  for (const Piece& p : pieces) {
    const bool pause = p.silent || p.info.phone_class == PhoneClass::kPause || p.label.empty();
    const size_t index = out.phones.size();
    const bool continued =
        !out.phones.empty() && (pause ? out.phones.back().info.phone_class == PhoneClass::kPause
                                      : p.phone >= 0 && p.phone == previous_phone);
    previous_phone = p.silent ? -1 : p.phone;
    if (continued) {
      // One interval for a pause however it was made, and for a held sound.
      out.phones.back().end = t + p.output_s;
      if (!pause && p.word >= 0) out.words[static_cast<size_t>(p.word)].end = t + p.output_s;
      if (!pause && p.syllable >= 0) out.syllables[static_cast<size_t>(p.syllable)].end = t + p.output_s;
    } else {
      Phone phone;
      phone.start = t;
      phone.end = t + p.output_s;
      phone.label = pause ? std::string() : p.label;
      phone.info = pause ? PhoneInfo{} : p.info;
      phone.word = pause ? -1 : p.word;
      phone.syllable = pause ? -1 : p.syllable;
      out.phones.push_back(phone);
      if (phone.word >= 0) {
        Word& word = out.words[static_cast<size_t>(phone.word)];
        if (word.phone_end == 0) word.first_phone = index;
        word.phone_end = index + 1;
        word.start = std::min(word.start, phone.start);
        word.end = std::max(word.end, phone.end);
      }
      if (phone.syllable >= 0) {
        Syllable& syllable = out.syllables[static_cast<size_t>(phone.syllable)];
        syllable.start = std::min(syllable.start, phone.start);
        syllable.end = std::max(syllable.end, phone.end);
      }
    }
    t += p.output_s;
  }
  for (Syllable& syllable : out.syllables) {
    syllable.first_phone = out.phones.size();
    syllable.phone_end = 0;
  }
  for (size_t i = 0; i < out.phones.size(); ++i) {
    const int s = out.phones[i].syllable;
    if (s < 0) continue;
    Syllable& syllable = out.syllables[static_cast<size_t>(s)];
    syllable.first_phone = std::min(syllable.first_phone, i);
    syllable.phone_end = std::max(syllable.phone_end, i + 1);
  }
  plan.textgrid = ToTextGrid(out);
  return plan;
}

}  // namespace mimic::speech
