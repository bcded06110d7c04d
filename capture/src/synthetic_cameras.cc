#include "mimic/capture/synthetic_cameras.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <numbers>
#include <random>
#include <set>
#include <string>
#include <thread>

#include "mimic/capture/replay_source.h"

namespace mimic::capture {
namespace {

constexpr double kPixelAreaVariance = 1.0 / 12.0;  // a pixel's box response as a Gaussian's variance
// px between nodes of the undistortion grid: interpolating rays over 4 px stays within 0.01 px of
// exact undistortion for marker-camera lenses.
constexpr int kGridStep = 4;
constexpr double kMinDepthMm = 1e-6;
constexpr int kMaxImageSide = 16384;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// An image reads the rig's noise field from a random offset up to this: frames get different
// noise without a field of noise per frame.
constexpr size_t kNoiseOffsets = 65536;

uint8_t Saturate(double dn) { return uint8_t(std::clamp(dn, 0.0, 255.0) + 0.5); }

bool Finite(double v) { return std::isfinite(v); }

// The image of a uniform disc of radius q blurred by a unit Gaussian, at distance s from the disc's
// centre (q and s in units of the blur's sigma), tabulated once per process. Discs larger than
// kMaxRadius reuse the edge of the largest one shifted outwards: their edge is nearly straight.
class DiscProfile {
 public:
  static constexpr double kMaxRadius = 8.0;
  static constexpr double kRadiusStep = 0.25;
  static constexpr double kDistanceStep = 0.125;
  static constexpr double kReach = 4.0;  // beyond q + kReach a disc adds under 1e-4 of its peak

  struct Lookup {
    const float* low = nullptr;
    const float* high = nullptr;
    double high_weight = 0.0;
    double shift = 0.0;
  };

  static const DiscProfile& Get() {
    static const DiscProfile profile;
    return profile;
  }

  Lookup For(double q) const {
    Lookup lookup;
    if (q >= kMaxRadius) {
      lookup.low = lookup.high = &table_[size_t(rows_ - 1) * size_t(columns_)];
      lookup.shift = q - kMaxRadius;
      return lookup;
    }
    const double x = std::max(q, 0.0) / kRadiusStep;
    const int row = std::min(int(x), rows_ - 2);
    lookup.low = &table_[size_t(row) * size_t(columns_)];
    lookup.high = lookup.low + columns_;
    lookup.high_weight = x - row;
    return lookup;
  }

  double At(const Lookup& lookup, double s) const {
    const double x = std::max(s - lookup.shift, 0.0) / kDistanceStep;
    const int i = int(x);
    if (i >= columns_ - 1) return 0.0;
    const double f = x - i;
    const double low = lookup.low[i] + f * (lookup.low[i + 1] - lookup.low[i]);
    const double high = lookup.high[i] + f * (lookup.high[i + 1] - lookup.high[i]);
    return low + lookup.high_weight * (high - low);
  }

 private:
  DiscProfile() {
    rows_ = int(std::lround(kMaxRadius / kRadiusStep)) + 1;
    columns_ = int(std::lround((kMaxRadius + kReach) / kDistanceStep)) + 2;
    table_.assign(size_t(rows_) * size_t(columns_), 0.0f);
    const auto normal_cdf = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };
    const double inv_sqrt_2pi = 1.0 / std::sqrt(2.0 * std::numbers::pi);
    // The disc's chords at height y = q sin(t) span x in +-q cos(t); integrating over t keeps the
    // integrand smooth at the disc's top and bottom. Simpson's rule on [0, pi/2], doubled.
    constexpr int kIntervals = 64;
    const double h = 0.5 * std::numbers::pi / kIntervals;
    std::vector<double> weights(kIntervals + 1), half_chords(kIntervals + 1);
    for (int row = 1; row < rows_; ++row) {
      const double q = row * kRadiusStep;
      for (int k = 0; k <= kIntervals; ++k) {
        const double t = k * h, y = q * std::sin(t);
        half_chords[size_t(k)] = q * std::cos(t);
        const double simpson = (k == 0 || k == kIntervals) ? 1.0 : (k % 2 ? 4.0 : 2.0);
        weights[size_t(k)] =
            2.0 * h / 3.0 * simpson * inv_sqrt_2pi * std::exp(-0.5 * y * y) * half_chords[size_t(k)];
      }
      for (int column = 0; column < columns_; ++column) {
        const double s = column * kDistanceStep;
        double sum = 0.0;
        for (int k = 0; k <= kIntervals; ++k) {
          const double c = half_chords[size_t(k)];
          sum += weights[size_t(k)] * (normal_cdf(c - s) - normal_cdf(-c - s));
        }
        table_[size_t(row) * size_t(columns_) + size_t(column)] = float(sum);
      }
    }
  }

