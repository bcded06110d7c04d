#include "mimic/tracking/stabilized_take.h"

#include <algorithm>
#include <cmath>

namespace mimic::tracking {
namespace {

constexpr size_t kShapeNeighbours = 6;
// How much better (mm, summed over the pair) the exchanged positions must fit their neighbourhoods.
constexpr double kSwapMarginMm = 3.0;
constexpr int64_t kMinSwapFrames = 2;
// How much longer the frame-to-frame steps may get at the ends of an exchanged run (mm, summed).
constexpr double kSwapContinuityMm = 2.0;

}  // namespace

StabilizedTake::StabilizedTake(const MarkerTemplate& marker_template, int64_t frames)
    : marker_template_(marker_template),
      labels_(marker_template.size()),
      frames_(frames),
      positions_(size_t(frames) * labels_, Eigen::Vector3d::Zero()),
      kinds_(size_t(frames) * labels_, SampleKind::kMissing),
      residuals_(size_t(frames) * labels_, 0.0f),
      camera_masks_(size_t(frames) * labels_, 0),
      neighbours_(labels_) {
  std::vector<std::pair<double, size_t>> by_distance;
  for (size_t i = 0; i < labels_; ++i) {
    by_distance.clear();
    for (size_t j = 0; j < labels_; ++j) {
      if (j == i || marker_template.markers[j].role != marker_template.markers[i].role) continue;
      by_distance.push_back(
          {(marker_template.markers[j].position_mm - marker_template.markers[i].position_mm).squaredNorm(),
           j});
    }
    const size_t k = std::min(kShapeNeighbours, by_distance.size());
    std::partial_sort(by_distance.begin(), by_distance.begin() + long(k), by_distance.end());
    for (size_t n = 0; n < k; ++n) neighbours_[i].push_back(by_distance[n].second);
  }
}

void StabilizedTake::SetMeasured(int64_t frame,
                                 size_t label,
                                 const Eigen::Vector3d& reference_mm,
                                 float residual_mm,
                                 uint16_t camera_mask) {
  const size_t i = Index(frame, label);
  positions_[i] = reference_mm;
  kinds_[i] = SampleKind::kMeasured;
  residuals_[i] = residual_mm;
  camera_masks_[i] = camera_mask;
}

int64_t StabilizedTake::CountKind(SampleKind kind) const {
  return std::count(kinds_.begin(), kinds_.end(), kind);
}

bool StabilizedTake::EverMeasured(size_t label) const {
  for (int64_t f = 0; f < frames_; ++f) {
    if (kinds_[Index(f, label)] == SampleKind::kMeasured) return true;
  }
  return false;
}

void StabilizedTake::SumNeighbours(int64_t frame) {
  for (size_t l = 0; l < labels_; ++l) {
    NeighbourSum& sum = neighbour_sums_[l];
    sum = NeighbourSum{};
    for (size_t k : neighbours_[l]) {
      if (!Usable(frame, k)) continue;
      sum.now += Position(frame, k);
      sum.rest += marker_template_.markers[k].position_mm;
      ++sum.count;
    }
  }
}

double StabilizedTake::LocalShapeError(int64_t frame,
                                       size_t label,
                                       const Eigen::Vector3d& at,
                                       size_t excluded) const {
  NeighbourSum sum = neighbour_sums_[label];
  const auto& near = neighbours_[label];
  if (std::find(near.begin(), near.end(), excluded) != near.end() && Usable(frame, excluded)) {
    sum.now -= Position(frame, excluded);
    sum.rest -= marker_template_.markers[excluded].position_mm;
    --sum.count;
  }
  if (sum.count < 2) return 0.0;
  return ((at - sum.now / sum.count) - (marker_template_.markers[label].position_mm - sum.rest / sum.count))
      .norm();
}

bool StabilizedTake::SwapKeepsContinuity(size_t i, size_t j, int64_t boundary) const {
  // Exchanging from `boundary` on must not open a jump there that the kept labels do not have:
  // a real exchange is as continuous one way as the other where it began (the markers were close)
  // or more continuous swapped.
  if (boundary <= 0 || boundary >= frames_) return true;
  if (!Usable(boundary - 1, i) || !Usable(boundary - 1, j) || !Usable(boundary, i) || !Usable(boundary, j))
    return true;
  const double keep = (Position(boundary, i) - Position(boundary - 1, i)).norm() +
                      (Position(boundary, j) - Position(boundary - 1, j)).norm();
  const double exchange = (Position(boundary, j) - Position(boundary - 1, i)).norm() +
                          (Position(boundary, i) - Position(boundary - 1, j)).norm();
  return exchange <= keep + kSwapContinuityMm;
}

int64_t StabilizedTake::RepairSwaps(double max_pair_mm) {
  struct Pair {
    size_t i, j;
    int64_t run_start = -1;
  };
  std::vector<Pair> pairs;
  for (size_t i = 0; i < labels_; ++i) {
    for (size_t j = i + 1; j < labels_; ++j) {
      if (marker_template_.markers[i].role != marker_template_.markers[j].role) continue;
      if ((marker_template_.markers[i].position_mm - marker_template_.markers[j].position_mm).norm() >
          max_pair_mm) {
        continue;
      }
      pairs.push_back({i, j});
    }
  }
  neighbour_sums_.resize(labels_);
  int64_t repaired = 0;
  // Frame by frame, so each frame's neighbourhoods are summed once for every pair.
  for (int64_t f = 0; f <= frames_; ++f) {
    if (f < frames_) SumNeighbours(f);
    for (Pair& pair : pairs) {
      const size_t i = pair.i, j = pair.j;
      bool swapped = false;
      if (f < frames_ && Usable(f, i) && Usable(f, j)) {
        const Eigen::Vector3d &a = Position(f, i), &b = Position(f, j);
        const double keep = LocalShapeError(f, i, a, j) + LocalShapeError(f, j, b, i);
        if (keep > kSwapMarginMm) {
          const double exchange = LocalShapeError(f, i, b, j) + LocalShapeError(f, j, a, i);
          swapped = keep - exchange > kSwapMarginMm && exchange < 0.5 * keep;
        }
      }
      if (swapped) {
        if (pair.run_start < 0) pair.run_start = f;
        continue;
      }
      if (pair.run_start >= 0 && f - pair.run_start >= kMinSwapFrames &&
          SwapKeepsContinuity(i, j, pair.run_start) && SwapKeepsContinuity(i, j, f)) {
        for (int64_t g = pair.run_start; g < f; ++g) {
          std::swap(positions_[Index(g, i)], positions_[Index(g, j)]);
          std::swap(residuals_[Index(g, i)], residuals_[Index(g, j)]);
          std::swap(camera_masks_[Index(g, i)], camera_masks_[Index(g, j)]);
          std::swap(kinds_[Index(g, i)], kinds_[Index(g, j)]);
        }
        ++repaired;
      }
      pair.run_start = -1;
    }
  }
  return repaired;
}

GapFillCounts StabilizedTake::FillGaps(int max_gap_frames) {
  GapFillCounts counts;
  // Filled samples must not steer other fills: neighbours are judged on measured samples only.
  const std::vector<SampleKind> measured = kinds_;
  auto is_measured = [&](int64_t f, size_t l) { return measured[Index(f, l)] == SampleKind::kMeasured; };
  for (size_t l = 0; l < labels_; ++l) {
    for (int64_t f = 0; f < frames_;) {
      if (is_measured(f, l)) {
        ++f;
        continue;
      }
      int64_t end = f;
      while (end < frames_ && !is_measured(end, l)) ++end;
      const int64_t left = f - 1, right = end < frames_ ? end : -1;
      const int64_t length = end - f;
      const int64_t gap_start = f;
      f = end;
      if (length > max_gap_frames || (left < 0 && right < 0)) continue;
      // The neighbours measured over the whole gap and at its ends.
      const int64_t from = left >= 0 ? left : gap_start, to = right >= 0 ? right : end - 1;
      std::vector<std::pair<size_t, double>> helpers;
      for (size_t k : neighbours_[l]) {
        bool ok = true;
        for (int64_t g = from; ok && g <= to; ++g) ok = is_measured(g, k);
        if (!ok) continue;
        const double d2 =
            (marker_template_.markers[k].position_mm - marker_template_.markers[l].position_mm).squaredNorm();
        helpers.push_back({k, 1.0 / std::max(d2, 1.0)});
      }
      auto line = [&](size_t label, int64_t g) -> Eigen::Vector3d {
        if (left < 0) return Position(right, label);
        if (right < 0) return Position(left, label);
        const double t = double(g - left) / double(right - left);
        return (1.0 - t) * Position(left, label) + t * Position(right, label);
      };
      for (int64_t g = gap_start; g < end; ++g) {
        Eigen::Vector3d value = line(l, g);
        Eigen::Vector3d deviation = Eigen::Vector3d::Zero();
        double weight = 0.0;
        for (const auto& [k, w] : helpers) {
          deviation += w * (Position(g, k) - line(k, g));
          weight += w;
        }
        if (weight > 0.0) value += deviation / weight;
        const size_t i = Index(g, l);
        positions_[i] = value;
        kinds_[i] = SampleKind::kFilled;
        residuals_[i] = 0.0f;
        camera_masks_[i] = 0;
      }
      ++counts.gaps;
      counts.samples += length;
    }
  }
  return counts;
}

void StabilizedTake::Smooth(int frames) {
  const int64_t half = frames / 2;
  if (half < 1) return;
  std::vector<Eigen::Vector3d> prefix;
  for (size_t l = 0; l < labels_; ++l) {
    for (int64_t f = 0; f < frames_;) {
      if (!Usable(f, l)) {
        ++f;
        continue;
      }
      int64_t end = f;
      while (end < frames_ && Usable(end, l)) ++end;
      prefix.assign(size_t(end - f + 1), Eigen::Vector3d::Zero());
      for (int64_t g = f; g < end; ++g) prefix[size_t(g - f + 1)] = prefix[size_t(g - f)] + Position(g, l);
      for (int64_t g = f; g < end; ++g) {
        const int64_t h = std::min({half, g - f, end - 1 - g});
        positions_[Index(g, l)] =
            (prefix[size_t(g + h - f + 1)] - prefix[size_t(g - h - f)]) / double(2 * h + 1);
      }
      f = end;
    }
  }
}

Session StabilizedTake::ToSession(const Session& layout, const HeadTrack* head) const {
  Session session;
  session.point_rate_hz = layout.point_rate_hz;
  session.first_frame_number = layout.first_frame_number;
  session.labels = marker_template_.Labels();
  session.analog = layout.analog;
  session.events = layout.events;
  session.ResizeFrames(frames_);
  for (int64_t f = 0; f < frames_; ++f) {
    for (size_t l = 0; l < labels_; ++l) {
      const size_t i = Index(f, l);
      if (kinds_[i] == SampleKind::kMissing) continue;
      MarkerPoint& p = session.At(f, l);
      p.position_mm = head ? head->poses[size_t(f)].Apply(positions_[i]) : positions_[i];
      p.residual_mm = kinds_[i] == SampleKind::kMeasured ? double(residuals_[i]) : 0.0;
      p.camera_mask = camera_masks_[i];
      p.valid = true;
    }
  }
  return session;
}

}  // namespace mimic::tracking
