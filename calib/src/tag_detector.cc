#include "mimic/calib/tag_detector.h"

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/common/zarray.h>
#include <apriltag/tag36h11.h>
}

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

namespace mimic::calib {
namespace {

// libapriltag puts pixel centres at +0.5 (the top-left pixel spans [0, 1]); OpenCV and mimic put
// the top-left pixel's centre at 0.
constexpr double kApriltagToOpenCv = -0.5;

// libapriltag's limits: it asserts on sides over 32767 px (Debian builds it with its asserts on)
// and reads out of bounds on images under 3 rows. No tag fits in under 16 px.
constexpr int kMinImageSide = 16;
constexpr int kMaxImageSide = 32767;

std::string Reasons(const BoardDetection& d) {
  std::string text;
  auto add = [&](int count, const char* what) {
    if (count == 0) return;
    text += (text.empty() ? "" : ", ") + std::to_string(count) + " " + what;
  };
  add(d.rejected_margin, "with a low decision margin");
  add(d.rejected_not_on_board, "not on the board");
  add(d.rejected_duplicate, "seen twice");
  add(d.rejected_near_border, "at the image border");
  return text.empty() ? "" : " (dropped: " + text + ")";
}

struct Candidate {
  int id = 0;
  std::array<Eigen::Vector2d, 4> corners;  // board corner order, OpenCV convention
};

// A line through `point` along unit `direction`.
struct Line {
  Eigen::Vector2d point, direction;
};

// The outer edge of the black ring between two corners, refitted to the image. The pixels from
// half a bit inside the edge (the ring is one bit wide) to a bit outside it (the white quiet zone),
// along its middle three quarters (near the corners the other edge bends the profile), are fitted by least
// squares with a blurred step: grey = mid + half_step * erf(signed distance from the line / (sqrt(2) blur)),
// over the line's angle and offset, the two grey levels and the blur. Every pixel counts at its own distance,
// so the fit neither snaps to the pixel grid nor drifts outwards with blur as libapriltag's edge refinement
// does. False when the fit fails or leaves the band.
bool FitEdge(const GreyImageView& image,
             const Eigen::Vector2d& a,
             const Eigen::Vector2d& b,
             const Eigen::Vector2d& centre,
             double bit_px,  // the tag's bit across this edge
             Line* line) {
  const double length = (b - a).norm();
  if (!(length > 8.0)) return false;
  const Eigen::Vector2d along = (b - a) / length;
  Eigen::Vector2d normal(-along.y(), along.x());
  if (normal.dot(0.5 * (a + b) - centre) < 0.0) normal = -normal;  // towards the white outside
  const double inside = std::clamp(0.5 * bit_px, 1.0, 4.0), outside = std::clamp(bit_px, 1.0, 6.0);

  struct PixelSample {
    Eigen::Vector2d offset;  // from `a`
    double grey;
  };
  std::vector<PixelSample> samples;
  const Eigen::Vector2d lo = a.cwiseMin(b).array() - outside - 1.0,
                        hi = a.cwiseMax(b).array() + outside + 1.0;
  const int x0 = std::max(0, int(std::floor(lo.x()))), x1 = std::min(image.width - 1, int(std::ceil(hi.x())));
  const int y0 = std::max(0, int(std::floor(lo.y()))),
            y1 = std::min(image.height - 1, int(std::ceil(hi.y())));
  double darkest = 255.0, brightest = 0.0;
  for (int y = y0; y <= y1; ++y) {
    const uint8_t* row = image.pixels + size_t(y) * size_t(image.stride);
    for (int x = x0; x <= x1; ++x) {
      const Eigen::Vector2d offset = Eigen::Vector2d(x, y) - a;
      const double u = offset.dot(along), d = offset.dot(normal);
      if (u < 0.125 * length || u > 0.875 * length || d < -inside || d > outside) continue;
      samples.push_back({offset, double(row[x])});
      darkest = std::min(darkest, double(row[x]));
      brightest = std::max(brightest, double(row[x]));
    }
  }
  if (samples.size() < 12 || !(brightest - darkest > 8.0)) return false;

  // Levenberg-Marquardt over: normal angle, offset along the normal (px), mid grey, half step,
  // blur (px). The step model is far from linear for sharp edges, so steps must lower the cost.
  using Vector5 = Eigen::Matrix<double, 5, 1>;
  Vector5 estimate;
  estimate << std::atan2(normal.y(), normal.x()), 0.0, 0.5 * (brightest + darkest),
      0.5 * (brightest - darkest), 1.0;
  auto evaluate = [&](const Vector5& params, Eigen::Matrix<double, 5, 5>* jtj, Vector5* jtr) {
    const Eigen::Vector2d n(std::cos(params[0]), std::sin(params[0])),
        dn(-std::sin(params[0]), std::cos(params[0]));
    const double scale = 1.0 / (std::sqrt(2.0) * params[4]);
    double cost = 0.0;
    if (jtj) {
      jtj->setZero();
      jtr->setZero();
    }
    for (const PixelSample& p : samples) {
      const double z = (p.offset.dot(n) - params[1]) * scale;
      const double e = std::erf(z);
      const double residual = params[2] + params[3] * e - p.grey;
      cost += residual * residual;
      if (!jtj) continue;
      const double de = 2.0 / std::sqrt(M_PI) * std::exp(-z * z);
      const double slope = params[3] * de * scale;
      Vector5 j;
      j << slope * p.offset.dot(dn), -slope, 1.0, e, -params[3] * de * z / params[4];
      *jtj += j * j.transpose();
      *jtr += j * residual;
    }
    return cost;
  };
  Eigen::Matrix<double, 5, 5> jtj;
  Vector5 jtr;
  double cost = evaluate(estimate, &jtj, &jtr), lambda = 1e-3;
  for (int iteration = 0; iteration < 30 && lambda < 1e8; ++iteration) {
    Eigen::Matrix<double, 5, 5> damped = jtj;
    damped.diagonal() += lambda * jtj.diagonal().cwiseMax(1e-9);
    const Vector5 step = damped.ldlt().solve(-jtr);
    Vector5 trial = estimate + step;
    trial[4] = std::clamp(trial[4], 0.3, 2.0 * outside);
    const double trial_cost = step.allFinite() ? evaluate(trial, nullptr, nullptr) : HUGE_VAL;
    if (trial_cost < cost) {
      estimate = trial;
      // A thousandth of a pixel across the edge, and as little turn over the edge's length.
      const bool converged = std::abs(step[1]) < 1e-3 && std::abs(step[0]) * length < 1e-3;
      cost = evaluate(estimate, &jtj, &jtr);
      lambda = std::max(lambda / 4.0, 1e-9);
      if (converged) break;
    } else {
      lambda *= 8.0;
    }
  }
  const double offset = estimate[1];
  if (!(std::abs(offset) < 0.75 * inside) || !(estimate[3] > 4.0)) return false;
  const Eigen::Vector2d n(std::cos(estimate[0]), std::sin(estimate[0]));
  line->point = a + offset * n;
  line->direction = Eigen::Vector2d(-n.y(), n.x());
  return true;
}

// The corners as the intersections of the refitted edges; false (corners unchanged) when an edge
// could not be fitted or a corner would move further than `max_shift_px`.
bool RefineCorners(const GreyImageView& image, double max_shift_px, std::array<Eigen::Vector2d, 4>* corners) {
  const std::array<Eigen::Vector2d, 4>& c = *corners;
  const Eigen::Vector2d centre = 0.25 * (c[0] + c[1] + c[2] + c[3]);
  std::array<Line, 4> edges;  // edge k runs from corner k to corner k + 1
  for (size_t k = 0; k < 4; ++k) {
    // Across edge k the tag spans edges k - 1 and k + 1 (foreshortened differently when tilted).
    const double across = 0.5 * ((c[k] - c[(k + 3) % 4]).norm() + (c[(k + 2) % 4] - c[(k + 1) % 4]).norm());
    if (!FitEdge(image, c[k], c[(k + 1) % 4], centre, across / 8.0, &edges[k])) return false;
  }
  std::array<Eigen::Vector2d, 4> refined;
  for (size_t k = 0; k < 4; ++k) {
    const Line& e1 = edges[(k + 3) % 4];
    const Line& e2 = edges[k];
    Eigen::Matrix2d m;
    m << e1.direction, -e2.direction;
    if (!(std::abs(m.determinant()) > 1e-3)) return false;
    const Eigen::Vector2d t = m.inverse() * (e2.point - e1.point);
    refined[k] = e1.point + t.x() * e1.direction;
    if (!refined[k].allFinite() || (refined[k] - c[k]).norm() > max_shift_px) return false;
  }
  *corners = refined;
  return true;
}

}  // namespace

Result<GreyImage> ReadGreyImage(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return NotFound(path.string() + ": no such image file");
  cv::Mat grey;
  try {
    const cv::Mat read = cv::imread(path.string(), cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
    if (read.empty()) return DataLoss(path.string() + ": not an image OpenCV can read");
    cv::Mat eight = read;
    if (read.depth() == CV_16U) read.convertTo(eight, CV_8U, 1.0 / 257.0);
    if (eight.depth() != CV_8U) return Unsupported(path.string() + ": only 8- and 16-bit images are read");
    if (eight.channels() == 1) {
      grey = eight;
    } else if (eight.channels() == 3) {
      cv::cvtColor(eight, grey, cv::COLOR_BGR2GRAY);
    } else if (eight.channels() == 4) {
      cv::cvtColor(eight, grey, cv::COLOR_BGRA2GRAY);
    } else {
      return Unsupported(path.string() + ": " + std::to_string(eight.channels()) + " channels");
    }
  } catch (const cv::Exception& e) {
    return DataLoss(path.string() + ": cannot read the image: " + e.err);
  }
  GreyImage image;
  image.width = grey.cols;
  image.height = grey.rows;
  image.pixels.resize(size_t(grey.cols) * size_t(grey.rows));
  for (int y = 0; y < grey.rows; ++y) {
    std::copy(grey.ptr<uint8_t>(y),
              grey.ptr<uint8_t>(y) + grey.cols,
              image.pixels.data() + size_t(y) * size_t(grey.cols));
  }
  return image;
}

Status TagDetectorOptions::Validate() const {
  if (max_hamming < 0 || max_hamming > 2) {
    return InvalidArgument(
        "tag detector: max_hamming must lie within 0..2 (the family corrects at most 2 bits)");
  }
  if (!(min_decision_margin >= 0.0) || !std::isfinite(min_decision_margin)) {
    return InvalidArgument("tag detector: min_decision_margin must be a non-negative number");
  }
  if (!(border_px >= 0.0 && border_px <= 1000.0)) {
    return InvalidArgument("tag detector: border_px must lie within 0..1000");
  }
  if (min_tags < 1) return InvalidArgument("tag detector: min_tags must be at least 1");
  if (!(max_refine_shift_px > 0.0) || !std::isfinite(max_refine_shift_px)) {
    return InvalidArgument("tag detector: max_refine_shift_px must be positive");
  }
  if (min_contrast < 1 || min_contrast > 255) {
    return InvalidArgument("tag detector: min_contrast must lie within 1..255 grey levels");
  }
  return Status::Ok();
}

struct TagDetector::Impl {
  BoardOptions board;
  TagDetectorOptions options;
  apriltag_family_t* family = nullptr;
  apriltag_detector_t* detector = nullptr;

  ~Impl() {
    if (detector) apriltag_detector_destroy(detector);
    if (family) tag36h11_destroy(family);
  }
};

TagDetector::TagDetector(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
TagDetector::TagDetector(TagDetector&& other) noexcept = default;
TagDetector& TagDetector::operator=(TagDetector&& other) noexcept = default;
TagDetector::~TagDetector() = default;

Result<TagDetector> TagDetector::Create(const BoardOptions& board, const TagDetectorOptions& options) {
  MIMIC_RETURN_IF_ERROR(board.Validate());
  MIMIC_RETURN_IF_ERROR(options.Validate());
  auto impl = std::make_unique<Impl>();
  impl->board = board;
  impl->options = options;
  impl->family = tag36h11_create();
  impl->detector = apriltag_detector_create();
  if (!impl->family || !impl->detector) return IoError("tag detector: libapriltag could not allocate");
  // The decoder corrects at most max_hamming bits, so a tag needing more is never reported.
  apriltag_detector_add_family_bits(impl->detector, impl->family, options.max_hamming);
  impl->detector->nthreads = 1;
  // Full resolution: libapriltag 3.3 recovers decimated coordinates inconsistently, and
  // calibration wants every corner it can get.
  impl->detector->quad_decimate = 1.0f;
  // No blur before finding quads: at decimate 1, libapriltag 3.3 blurs the caller's image in place.
  impl->detector->quad_sigma = 0.0f;
  impl->detector->refine_edges = true;
  impl->detector->qtp.min_white_black_diff = options.min_contrast;
  return TagDetector(std::move(impl));
}

Result<BoardDetection> TagDetector::Detect(const GreyImageView& image, std::string_view source_view) {
  const std::string source(source_view);
  if (!image.pixels || image.width < kMinImageSide || image.height < kMinImageSide) {
    return InvalidArgument(source + ": " + std::to_string(image.width) + " x " +
                           std::to_string(image.height) + " pixels is too small to show a tag (" +
                           std::to_string(kMinImageSide) + " per side)");
  }
  if (image.width > kMaxImageSide || image.height > kMaxImageSide) {
    return Unsupported(source + ": " + std::to_string(image.width) + " x " + std::to_string(image.height) +
                       " pixels is larger than the tag detector handles (32767 per side)");
  }
  if (image.stride < image.width) {
    return InvalidArgument(source + ": row stride " + std::to_string(image.stride) + " is below the width " +
                           std::to_string(image.width));
  }
  const Impl& impl = *impl_;
  // libapriltag reads the image without writing it (with quad_sigma 0 it makes no blurred copy).
  image_u8_t wrapped{image.width, image.height, image.stride, const_cast<uint8_t*>(image.pixels)};
  zarray_t* found = apriltag_detector_detect(impl.detector, &wrapped);
  if (!found) return IoError(source + ": libapriltag failed");

  BoardDetection detection;
  std::vector<Candidate> candidates;
  const double lo = impl.options.border_px - 0.5;
  const double hi_x = image.width - 0.5 - impl.options.border_px;
  const double hi_y = image.height - 0.5 - impl.options.border_px;
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* tag = nullptr;
    zarray_get(found, i, &tag);
    if (!(tag->decision_margin >= impl.options.min_decision_margin)) {
      ++detection.rejected_margin;
      continue;
    }
    if (impl.board.PointId(tag->id, 0) < 0) {
      ++detection.rejected_not_on_board;
      continue;
    }
    Candidate c;
    c.id = tag->id;
    bool inside = true;
    // libapriltag's corners wrap counter-clockwise from tag coordinates (-1, +1), which is the
    // bottom-left of the upright printed tag: the board's corner order.
    for (int k = 0; k < 4; ++k) {
      c.corners[size_t(k)] =
          Eigen::Vector2d(tag->p[k][0] + kApriltagToOpenCv, tag->p[k][1] + kApriltagToOpenCv);
      const Eigen::Vector2d& p = c.corners[size_t(k)];
      inside = inside && p.allFinite() && p.x() >= lo && p.y() >= lo && p.x() <= hi_x && p.y() <= hi_y;
    }
    if (!inside) {
      ++detection.rejected_near_border;
      continue;
    }
    candidates.push_back(c);
  }
  apriltag_detections_destroy(found);

  std::map<int, int> copies;
  for (const Candidate& c : candidates) ++copies[c.id];
  std::vector<Candidate> accepted;
  for (const Candidate& c : candidates) {
    if (copies[c.id] > 1) {
      ++detection.rejected_duplicate;
    } else {
      accepted.push_back(c);
    }
  }
  if (int(accepted.size()) < impl.options.min_tags) {
    const std::string ids = "tag36h11 " + std::to_string(impl.board.first_id) + ".." +
                            std::to_string(impl.board.first_id + impl.board.tag_count() - 1);
    if (accepted.empty()) {
      return NotFound(source + ": no tags of the board (" + ids + ") found" + Reasons(detection));
    }
    return NotFound(source + ": only " + std::to_string(accepted.size()) + " usable tags of the board (" +
                    ids + "), at least " + std::to_string(impl.options.min_tags) + " needed" +
                    Reasons(detection));
  }
  std::sort(
      accepted.begin(), accepted.end(), [](const Candidate& a, const Candidate& b) { return a.id < b.id; });

  if (impl.options.refine_edges) {
    for (Candidate& c : accepted) RefineCorners(image, impl.options.max_refine_shift_px, &c.corners);
  }
  for (const Candidate& c : accepted) {
    detection.tag_ids.push_back(c.id);
    for (int k = 0; k < 4; ++k) {
      detection.point_ids.push_back(impl.board.PointId(c.id, k));
      detection.pixels.push_back(c.corners[size_t(k)]);
    }
  }
  return detection;
}

}  // namespace mimic::calib