  int rows_ = 0, columns_ = 0;
  std::vector<float> table_;
};

Status ValidateCamera(const calib::CameraModel& camera) {
  const calib::CameraIntrinsics& k = camera.intrinsics;
  const std::string name = "synthetic camera '" + camera.id + "': ";
  if (camera.id.empty()) return InvalidArgument("synthetic camera: empty id");
  if (k.width <= 0 || k.height <= 0 || k.width > kMaxImageSide || k.height > kMaxImageSide) {
    return InvalidArgument(name + "image size " + std::to_string(k.width) + "x" + std::to_string(k.height) +
                           " outside 1.." + std::to_string(kMaxImageSide));
  }
  if (!(k.fx > 0.0) || !(k.fy > 0.0) || !Finite(k.fx) || !Finite(k.fy) || !Finite(k.cx) || !Finite(k.cy)) {
    return InvalidArgument(name + "focal lengths must be finite and > 0, the principal point finite");
  }
  for (double d : k.distortion) {
    if (!Finite(d)) return InvalidArgument(name + "distortion coefficients must be finite");
  }
  if (!camera.world_to_camera.matrix().allFinite()) return InvalidArgument(name + "pose is not finite");
  return Status::Ok();
}

// A field of Gaussian noise and the background plus that noise, rounded to DN, read at an offset.
struct NoiseField {
  std::vector<float> noise;
  std::vector<uint8_t> noisy_background;

  NoiseField(size_t size, const SyntheticImageOptions& image, uint64_t seed) {
    if (!(image.noise_sigma_dn > 0.0)) return;
    std::mt19937_64 rng(seed);
    std::normal_distribution<float> normal(0.0f, float(image.noise_sigma_dn));
    noise.resize(size);
    noisy_background.resize(size);
    for (size_t i = 0; i < size; ++i) {
      noise[i] = normal(rng);
      noisy_background[i] = Saturate(image.background_dn + noise[i]);
    }
  }
};

// What one camera needs to draw its images fast: the lens's field, the static reflections already
// drawn, and (built when a plane is first drawn) the undistorted ray of every pixel on a coarse
// grid, so a pixel's subsamples need no iterative undistortion.
class CameraRenderer {
 public:
  CameraRenderer(const calib::CameraModel& camera,
                 const SyntheticImageOptions& image,
                 const std::vector<StaticReflection>& reflections)
      : camera_(camera),
        image_(image),
        width_(camera.intrinsics.width),
        height_(camera.intrinsics.height),
        edge_sigma_px_(std::sqrt(image.blur_sigma_px * image.blur_sigma_px + kPixelAreaVariance)) {
    FindField();
    BuildReflections(reflections);
  }

  int width() const { return width_; }
  int height() const { return height_; }
  size_t pixel_count() const { return size_t(width_) * size_t(height_); }

  void Project(const Eigen::Vector3d& world_mm, SyntheticMarkerTruth* truth) const {
    truth->world_mm = world_mm;
    truth->pixel = Eigen::Vector2d(kNaN, kNaN);
    truth->radius_px = 0.0;
    truth->in_view = false;
    const Eigen::Vector3d c = camera_.world_to_camera * world_mm;
    if (!(c.z() > kMinDepthMm)) return;
    const Eigen::Vector2d n = c.head<2>() / c.z();
    if (!(n.squaredNorm() <= max_normalized_r2_)) return;
    const calib::CameraIntrinsics& k = camera_.intrinsics;
    truth->pixel = k.Distort(n);
    // The disc's radius scales with the lens's local magnification (px per normalized unit).
    constexpr double kStep = 1e-6;
    const Eigen::Vector2d along_x = (k.Distort(n + Eigen::Vector2d(kStep, 0.0)) - truth->pixel) / kStep;
    const Eigen::Vector2d along_y = (k.Distort(n + Eigen::Vector2d(0.0, kStep)) - truth->pixel) / kStep;
    const double magnification = std::sqrt(std::abs(along_x.x() * along_y.y() - along_x.y() * along_y.x()));
    truth->radius_px = 0.5 * image_.marker_diameter_mm / c.z() * magnification;
    truth->in_view = k.Contains(truth->pixel);
  }

  void FillBackground(const uint8_t* noisy_background, uint8_t* pixels) const {
    if (noisy_background) {
      std::memcpy(pixels, noisy_background, pixel_count());
    } else {
      std::memset(pixels, Saturate(image_.background_dn), pixel_count());
    }
  }

  void DrawReflections(uint8_t* pixels) const {
    for (const auto& [index, dn] : reflection_dn_) pixels[index] = Saturate(pixels[index] + dn);
  }

  void DrawDisc(const Eigen::Vector2d& centre, double radius_px, double amplitude_dn, uint8_t* pixels) const {
    ForDisc(centre, radius_px, amplitude_dn, [pixels](size_t index, double dn) {
      pixels[index] = Saturate(pixels[index] + dn);
    });
  }

