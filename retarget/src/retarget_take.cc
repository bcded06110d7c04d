#include "mimic/retarget/retarget_take.h"

#include <map>
#include <sstream>

namespace mimic::retarget {

std::string RetargetCounts::ToText() const {
  std::ostringstream out;
  out << "frames: " << frames << "; held (too few markers): " << held_frames
      << "; head pose held: " << head_held_frames << "; marker samples filled: " << filled_samples
      << "; degenerate marker triangles: " << degenerate_triangle_samples << "\n";
  if (!absent_labels.empty()) {
    out << "not in the take:";
    for (const auto& label : absent_labels) out << " " << label;
    out << "\n";
  }
  return out.str();
}

Result<RetargetCounts> RetargetTake(const Session& take,
                                    Retargeter& retargeter,
                                    const DrivenFrameSink& sink,
                                    const RetargetProgress& progress) {
  const auto& markers = retargeter.marker_template().markers;
  std::map<std::string, size_t> column;
  for (size_t i = 0; i < take.labels.size(); ++i) column.emplace(take.labels[i], i);
  RetargetCounts counts;
  std::vector<int64_t> source(markers.size(), -1);
  size_t found = 0;
  for (size_t i = 0; i < markers.size(); ++i) {
    const auto it = column.find(markers[i].label);
    if (it == column.end()) {
      counts.absent_labels.push_back(markers[i].label);
      continue;
    }
    source[i] = int64_t(it->second);
    ++found;
  }
  if (found == 0) return InvalidArgument("the take has none of the template's labels");
  std::vector<Eigen::Vector3d> points(markers.size(), Eigen::Vector3d::Zero());
  std::vector<uint8_t> valid(markers.size(), 0);
  DrivenFrame driven;
  const int64_t step = std::max<int64_t>(1, int64_t(take.point_rate_hz));
  for (int64_t f = 0; f < take.frame_count(); ++f) {
    const auto frame = take.Frame(f);
    for (size_t i = 0; i < markers.size(); ++i) {
      if (source[i] < 0) continue;
      const MarkerPoint& p = frame[size_t(source[i])];
      valid[i] = p.valid ? 1 : 0;
      points[i] = p.position_mm;
    }
    retargeter.Drive(points, valid, &driven);
    ++counts.frames;
    counts.held_frames += driven.held ? 1 : 0;
    counts.head_held_frames += driven.head_held ? 1 : 0;
    counts.filled_samples += driven.filled_markers;
    counts.degenerate_triangle_samples += driven.degenerate_triangles;
    if (sink) MIMIC_RETURN_IF_ERROR(sink(f, points, valid, driven));
    if (progress && ((f + 1) % step == 0 || f + 1 == take.frame_count())) progress(f + 1, take.frame_count());
  }
  return counts;
}

}  // namespace mimic::retarget
