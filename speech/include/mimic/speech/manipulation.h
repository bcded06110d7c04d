// What a resynthesis changes: where each output instant takes its sound from (the time map), the
// pitch it gets, and its gain. The prosody planner fills one in; PSOLA carries it out.
#pragma once

#include <utility>
#include <vector>

namespace mimic::speech {

// A piecewise-linear function of time, constant before its first and after its last point; zero
// when it has no points.
class Tier {
 public:
  // Points come in time order (an earlier time is taken as the last point's); two at the same
  // time make a step.
  void Add(double t_s, double value);
  double At(double t_s) const;
  bool empty() const { return points_.empty(); }
  const std::vector<std::pair<double, double>>& points() const { return points_; }

 private:
  std::vector<std::pair<double, double>> points_;
};

// One stretch of output: output [output_begin_s, output_end_s) plays source
// [source_begin_s, source_end_s) at a constant rate, or silence.
struct TimeSpan {
  double output_begin_s = 0.0, output_end_s = 0.0;
  double source_begin_s = 0.0, source_end_s = 0.0;
  bool silent = false;
};

// The output as a sequence of spans laid end to end. A span may start anywhere in the source, so
// one source stretch can play twice (a repeated syllable) and silence can be inserted (a pause).
class TimeMap {
 public:
  static TimeMap Uniform(double source_duration_s, double factor);

  // Appends after the last span; spans of no (or no finite) output length are dropped.
  void Append(double source_begin_s, double source_end_s, double output_duration_s);
  void AppendSilence(double output_duration_s);

  double duration_s() const { return spans_.empty() ? 0.0 : spans_.back().output_end_s; }
  const std::vector<TimeSpan>& spans() const { return spans_; }
  // The span that plays at output time t (the last one at or after the end); the map must not be
  // empty.
  const TimeSpan& SpanAt(double output_s) const;
  // Source time of output time t inside `span`.
  static double SourceTime(const TimeSpan& span, double output_s);

 private:
  std::vector<TimeSpan> spans_;
};

struct Manipulation {
  TimeMap time_map;
  // Pitch: each source f0 f becomes level * median * (f / median)^(range * range_scale), then
  // shifts by pitch_shift_st semitones at that output time. The range scales excursions in log f0
  // around the median, as the Praat peer does; a median of 0 takes the source's voiced median.
  double pitch_level = 1.0;
  double pitch_range = 1.0;
  double pitch_median_hz = 0.0;
  Tier pitch_shift_st;  // over output time
  Tier range_scale;     // over output time; none: 1
  Tier gain_db;         // over output time
};

}  // namespace mimic::speech