  // Draws the plane's front where this camera sees it; `noise` (nullable) is the noise field at
  // this image's offset. False when the plane shows this camera its back or its edge.
  bool DrawPlane(const PlaneTexture& plane,
                 const Eigen::Isometry3d& world_from_plane,
                 const float* noise,
                 uint8_t* pixels) {
    const Eigen::Isometry3d camera_from_plane = camera_.world_to_camera * world_from_plane;
    if (!camera_from_plane.matrix().allFinite()) return false;
    // Plane point (u, v, 0) -> camera point m * (u, v, 1); det(m) is the camera's distance to the
    // plane, positive when the camera is on the front (-z) side.
    Eigen::Matrix3d m;
    m << camera_from_plane.linear().col(0), camera_from_plane.linear().col(1),
        camera_from_plane.translation();
    if (!(m.determinant() > kMinDepthMm)) return false;
    // Normalized ray (x, y, 1) -> (u, v, 1) / depth. Linear, so a cell's bilinear patch of rays
    // maps to a bilinear patch of homogeneous plane points, exactly.
    const Eigen::Matrix3d ray_to_plane = m.inverse();
    const Eigen::Matrix<double, 3, 2> ray_to_plane_xy = ray_to_plane.leftCols<2>();
    BuildGrid();
    plane_dn_.assign(pixel_count(), float(image_.background_dn));

    const int samples = image_.plane_supersampling;
    const double weight = 1.0 / (samples * samples);
    const double texels_per_mm_x = plane.width / plane.width_mm;
    const double texels_per_mm_y = plane.height / plane.height_mm;
    const auto texel = [&plane](int x, int y) {
      return double(plane.texels[size_t(std::clamp(y, 0, plane.height - 1)) * size_t(plane.width) +
                                 size_t(std::clamp(x, 0, plane.width - 1))]);
    };
    int x0 = width_, y0 = height_, x1 = -1, y1 = -1;
    for (int j = 0; j < cells_y_; ++j) {
      for (int i = 0; i < cells_x_; ++i) {
        const Cell& cell = cells_[size_t(j) * size_t(cells_x_) + size_t(i)];
        const Eigen::Vector3d origin = ray_to_plane * Eigen::Vector3d(cell.origin.x(), cell.origin.y(), 1.0);
        const Eigen::Vector3d along_x = ray_to_plane_xy * cell.along_x;
        const Eigen::Vector3d along_y = ray_to_plane_xy * cell.along_y;
        const Eigen::Vector3d twist = ray_to_plane_xy * cell.twist;
        if (Misses(plane, {origin, origin + along_x, origin + along_y, origin + along_x + along_y + twist})) {
          continue;
        }
        const int px0 = i * kGridStep, py0 = j * kGridStep;
        const int px1 = std::min(px0 + kGridStep, width_) - 1, py1 = std::min(py0 + kGridStep, height_) - 1;
        x0 = std::min(x0, px0);
        y0 = std::min(y0, py0);
        x1 = std::max(x1, px1);
        y1 = std::max(y1, py1);
        for (int y = py0; y <= py1; ++y) {
          for (int x = px0; x <= px1; ++x) {
            double sum = 0.0;
            for (int sy = 0; sy < samples; ++sy) {
              for (int sx = 0; sx < samples; ++sx) {
                // One sample per cell of an S x S grid, placed so that no two share a row or a
                // column of the finer S^2 x S^2 grid: edges near the pixel axes get S^2 levels of
                // coverage instead of S. (a, b): the sample's place in the grid cell.
                const double a = (x - px0 + (sx + (sy + 0.5) / samples) / samples) / kGridStep;
                const double b = (y - py0 + (sy + (sx + 0.5) / samples) / samples) / kGridStep;
                const Eigen::Vector3d p = origin + a * along_x + b * (along_y + a * twist);
                double value = image_.background_dn;
                if (p.z() > 0.0) {
                  const double u = p.x() / p.z(), v = p.y() / p.z();
                  if (u >= 0.0 && u <= plane.width_mm && v >= 0.0 && v <= plane.height_mm) {
                    // Bilinear between texel centres.
                    const double tx = u * texels_per_mm_x - 0.5, ty = v * texels_per_mm_y - 0.5;
                    const int ix = int(std::floor(tx)), iy = int(std::floor(ty));
                    const double fx = tx - ix, fy = ty - iy;
                    const double t00 = texel(ix, iy), t10 = texel(ix + 1, iy);
                    const double t01 = texel(ix, iy + 1), t11 = texel(ix + 1, iy + 1);
                    const double top = t00 + fx * (t10 - t00), bottom = t01 + fx * (t11 - t01);
                    value = top + fy * (bottom - top);
                  }
                }
                sum += value;
              }
            }
            plane_dn_[size_t(y) * size_t(width_) + size_t(x)] = float(sum * weight);
          }
        }
      }
    }
    if (x1 < 0) return true;  // in front, but outside the image
    const int margin = image_.blur_sigma_px > 0.0 ? int(std::ceil(4.0 * image_.blur_sigma_px)) : 0;
    x0 = std::max(0, x0 - margin);
    y0 = std::max(0, y0 - margin);
    x1 = std::min(width_ - 1, x1 + margin);
    y1 = std::min(height_ - 1, y1 + margin);
    if (margin > 0) Blur(x0, y0, x1, y1);
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const size_t index = size_t(y) * size_t(width_) + size_t(x);
        pixels[index] = Saturate(noise ? plane_dn_[index] + noise[index] : plane_dn_[index]);
      }
    }
    return true;
  }

 private:
  // Bilinear patch of normalized coordinates over one grid cell.
  struct Cell {
    Eigen::Vector2d origin, along_x, along_y, twist;
  };

  // True when no ray of a cell (corners given as homogeneous plane points) meets the print: all
  // behind the camera, or all in front and beyond one edge. Exact for the bilinear patch, which
  // lies within its corners' convex hull.
  static bool Misses(const PlaneTexture& plane, std::initializer_list<Eigen::Vector3d> corners) {
    int in_front = 0, left = 0, right = 0, above = 0, below = 0;
    for (const Eigen::Vector3d& c : corners) {
      if (!(c.z() > 0.0)) continue;
      ++in_front;
      left += c.x() < 0.0;
      right += c.x() > plane.width_mm * c.z();
      above += c.y() < 0.0;
      below += c.y() > plane.height_mm * c.z();
    }
    const int n = int(corners.size());
    if (in_front == 0) return true;
    return in_front == n && (left == n || right == n || above == n || below == n);
  }

  // The lens's field: a little beyond the rays of the image's border. Points further out are not
  // in view even where the distortion polynomial would fold them back into the image.
  void FindField() {
    const calib::CameraIntrinsics& k = camera_.intrinsics;
    double max_r2 = 0.0;
    const auto extend = [&](double x, double y) {
      max_r2 = std::max(max_r2, k.Undistort(Eigen::Vector2d(x, y)).squaredNorm());
    };
    for (int x = 0; x <= width_; x += kGridStep) {
      extend(x - 0.5, -0.5);
      extend(x - 0.5, height_ - 0.5);
    }
    for (int y = 0; y <= height_; y += kGridStep) {
      extend(-0.5, y - 0.5);
      extend(width_ - 0.5, y - 0.5);
    }
    extend(width_ - 0.5, height_ - 0.5);
    max_normalized_r2_ = 1.21 * max_r2;
  }

  void BuildGrid() {
    if (!cells_.empty()) return;
    const calib::CameraIntrinsics& k = camera_.intrinsics;
    cells_x_ = (width_ + kGridStep - 1) / kGridStep;
    cells_y_ = (height_ + kGridStep - 1) / kGridStep;
    const int nodes_x = cells_x_ + 1;
    std::vector<Eigen::Vector2d> nodes(size_t(nodes_x) * size_t(cells_y_ + 1));
    for (int j = 0; j <= cells_y_; ++j) {
      for (int i = 0; i < nodes_x; ++i) {
        nodes[size_t(j) * size_t(nodes_x) + size_t(i)] =
            k.Undistort(Eigen::Vector2d(-0.5 + i * kGridStep, -0.5 + j * kGridStep));
      }
    }
    cells_.resize(size_t(cells_x_) * size_t(cells_y_));
    for (int j = 0; j < cells_y_; ++j) {
      for (int i = 0; i < cells_x_; ++i) {
        const Eigen::Vector2d& n00 = nodes[size_t(j) * size_t(nodes_x) + size_t(i)];
        const Eigen::Vector2d& n10 = nodes[size_t(j) * size_t(nodes_x) + size_t(i + 1)];
        const Eigen::Vector2d& n01 = nodes[size_t(j + 1) * size_t(nodes_x) + size_t(i)];
        const Eigen::Vector2d& n11 = nodes[size_t(j + 1) * size_t(nodes_x) + size_t(i + 1)];
        Cell& cell = cells_[size_t(j) * size_t(cells_x_) + size_t(i)];
        cell.origin = n00;
        cell.along_x = n10 - n00;
        cell.along_y = n01 - n00;
        cell.twist = n11 - n10 - n01 + n00;
      }
    }
  }

  void BuildReflections(const std::vector<StaticReflection>& reflections) {
    if (reflections.empty()) return;
    std::vector<float> dn(pixel_count(), 0.0f);
    for (const StaticReflection& r : reflections) {
      ForDisc(r.pixel, r.radius_px, r.brightness_dn - image_.background_dn, [&dn](size_t index, double v) {
        dn[index] += float(v);
      });
    }
    for (size_t i = 0; i < dn.size(); ++i) {
      if (std::abs(dn[i]) >= 1e-3f) reflection_dn_.emplace_back(i, dn[i]);
    }
  }

  // Calls f(pixel index, DN) for the pixels a blurred disc reaches.
  template <typename F>
  void ForDisc(const Eigen::Vector2d& centre, double radius_px, double amplitude_dn, F&& f) const {
    const DiscProfile& profile = DiscProfile::Get();
    const double inv_sigma = 1.0 / edge_sigma_px_;
    const DiscProfile::Lookup lookup = profile.For(radius_px * inv_sigma);
    const double reach = radius_px + DiscProfile::kReach * edge_sigma_px_;
    const int x0 = std::max(0, int(std::ceil(centre.x() - reach)));
    const int x1 = std::min(width_ - 1, int(std::floor(centre.x() + reach)));
    const int y0 = std::max(0, int(std::ceil(centre.y() - reach)));
    const int y1 = std::min(height_ - 1, int(std::floor(centre.y() + reach)));
    for (int y = y0; y <= y1; ++y) {
      const double dy = y - centre.y();
      for (int x = x0; x <= x1; ++x) {
        const double dx = x - centre.x();
        const double coverage = profile.At(lookup, std::sqrt(dx * dx + dy * dy) * inv_sigma);
        if (coverage > 0.0) f(size_t(y) * size_t(width_) + size_t(x), amplitude_dn * coverage);
      }
    }
  }

  // Separable Gaussian blur of plane_dn_ over [x0, x1] x [y0, y1], clamped at the image's border;
  // outside the drawn cells plane_dn_ holds the background.
  void Blur(int x0, int y0, int x1, int y1) {
    const double sigma = image_.blur_sigma_px;
    const int radius = int(std::ceil(4.0 * sigma));
    std::vector<double> kernel(size_t(2 * radius + 1));
    double total = 0.0;
    for (int i = -radius; i <= radius; ++i) {
      kernel[size_t(i + radius)] = std::exp(-0.5 * i * i / (sigma * sigma));
      total += kernel[size_t(i + radius)];
    }
    for (double& k : kernel) k /= total;
    scratch_.resize(pixel_count());
    const int rows0 = std::max(0, y0 - radius), rows1 = std::min(height_ - 1, y1 + radius);
    for (int y = rows0; y <= rows1; ++y) {
      const float* in = &plane_dn_[size_t(y) * size_t(width_)];
      for (int x = x0; x <= x1; ++x) {
        double sum = 0.0;
        for (int i = -radius; i <= radius; ++i) {
          sum += kernel[size_t(i + radius)] * in[std::clamp(x + i, 0, width_ - 1)];
        }
        scratch_[size_t(y) * size_t(width_) + size_t(x)] = float(sum);
      }
    }
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        double sum = 0.0;
        for (int i = -radius; i <= radius; ++i) {
          sum += kernel[size_t(i + radius)] *
                 scratch_[size_t(std::clamp(y + i, rows0, rows1)) * size_t(width_) + size_t(x)];
        }
        plane_dn_[size_t(y) * size_t(width_) + size_t(x)] = float(sum);
      }
    }
  }

  calib::CameraModel camera_;
  SyntheticImageOptions image_;
  int width_ = 0, height_ = 0;
  double edge_sigma_px_ = 0.0;  // optical blur and the pixel's area together
  double max_normalized_r2_ = 0.0;
  int cells_x_ = 0, cells_y_ = 0;
  std::vector<Cell> cells_;
  std::vector<std::pair<size_t, float>> reflection_dn_;  // pixel index, DN added
  std::vector<float> plane_dn_, scratch_;                // plane drawing scratch, reused
};

