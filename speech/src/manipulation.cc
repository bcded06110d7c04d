#include "mimic/speech/manipulation.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace mimic::speech {

void Tier::Add(double t_s, double value) {
  points_.emplace_back(points_.empty() ? t_s : std::max(t_s, points_.back().first), value);
}

double Tier::At(double t_s) const {
  if (points_.empty()) return 0.0;
  if (t_s <= points_.front().first) return points_.front().second;
  if (t_s >= points_.back().first) return points_.back().second;
  const auto after = std::upper_bound(
      points_.begin(), points_.end(), t_s, [](double t, const auto& point) { return t < point.first; });
  const auto before = after - 1;
  const double width = after->first - before->first;
  if (width <= 0.0) return after->second;
  const double u = (t_s - before->first) / width;
  return before->second + u * (after->second - before->second);
}

TimeMap TimeMap::Uniform(double source_duration_s, double factor) {
  TimeMap map;
  map.Append(0.0, source_duration_s, source_duration_s * factor);
  return map;
}

void TimeMap::Append(double source_begin_s, double source_end_s, double output_duration_s) {
  if (!(output_duration_s > 0.0) || !std::isfinite(output_duration_s)) return;
  const double begin = duration_s();
  spans_.push_back({begin, begin + output_duration_s, source_begin_s, source_end_s, false});
}

void TimeMap::AppendSilence(double output_duration_s) {
  if (!(output_duration_s > 0.0) || !std::isfinite(output_duration_s)) return;
  const double begin = duration_s();
  spans_.push_back({begin, begin + output_duration_s, 0.0, 0.0, true});
}

const TimeSpan& TimeMap::SpanAt(double output_s) const {
  assert(!spans_.empty());
  const auto it =
      std::upper_bound(spans_.begin(), spans_.end(), output_s, [](double t, const TimeSpan& span) {
        return t < span.output_end_s;
      });
  return it == spans_.end() ? spans_.back() : *it;
}

double TimeMap::SourceTime(const TimeSpan& span, double output_s) {
  const double length = span.output_end_s - span.output_begin_s;
  const double u = length > 0.0 ? (output_s - span.output_begin_s) / length : 0.0;
  return span.source_begin_s + u * (span.source_end_s - span.source_begin_s);
}

}  // namespace mimic::speech