std::mt19937_64 StreamFor(uint64_t seed, int64_t number, int camera) {
  std::seed_seq seq{uint32_t(seed),
                    uint32_t(seed >> 32),
                    uint32_t(number),
                    uint32_t(uint64_t(number) >> 32),
                    uint32_t(camera)};
  return std::mt19937_64(seq);
}

double Uniform(std::mt19937_64& rng) { return double(rng() >> 11) * 0x1.0p-53; }

}  // namespace

Status PlaneTexture::Validate() const {
  if (width <= 0 || height <= 0 || width > kMaxImageSide || height > kMaxImageSide) {
    return InvalidArgument("plane texture: size " + std::to_string(width) + "x" + std::to_string(height) +
                           " outside 1.." + std::to_string(kMaxImageSide));
  }
  if (texels.size() != size_t(width) * size_t(height)) {
    return InvalidArgument("plane texture: " + std::to_string(texels.size()) + " texels for " +
                           std::to_string(width) + "x" + std::to_string(height));
  }
  if (!(width_mm > 0.0) || !(height_mm > 0.0) || !Finite(width_mm) || !Finite(height_mm)) {
    return InvalidArgument("plane texture: width_mm and height_mm must be finite and > 0");
  }
  return Status::Ok();
}

Status SyntheticImageOptions::Validate() const {
  const auto dn = [](double v) { return v >= 0.0 && v <= 255.0; };
  if (!dn(background_dn)) return InvalidArgument("synthetic image: background_dn must be in 0..255");
  if (!dn(marker_peak_dn)) return InvalidArgument("synthetic image: marker_peak_dn must be in 0..255");
  if (!(marker_diameter_mm > 0.0) || !Finite(marker_diameter_mm)) {
    return InvalidArgument("synthetic image: marker_diameter_mm must be finite and > 0");
  }
  if (!(blur_sigma_px >= 0.0 && blur_sigma_px <= 20.0)) {
    return InvalidArgument("synthetic image: blur_sigma_px must be in 0..20");
  }
  if (!(noise_sigma_dn >= 0.0 && noise_sigma_dn <= 100.0)) {
    return InvalidArgument("synthetic image: noise_sigma_dn must be in 0..100");
  }
  if (plane_supersampling < 1 || plane_supersampling > 8) {
    return InvalidArgument("synthetic image: plane_supersampling must be in 1..8");
  }
  return Status::Ok();
}

Status SyntheticRigOptions::Validate() const {
  if (cameras.empty()) return InvalidArgument("synthetic rig: no cameras");
  std::set<std::string> ids;
  for (const calib::CameraModel& camera : cameras) {
    MIMIC_RETURN_IF_ERROR(ValidateCamera(camera));
    if (!ids.insert(camera.id).second) {
      return InvalidArgument("synthetic rig: camera id '" + camera.id + "' given twice");
    }
  }
  if (!(frames_per_second > 0.0 && frames_per_second <= 1e6)) {
    return InvalidArgument("synthetic rig: frames_per_second must be in (0, 1e6]");
  }
  const double period_ns = 1e9 / frames_per_second;
  if (!exposure_offset_ns.empty()) {
    if (exposure_offset_ns.size() != cameras.size()) {
      return InvalidArgument("synthetic rig: " + std::to_string(exposure_offset_ns.size()) +
                             " exposure offsets for " + std::to_string(cameras.size()) + " cameras");
    }
    for (size_t c = 0; c < cameras.size(); ++c) {
      if (!(std::abs(double(exposure_offset_ns[c])) < period_ns)) {
        return InvalidArgument("synthetic rig: camera '" + cameras[c].id + "': exposure offset " +
                               std::to_string(exposure_offset_ns[c]) + " ns is not within one frame period");
      }
    }
  }
  if (sets < 0) return InvalidArgument("synthetic rig: sets must be >= 0");
  MIMIC_RETURN_IF_ERROR(image.Validate());
  if (!reflections.empty()) {
    if (reflections.size() != cameras.size()) {
      return InvalidArgument("synthetic rig: reflection lists for " + std::to_string(reflections.size()) +
                             " cameras, " + std::to_string(cameras.size()) + " cameras given");
    }
    for (size_t c = 0; c < cameras.size(); ++c) {
      for (const StaticReflection& r : reflections[c]) {
        if (!r.pixel.allFinite() || !(r.radius_px > 0.0) || !Finite(r.radius_px) ||
            !(r.brightness_dn >= 0.0) || !(r.brightness_dn <= 255.0)) {
          return InvalidArgument("synthetic rig: camera '" + cameras[c].id +
                                 "': a reflection needs a finite pixel, radius_px > 0 and brightness_dn "
                                 "in 0..255");
        }
      }
    }
  }
  if (!(drop_probability >= 0.0 && drop_probability <= 1.0)) {
    return InvalidArgument("synthetic rig: drop_probability must be in 0..1");
  }
  if (!(occlusion_probability >= 0.0 && occlusion_probability <= 1.0)) {
    return InvalidArgument("synthetic rig: occlusion_probability must be in 0..1");
  }
  if (plane) {
    MIMIC_RETURN_IF_ERROR(plane->Validate());
    if (!plane_pose) return InvalidArgument("synthetic rig: a plane needs plane_pose");
  } else if (plane_pose) {
    return InvalidArgument("synthetic rig: plane_pose given without a plane");
  }
  return Status::Ok();
}

struct SyntheticCameraRig::Impl {
  SyntheticRigOptions options;
  std::vector<CameraInfo> infos;
  std::vector<CameraRenderer> renderers;
  NoiseField noise;
  int64_t max_offset_ns = 0;
  int64_t next_number = 0;
  int64_t start_ns = 0;
  bool started = false;
  std::vector<Eigen::Vector3d> scene_markers;
  int64_t scene_time_ns = 0;
  bool scene_valid = false;
  std::vector<int64_t> exposures;  // scratch for the set's median
  SyntheticSetTruth truth;
  CameraSourceHealth health;

  Impl(SyntheticRigOptions rig_options, size_t max_pixels)
      : options(std::move(rig_options)), noise(max_pixels + kNoiseOffsets, options.image, options.seed) {}

  int64_t OffsetNs(size_t camera) const {
    return options.exposure_offset_ns.empty() ? 0 : options.exposure_offset_ns[camera];
  }
  int64_t SetTimeNs(int64_t number) const {
    return start_ns + int64_t(std::llround(double(number) * 1e9 / options.frames_per_second));
  }

  const std::vector<Eigen::Vector3d>& MarkersAt(int64_t time_ns) {
    if (!scene_valid || scene_time_ns != time_ns) {
      scene_markers.clear();
      if (options.markers) options.markers(time_ns, &scene_markers);
      scene_time_ns = time_ns;
      scene_valid = true;
    }
    return scene_markers;
  }

  void RenderCamera(size_t camera, int64_t number, int64_t exposure_ns, CameraImage* image) {
    CameraRenderer& renderer = renderers[camera];
    SyntheticSetTruth::Camera& truth_camera = truth.cameras[camera];
    std::mt19937_64 rng = StreamFor(options.seed, number, int(camera));
    const bool dropped = Uniform(rng) < options.drop_probability;
    truth_camera.exposure_ns = exposure_ns;
    truth_camera.dropped = dropped;

    const std::vector<Eigen::Vector3d>& markers = MarkersAt(exposure_ns);
    truth_camera.markers.resize(markers.size());
    for (size_t m = 0; m < markers.size(); ++m) {
      SyntheticMarkerTruth& marker = truth_camera.markers[m];
      renderer.Project(markers[m], &marker);
      marker.occluded = options.occlusion_probability > 0.0 && Uniform(rng) < options.occlusion_probability;
      marker.drawn = marker.in_view && !marker.occluded && !dropped;
    }
    truth_camera.plane_drawn = false;
    const bool plane_in_scene =
        options.plane && options.plane_pose(exposure_ns, &truth_camera.world_from_plane);

    image->width = renderer.width();
    image->height = renderer.height();
    image->stride = renderer.width();
    image->sequence = number;
    image->exposure_ns = exposure_ns;
    image->valid = !dropped;
    CameraSourceHealth::Camera& health_camera = health.cameras[camera];
    if (dropped) {
      ++health_camera.dropped;
      return;
    }
    ++health_camera.frames;
    image->pixels.resize(renderer.pixel_count());
    uint8_t* pixels = image->pixels.data();
    const size_t offset = noise.noise.empty() ? 0 : size_t(rng() % (kNoiseOffsets + 1));
    renderer.FillBackground(noise.noise.empty() ? nullptr : &noise.noisy_background[offset], pixels);
    if (plane_in_scene) {
      truth_camera.plane_drawn = renderer.DrawPlane(*options.plane,
                                                    truth_camera.world_from_plane,
                                                    noise.noise.empty() ? nullptr : &noise.noise[offset],
                                                    pixels);
    }
    renderer.DrawReflections(pixels);
    const double amplitude = options.image.marker_peak_dn - options.image.background_dn;
    for (const SyntheticMarkerTruth& marker : truth_camera.markers) {
      if (marker.drawn) renderer.DrawDisc(marker.pixel, marker.radius_px, amplitude, pixels);
    }
  }
};

SyntheticCameraRig::SyntheticCameraRig(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SyntheticCameraRig::~SyntheticCameraRig() = default;

Result<std::unique_ptr<SyntheticCameraRig>> SyntheticCameraRig::Create(SyntheticRigOptions options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  size_t max_pixels = 0;
  for (const calib::CameraModel& camera : options.cameras) {
    max_pixels = std::max(max_pixels, size_t(camera.intrinsics.width) * size_t(camera.intrinsics.height));
  }
  auto impl = std::make_unique<Impl>(std::move(options), max_pixels);
  const SyntheticRigOptions& o = impl->options;
  static const std::vector<StaticReflection> kNoReflections;
  impl->renderers.reserve(o.cameras.size());
  for (size_t c = 0; c < o.cameras.size(); ++c) {
    const calib::CameraModel& camera = o.cameras[c];
    impl->renderers.emplace_back(camera, o.image, o.reflections.empty() ? kNoReflections : o.reflections[c]);
    CameraInfo info;
    info.id = camera.id;
    info.label = "synthetic " + std::to_string(camera.intrinsics.width) + "x" +
                 std::to_string(camera.intrinsics.height);
    info.width = camera.intrinsics.width;
    info.height = camera.intrinsics.height;
    info.frames_per_second = o.frames_per_second;
    info.pixel_format = "synthetic";
    impl->infos.push_back(std::move(info));
    impl->max_offset_ns = c == 0 ? impl->OffsetNs(c) : std::max(impl->max_offset_ns, impl->OffsetNs(c));
  }
  impl->start_ns = o.start_ns;
  impl->truth.cameras.resize(o.cameras.size());
  impl->health.cameras.resize(o.cameras.size());
  for (CameraSourceHealth::Camera& camera : impl->health.cameras) camera.streaming = true;
  return std::unique_ptr<SyntheticCameraRig>(new SyntheticCameraRig(std::move(impl)));
}

const std::vector<CameraInfo>& SyntheticCameraRig::cameras() const { return impl_->infos; }
CameraSourceHealth SyntheticCameraRig::Health() const { return impl_->health; }
const SyntheticSetTruth& SyntheticCameraRig::truth() const { return impl_->truth; }

Result<bool> SyntheticCameraRig::Next(CameraFrameSet* out, int timeout_ms) {
  Impl& impl = *impl_;
  if (impl.options.sets > 0 && impl.next_number >= impl.options.sets) return false;
  const int64_t number = impl.next_number;
  if (impl.options.real_time) {
    const int64_t now = SteadyNowNs();
    if (!impl.started) {
      // Set 0's last exposure happens now.
      impl.start_ns = now - impl.max_offset_ns;
      impl.started = true;
    }
    const int64_t due = impl.SetTimeNs(number) + impl.max_offset_ns;
    if (due > now) {
      const int64_t timeout_ns = std::max(timeout_ms, 0) * int64_t{1'000'000};
      if (due - now > timeout_ns) {
        std::this_thread::sleep_for(std::chrono::nanoseconds(timeout_ns));
        return false;
      }
      std::this_thread::sleep_for(std::chrono::nanoseconds(due - now));
    }
  }
  ++impl.next_number;
  const int64_t set_ns = impl.SetTimeNs(number);
  const size_t cameras = impl.renderers.size();
  out->number = number;
  out->images.resize(cameras);
  impl.truth.number = number;
  impl.exposures.clear();
  for (size_t c = 0; c < cameras; ++c) {
    impl.RenderCamera(c, number, set_ns + impl.OffsetNs(c), &out->images[c]);
    if (out->images[c].valid) impl.exposures.push_back(out->images[c].exposure_ns);
  }
  // The median of the delivered exposures (the middle two averaged); the set's instant if none.
  out->exposure_ns = set_ns;
  if (!impl.exposures.empty()) {
    std::sort(impl.exposures.begin(), impl.exposures.end());
    const size_t half = impl.exposures.size() / 2;
    out->exposure_ns = impl.exposures.size() % 2
                           ? impl.exposures[half]
                           : impl.exposures[half - 1] + (impl.exposures[half] - impl.exposures[half - 1]) / 2;
  }
  ++impl.health.sets;
  if (impl.exposures.size() < cameras) ++impl.health.incomplete_sets;
  return true;
}

Status CameraRingOptions::Validate() const {
  if (!(radius_mm > 0.0) || !Finite(radius_mm)) return InvalidArgument("camera ring: radius_mm must be > 0");
  if (!Finite(height_mm) || !Finite(height_step_mm)) {
    return InvalidArgument("camera ring: height_mm and height_step_mm must be finite");
  }
  if (!(horizontal_fov_deg > 1.0 && horizontal_fov_deg < 170.0)) {
    return InvalidArgument("camera ring: horizontal_fov_deg must be in (1, 170)");
  }
  return Status::Ok();
}

Result<std::vector<calib::CameraModel>> StandardCameraRing(int cameras,
                                                           int width,
                                                           int height,
                                                           const CameraRingOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  if (cameras < 1 || cameras > 64) return InvalidArgument("camera ring: cameras must be in 1..64");
  if (width < 16 || height < 16 || width > kMaxImageSide || height > kMaxImageSide) {
    return InvalidArgument("camera ring: image size " + std::to_string(width) + "x" + std::to_string(height) +
                           " outside 16.." + std::to_string(kMaxImageSide));
  }
  std::vector<calib::CameraModel> ring;
  const double focal = 0.5 * width / std::tan(0.5 * options.horizontal_fov_deg * std::numbers::pi / 180.0);
  for (int i = 0; i < cameras; ++i) {
    const double azimuth = 2.0 * std::numbers::pi * i / cameras;
    const double z = options.height_mm + (i % 2 ? 0.5 : -0.5) * options.height_step_mm;
    const Eigen::Vector3d centre(
        options.radius_mm * std::cos(azimuth), options.radius_mm * std::sin(azimuth), z);
    calib::CameraIntrinsics k;
    k.width = width;
    k.height = height;
    // Distinct, mild lenses, as cameras of one model differ from unit to unit.
    k.fx = focal * (1.0 + 0.004 * ((i % 3) - 1));
    k.fy = k.fx * (1.0 + 0.0005 * ((i % 2) ? 1 : -1));
    k.cx = 0.5 * (width - 1) + 0.004 * width * ((i % 5) - 2);
    k.cy = 0.5 * (height - 1) - 0.004 * height * ((i % 3) - 1);
    k.distortion = {-0.12 - 0.02 * (i % 4),
                    0.02 + 0.01 * (i % 3),
                    2e-4 * ((i % 2) ? 1 : -1),
                    -1.5e-4 + 1e-4 * (i % 3),
                    0.0};
    ring.push_back(calib::LookAt("synthetic-" + std::to_string(i), centre, Eigen::Vector3d::Zero(), k));
  }
  return ring;
}

Result<CameraImage> RenderPlaneStill(const calib::CameraModel& camera,
                                     const PlaneTexture& plane,
                                     const Eigen::Isometry3d& world_from_plane,
                                     const SyntheticImageOptions& image,
                                     uint64_t seed) {
  MIMIC_RETURN_IF_ERROR(ValidateCamera(camera));
  MIMIC_RETURN_IF_ERROR(plane.Validate());
  MIMIC_RETURN_IF_ERROR(image.Validate());
  CameraRenderer renderer(camera, image, {});
  const NoiseField noise(renderer.pixel_count(), image, seed);
  CameraImage out;
  out.width = renderer.width();
  out.height = renderer.height();
  out.stride = renderer.width();
  out.valid = true;
  out.pixels.resize(renderer.pixel_count());
  renderer.FillBackground(noise.noise.empty() ? nullptr : noise.noisy_background.data(), out.pixels.data());
  renderer.DrawPlane(
      plane, world_from_plane, noise.noise.empty() ? nullptr : noise.noise.data(), out.pixels.data());
  return out;
}

}  // namespace mimic::capture
