// Ground-truth renderer: exact area sampling of disks and of projected circle grids, then
// photometric stress (uneven light, print texture, defocus, gain, gamma, JPEG; synth.hpp),
// blur, noise and quantisation.
#include <circlecal/synth.hpp>

#include <circlecal/projection_diff.hpp>

#include "geometry/coverage.hpp"
#include "io/codecs.hpp"
#include "synth/render_internal.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>  // constants; the codecs themselves: io/codecs.hpp
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace circlecal {

// ---------------------------------------------------------------------------------------
// Noise, quantisation, blur.

double noise_sigma(double snr_db, double contrast) {
  if (std::isinf(snr_db) && snr_db > 0.0) return 0.0;
  return std::abs(contrast) / std::pow(10.0, snr_db / 20.0);
}

void add_gaussian_noise(GrayImage* image, double sigma, std::uint64_t seed) {
  if (image == nullptr || !(sigma > 0.0) || !std::isfinite(sigma)) return;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, sigma);
  for (float& v : image->pixels) v = static_cast<float>(static_cast<double>(v) + normal(rng));
}

void quantize(GrayImage* image, SampleDepth depth) {
  if (image == nullptr) return;
  switch (depth) {
    case SampleDepth::float32: return;
    case SampleDepth::u8:
      for (float& v : image->pixels) v = std::clamp(std::round(v), 0.0f, 255.0f);
      return;
    case SampleDepth::u16:
      for (float& v : image->pixels) {
        const double q = std::round(static_cast<double>(v) * 257.0) / 257.0;
        v = static_cast<float>(std::clamp(q, 0.0, 255.0));
      }
      return;
  }
}

void gaussian_blur(GrayImage* image, double sigma_px) {
  if (image == nullptr || image->empty() || !(sigma_px > 0.0) || !std::isfinite(sigma_px)) return;
  const int radius = static_cast<int>(std::ceil(4.0 * sigma_px));
  const int ksize = 2 * radius + 1;
  cv::Mat src(image->height, image->width, CV_32F, image->pixels.data());
  cv::Mat dst;
  cv::GaussianBlur(src, dst, cv::Size(ksize, ksize), sigma_px, sigma_px, cv::BORDER_REPLICATE);
  dst.copyTo(src);  // src wraps the image buffer
}

bool PhotometricOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  if (!(in(vignetting, 0.0, 1.0) && vignetting < 1.0))
    return fail("vignetting must be in [0, 1) (the darkening at the image corner), got " + std::to_string(vignetting));
  if (!in(gradient, 0.0, 1.0)) return fail("gradient must be in [0, 1] per dot diameter, got " + std::to_string(gradient));
  if (!std::isfinite(gradient_angle_deg)) return fail("gradient angle must be finite");
  if (!in(gamma, 0.1, 10.0)) return fail("gamma must be in [0.1, 10], got " + std::to_string(gamma));
  if (!(in(gain, 0.0, 100.0) && gain > 0.0)) return fail("gain must be in (0, 100], got " + std::to_string(gain));
  if (!in(print_texture, 0.0, 0.3))
    return fail("print texture amplitude must be in [0, 0.3], got " + std::to_string(print_texture));
  if (!in(defocus_radius_px, 0.0, 50.0))
    return fail("defocus radius must be in [0, 50] px, got " + std::to_string(defocus_radius_px));
  if (jpeg_quality != 0 && (jpeg_quality < 1 || jpeg_quality > 100))
    return fail("JPEG quality must be 1..100 (0: no JPEG), got " + std::to_string(jpeg_quality));
  return true;
}

bool PhotometricOptions::any() const {
  return vignetting != 0.0 || gradient != 0.0 || gamma != 1.0 || gain != 1.0 || print_texture != 0.0 ||
         defocus_radius_px != 0.0 || jpeg_quality != 0;
}

void defocus_blur(GrayImage* image, double radius_px) {
  if (image == nullptr || image->empty() || !(radius_px > 0.0) || !std::isfinite(radius_px)) return;
  int size = 0;
  const std::vector<double> k = synth_detail::pillbox_kernel(radius_px, &size);
  cv::Mat kernel(size, size, CV_64F);
  for (int i = 0; i < size * size; ++i) kernel.at<double>(i / size, i % size) = k[static_cast<std::size_t>(i)];
  cv::Mat src(image->height, image->width, CV_32F, image->pixels.data());
  cv::Mat dst;
  cv::filter2D(src, dst, CV_32F, kernel, cv::Point(-1, -1), 0.0, cv::BORDER_REPLICATE);
  dst.copyTo(src);
}

namespace synth_detail {

std::vector<double> pillbox_kernel(double radius_px, int* size) {
  // Pixel x covers [x - 0.5, x + 0.5]: the disk reaches it when x - 0.5 < radius.
  const int h = std::max(0, static_cast<int>(std::ceil(radius_px - 0.5)));
  const int n = 2 * h + 1;
  *size = n;
  std::vector<double> k(static_cast<std::size_t>(n) * n, 0.0);
  const double area = 3.14159265358979323846 * radius_px * radius_px;  // exact: no renormalisation
  for (int y = -h; y <= h; ++y)
    for (int x = -h; x <= h; ++x)
      k[static_cast<std::size_t>(y + h) * n + (x + h)] =
          coverage::disk_pixel_coverage(Eigen::Vector2d::Zero(), radius_px, x, y) / area;
  return k;
}

void jpeg_roundtrip(GrayImage* image, int quality) {
  if (image == nullptr || image->empty()) return;
  cv::Mat u8(image->height, image->width, CV_8UC1);
  for (int y = 0; y < image->height; ++y)
    for (int x = 0; x < image->width; ++x) u8.at<uchar>(y, x) = cv::saturate_cast<uchar>(image->at(x, y));
  std::vector<uchar> bytes;
  io_detail::imencode(".jpg", u8, &bytes, {cv::IMWRITE_JPEG_QUALITY, std::clamp(quality, 1, 100)});
  const cv::Mat back = io_detail::imdecode(bytes, cv::IMREAD_GRAYSCALE);
  if (back.rows != image->height || back.cols != image->width) return;  // cannot happen for a valid encode
  for (int y = 0; y < image->height; ++y)
    for (int x = 0; x < image->width; ++x) image->at(x, y) = static_cast<float>(back.at<uchar>(y, x));
}

double folded_ramp(const std::vector<double>& centers, double fallback_gap, double u) {
  if (centers.empty()) return 0.0;
  const std::size_t n = centers.size();
  // Beyond the outer centres the lattice continues with the outer gap.
  auto virtual_ramp = [&](double c0, double gap, double sign0) {
    const double k = std::round((u - c0) / gap);
    const double sign = std::fmod(std::abs(k), 2.0) == 0.0 ? sign0 : -sign0;
    return sign * (u - (c0 + k * gap));
  };
  const double first_gap = n > 1 ? centers[1] - centers[0] : fallback_gap;
  const double last_gap = n > 1 ? centers[n - 1] - centers[n - 2] : fallback_gap;
  const double last_sign = (n - 1) % 2 == 0 ? 1.0 : -1.0;
  if (u <= centers[0]) return virtual_ramp(centers[0], first_gap, 1.0);
  if (u >= centers[n - 1]) return virtual_ramp(centers[n - 1], last_gap, last_sign);
  // centers[i] < u <= centers[i + 1]: the ramp of the nearer centre (the fold is midway).
  const std::size_t i =
      static_cast<std::size_t>(std::lower_bound(centers.begin(), centers.end(), u) - centers.begin()) - 1;
  const std::size_t c = u - centers[i] <= centers[i + 1] - u ? i : i + 1;
  return (c % 2 == 0 ? 1.0 : -1.0) * (u - centers[c]);
}

}  // namespace synth_detail

namespace {

void finish_image(GrayImage* image, double blur_sigma_px, const NoiseOptions& noise, double contrast,
                  SampleDepth depth, const PhotometricOptions& photometric = {}) {
  defocus_blur(image, photometric.defocus_radius_px);
  gaussian_blur(image, blur_sigma_px);
  add_gaussian_noise(image, noise_sigma(noise.snr_db, contrast), noise.seed);
  const double gain = photometric.gain;
  const double gamma = photometric.gamma;
  if (gain != 1.0 || gamma != 1.0) {
    for (float& v : image->pixels) {
      double x = std::clamp(static_cast<double>(v) * gain, 0.0, 255.0);  // the sensor saturates
      if (gamma != 1.0) x = 255.0 * std::pow(x / 255.0, gamma);
      v = static_cast<float>(x);
    }
  }
  quantize(image, depth);
  if (photometric.jpeg_quality > 0) synth_detail::jpeg_roundtrip(image, photometric.jpeg_quality);
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Single disk.

namespace synth_detail {

std::vector<double> disk_coverage_image(int width, int height, const Eigen::Vector2d& center, double radius) {
  std::vector<double> cov(static_cast<std::size_t>(std::max(width, 0)) * static_cast<std::size_t>(std::max(height, 0)),
                          0.0);
  if (width <= 0 || height <= 0 || !(radius > 0.0) || !center.allFinite()) return cov;
  const double r2 = radius * radius;
  const double cx = center.x(), cy = center.y();
  const int xa = static_cast<int>(std::max(0.0, std::ceil(cx - radius - 0.5)));
  const int xb = static_cast<int>(std::min(width - 1.0, std::floor(cx + radius + 0.5)));
  const int ya = static_cast<int>(std::max(0.0, std::ceil(cy - radius - 0.5)));
  const int yb = static_cast<int>(std::min(height - 1.0, std::floor(cy + radius + 0.5)));
  for (int y = ya; y <= yb; ++y) {
    const double dy = std::abs(y - cy);
    const double dy_far = dy + 0.5;
    const double dy_near = std::max(0.0, dy - 0.5);
    for (int x = xa; x <= xb; ++x) {
      const double dx = std::abs(x - cx);
      const double dx_far = dx + 0.5;
      const double dx_near = std::max(0.0, dx - 0.5);
      double c;
      if (dx_far * dx_far + dy_far * dy_far <= r2) {
        c = 1.0;  // all four corners inside: the disk is convex
      } else if (dx_near * dx_near + dy_near * dy_near >= r2) {
        c = 0.0;  // the pixel's nearest point is outside
      } else {
        c = coverage::disk_pixel_coverage(center, radius, x, y);
      }
      cov[static_cast<std::size_t>(y) * width + x] = c;
    }
  }
  return cov;
}

}  // namespace synth_detail

GrayImage render_disk(const DiskRenderOptions& options) {
  if (options.width <= 0 || options.height <= 0) return GrayImage();
  GrayImage image(options.width, options.height);
  const std::vector<double> cov =
      synth_detail::disk_coverage_image(options.width, options.height, options.center_px, options.radius_px);
  const double bg = options.background_grey;
  const double k = options.dot_grey - options.background_grey;
  for (std::size_t i = 0; i < cov.size(); ++i) image.pixels[i] = static_cast<float>(bg + k * cov[i]);
  finish_image(&image, options.blur_sigma_px, options.noise, std::abs(k), options.depth);
  return image;
}

// ---------------------------------------------------------------------------------------
// Projected outlines.

namespace synth_detail {

namespace {

constexpr int kMaxDepth = 8;
constexpr int kMaxSplit = 4096;
constexpr std::size_t kMaxVertices = 20'000'000;

struct ImageBox {
  double x0, x1, y0, y1;  // outer edges of the border pixels
};

// Adaptive sampling of a projected parametric curve q(t). Each chord is checked by the
// projected midpoint of its parameter interval; a chord whose midpoint deviates by d > tol
// is split into ceil(1.1 sqrt(d / tol)) equal parameter steps (the sagitta falls with the
// square of the step), each checked again.
template <class Curve>
class CurveSampler {
 public:
  CurveSampler(const Curve& curve, double tol, const ImageBox* skip_outside, std::vector<Eigen::Vector2d>* out,
               std::vector<double>* out_t = nullptr)
      : curve_(curve), tol_(tol), skip_(skip_outside), out_(out), out_t_(out_t) {}

  // Appends the vertices of [ta, tb) (qa included, qb not).
  bool segment(double ta, const Eigen::Vector2d& qa, double tb, const Eigen::Vector2d& qb, int depth = 0) {
    Eigen::Vector2d qm;
    if (!curve_(0.5 * (ta + tb), &qm)) return false;
    const double d = deviation(qa, qb, qm);
    if (d <= tol_ || depth >= kMaxDepth || out_->size() >= kMaxVertices || outside(qa, qb, qm, d)) {
      out_->push_back(qa);
      if (out_t_) out_t_->push_back(ta);
      return true;
    }
    const int m = static_cast<int>(std::clamp(std::ceil(1.1 * std::sqrt(d / tol_)), 2.0, double(kMaxSplit)));
    double tp = ta;
    Eigen::Vector2d qp = qa;
    for (int k = 1; k <= m; ++k) {
      const double tk = k == m ? tb : ta + (tb - ta) * (static_cast<double>(k) / m);
      Eigen::Vector2d qk = qb;
      if (k < m && !curve_(tk, &qk)) return false;
      if (!segment(tp, qp, tk, qk, depth + 1)) return false;
      tp = tk;
      qp = qk;
    }
    return true;
  }

 private:
  static double deviation(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& m) {
    const Eigen::Vector2d ab = b - a;
    const Eigen::Vector2d am = m - a;
    const double len = ab.norm();
    if (len < 1e-300) return am.norm();
    return std::abs(ab.x() * am.y() - ab.y() * am.x()) / len;
  }

  // All three points beyond one image side by more than the chord's deviation: the chord
  // cannot change the coverage inside the image (left of it, only the end heights count).
  bool outside(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& m, double d) const {
    if (skip_ == nullptr) return false;
    const double g = d + 1.0;
    auto all = [&](auto pred) { return pred(a) && pred(b) && pred(m); };
    return all([&](const Eigen::Vector2d& p) { return p.x() < skip_->x0 - g; }) ||
           all([&](const Eigen::Vector2d& p) { return p.x() > skip_->x1 + g; }) ||
           all([&](const Eigen::Vector2d& p) { return p.y() < skip_->y0 - g; }) ||
           all([&](const Eigen::Vector2d& p) { return p.y() > skip_->y1 + g; });
  }

  const Curve& curve_;
  double tol_;
  const ImageBox* skip_;
  std::vector<Eigen::Vector2d>* out_;
  std::vector<double>* out_t_;
};

bool project_point(const CameraIntrinsics& camera, const Eigen::Vector3d& p_cam, Eigen::Vector2d* q) {
  if (!(p_cam.z() > kMinDepthM)) return false;
  const auto uv = project(camera, p_cam);
  if (!uv || !uv->allFinite()) return false;
  *q = *uv;
  return true;
}

double sanitize_tol(double tol) { return std::isfinite(tol) && tol > 1e-12 ? tol : 1e-12; }

}  // namespace

bool project_circle_outline(const CameraIntrinsics& camera, const Pose& cam_from_board,
                            const Eigen::Vector3d& center_board, double radius_m, double max_sagitta_px,
                            std::vector<Eigen::Vector2d>* polygon, std::vector<double>* angles) {
  polygon->clear();
  if (angles) angles->clear();
  if (!(radius_m > 0.0)) return false;
  const Eigen::Matrix3d R = rotation_matrix(cam_from_board.rotation_rad);
  const Eigen::Vector3d c = R * center_board + cam_from_board.translation_m;
  const Eigen::Vector3d a = radius_m * R.col(0);
  const Eigen::Vector3d b = radius_m * R.col(1);
  // Nearest point of the circle to the camera plane.
  if (!(c.z() - std::hypot(a.z(), b.z()) > kMinDepthM)) return false;
  auto curve = [&](double t, Eigen::Vector2d* q) {
    return project_point(camera, c + std::cos(t) * a + std::sin(t) * b, q);
  };
  CurveSampler<decltype(curve)> sampler(curve, sanitize_tol(max_sagitta_px), nullptr, polygon, angles);
  constexpr int kCoarse = 32;
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  const double step = kTwoPi / kCoarse;
  Eigen::Vector2d first, prev;
  if (!curve(0.0, &first)) return false;
  prev = first;
  for (int k = 1; k <= kCoarse; ++k) {
    Eigen::Vector2d qk = first;
    if (k < kCoarse && !curve(k * step, &qk)) return false;
    if (!sampler.segment((k - 1) * step, prev, k * step, qk)) return false;
    prev = qk;
  }
  return true;
}

bool project_rectangle_outline(const CameraIntrinsics& camera, const Pose& cam_from_board, double x0, double x1,
                               double y0, double y1, double max_sagitta_px, std::vector<Eigen::Vector2d>* polygon) {
  polygon->clear();
  const Eigen::Matrix3d R = rotation_matrix(cam_from_board.rotation_rad);
  const Eigen::Vector3d corners[4] = {R * Eigen::Vector3d(x0, y0, 0.0) + cam_from_board.translation_m,
                                      R * Eigen::Vector3d(x1, y0, 0.0) + cam_from_board.translation_m,
                                      R * Eigen::Vector3d(x1, y1, 0.0) + cam_from_board.translation_m,
                                      R * Eigen::Vector3d(x0, y1, 0.0) + cam_from_board.translation_m};
  for (const auto& p : corners)
    if (!(p.z() > kMinDepthM)) return false;  // the rectangle is convex: corners bound its depth
  const ImageBox box{-0.5, camera.width - 0.5, -0.5, camera.height - 0.5};
  constexpr int kCoarse = 16;
  for (int e = 0; e < 4; ++e) {
    const Eigen::Vector3d& p = corners[e];
    const Eigen::Vector3d& q = corners[(e + 1) % 4];
    auto curve = [&](double t, Eigen::Vector2d* out) { return project_point(camera, p + t * (q - p), out); };
    CurveSampler<decltype(curve)> sampler(curve, sanitize_tol(max_sagitta_px), &box, polygon);
    Eigen::Vector2d prev, qk;
    if (!curve(0.0, &prev)) return false;
    for (int k = 1; k <= kCoarse; ++k) {
      const double t = static_cast<double>(k) / kCoarse;
      if (!curve(t, &qk)) return false;
      if (!sampler.segment(static_cast<double>(k - 1) / kCoarse, prev, t, qk)) return false;
      prev = qk;
    }
  }
  return true;
}

bool board_coordinates(const CameraIntrinsics& camera, const Pose& cam_from_board, int step_px,
                       std::vector<Eigen::Vector2d>* board_xy, std::vector<unsigned char>* valid) {
  const int W = camera.width, H = camera.height;
  const std::size_t npix = static_cast<std::size_t>(W) * static_cast<std::size_t>(H);
  board_xy->assign(npix, Eigen::Vector2d::Zero());
  valid->assign(npix, 0);
  if (W <= 0 || H <= 0 || step_px < 1) return false;
  const Eigen::Matrix3d R = rotation_matrix(cam_from_board.rotation_rad);
  const Eigen::Vector3d& t = cam_from_board.translation_m;
  const Eigen::Vector3d normal = R.col(2);
  // Exact at the nodes (multiples of step_px, plus the last row and column), bilinear between.
  const int nx = (W - 1 + step_px - 1) / step_px + 1;
  const int ny = (H - 1 + step_px - 1) / step_px + 1;
  auto node_x = [&](int i) { return std::min(i * step_px, W - 1); };
  auto node_y = [&](int j) { return std::min(j * step_px, H - 1); };
  std::vector<Eigen::Vector2d> node(static_cast<std::size_t>(nx) * ny);
  std::vector<unsigned char> node_ok(node.size(), 0);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const auto ray = unproject(camera, Eigen::Vector2d(node_x(i), node_y(j)));
      if (!ray) continue;
      const double den = normal.dot(*ray);
      if (std::abs(den) < 1e-12) continue;
      const double lambda = normal.dot(t) / den;
      if (!(lambda > 0.0)) continue;  // the plane is behind the camera along this ray
      const Eigen::Vector3d p = R.transpose() * (lambda * *ray - t);
      node[static_cast<std::size_t>(j) * nx + i] = p.head<2>();
      node_ok[static_cast<std::size_t>(j) * nx + i] = 1;
    }
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      const std::size_t a = static_cast<std::size_t>(j) * nx + i;
      if (!(node_ok[a] && node_ok[a + 1] && node_ok[a + nx] && node_ok[a + nx + 1])) continue;
      const int x0 = node_x(i), x1 = node_x(i + 1), y0 = node_y(j), y1 = node_y(j + 1);
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          const double fx = x1 > x0 ? static_cast<double>(x - x0) / (x1 - x0) : 0.0;
          const double fy = y1 > y0 ? static_cast<double>(y - y0) / (y1 - y0) : 0.0;
          const std::size_t k = static_cast<std::size_t>(y) * W + x;
          (*board_xy)[k] = (1 - fy) * ((1 - fx) * node[a] + fx * node[a + 1]) +
                           fy * ((1 - fx) * node[a + nx] + fx * node[a + nx + 1]);
          (*valid)[k] = 1;
        }
    }
  return true;
}

TextureField::TextureField(double radius_m, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  for (int i = 0; i < kWaves; ++i) {
    const double wavelength = radius_m * (1.0 + 3.0 * unit(rng));
    const double dir = kTwoPi * unit(rng);
    waves_[i] = {kTwoPi / wavelength * std::cos(dir), kTwoPi / wavelength * std::sin(dir), kTwoPi * unit(rng)};
  }
}

double TextureField::operator()(const Eigen::Vector2d& board_xy) const {
  double sum = 0.0;
  for (const Wave& w : waves_) sum += std::cos(w.kx * board_xy.x() + w.ky * board_xy.y() + w.phase);
  return std::sqrt(2.0 / kWaves) * sum;  // each wave has variance 1/2
}

double min_inside_distance(const std::vector<Eigen::Vector2d>& polygon, int width, int height) {
  double d = std::numeric_limits<double>::infinity();
  for (const auto& p : polygon) {
    d = std::min({d, p.x() + 0.5, (width - 0.5) - p.x(), p.y() + 0.5, (height - 0.5) - p.y()});
  }
  return d;
}

}  // namespace synth_detail

// ---------------------------------------------------------------------------------------
// Uneven light and print texture (PhotometricOptions, step 1).

namespace synth_detail {

std::vector<double> gradient_centers(const GridSpec& grid, double angle_deg) {
  const double a = angle_deg * 3.14159265358979323846 / 180.0;
  std::vector<double> u;
  for (const Eigen::Vector3d& c : grid_object_points(grid)) u.push_back(c.x() * std::cos(a) + c.y() * std::sin(a));
  std::sort(u.begin(), u.end());
  std::vector<double> distinct;
  const double tol = 1e-9 * grid.spacing_m;
  for (double v : u)
    if (distinct.empty() || v - distinct.back() > tol) distinct.push_back(v);
  return distinct;
}

void illuminate(const CameraIntrinsics& camera, const Pose& cam_from_board, const GridSpec& grid,
                const PhotometricOptions& photo, double background_grey, const std::vector<double>& board_coverage,
                std::vector<double>* irradiance) {
  const int W = camera.width, H = camera.height;
  std::vector<Eigen::Vector2d> board_xy;
  std::vector<unsigned char> on_plane;
  const bool need_board = photo.gradient > 0.0 || photo.print_texture > 0.0;
  if (need_board) board_coordinates(camera, cam_from_board, 4, &board_xy, &on_plane);
  const std::vector<double> centers = gradient_centers(grid, photo.gradient_angle_deg);
  const double a = photo.gradient_angle_deg * 3.14159265358979323846 / 180.0;
  const double ca = std::cos(a), sa = std::sin(a);
  const double slope = photo.gradient / (2.0 * grid.radius_m);  // relative light per board metre
  const TextureField texture(grid.radius_m, photo.texture_seed);
  const double cx = 0.5 * (W - 1), cy = 0.5 * (H - 1);
  const double corner2 = cx * cx + cy * cy;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const std::size_t k = static_cast<std::size_t>(y) * W + x;
      double& e = (*irradiance)[k];
      if (photo.print_texture > 0.0 && on_plane[k]) {
        // Only the board's share of the pixel (dots included) is printed paper.
        const double outside = background_grey * (1.0 - board_coverage[k]);
        e = outside + (e - outside) * std::max(0.0, 1.0 + photo.print_texture * texture(board_xy[k]));
      }
      double light = 1.0;
      if (photo.vignetting > 0.0) {
        const double r2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / (corner2 > 0.0 ? corner2 : 1.0);
        light *= 1.0 - photo.vignetting * r2;
      }
      if (photo.gradient > 0.0 && on_plane[k]) {
        const double u = board_xy[k].x() * ca + board_xy[k].y() * sa;
        light *= photo.gradient_folded
                     ? std::max(0.0, 1.0 + slope * folded_ramp(centers, grid.spacing_m, u))
                     : std::max(0.05, 1.0 + slope * (u - 0.5 * (centers.front() + centers.back())));
      }
      e *= light;
    }
}

}  // namespace synth_detail

// ---------------------------------------------------------------------------------------
// Whole grid view.

RenderedView render_grid_view(const CameraIntrinsics& camera, const Pose& cam_from_board, const GridSpec& grid,
                              const ViewRenderOptions& options) {
  using synth_detail::project_circle_outline;
  const int W = camera.width;
  const int H = camera.height;
  if (W <= 0 || H <= 0 || static_cast<int>(camera.params.size()) != num_params(camera.model)) return {};
  if (!options.photometric.IsValid(nullptr)) return {};
  const std::vector<Eigen::Vector3d> centers = grid_object_points(grid);
  if (centers.empty() || !(grid.radius_m > 0.0)) return {};

  const double margin = options.board_margin_m < 0.0 ? 1.5 * grid.spacing_m : options.board_margin_m;
  double bx0 = centers[0].x(), bx1 = bx0, by0 = centers[0].y(), by1 = by0;
  for (const auto& c : centers) {
    bx0 = std::min(bx0, c.x());
    bx1 = std::max(bx1, c.x());
    by0 = std::min(by0, c.y());
    by1 = std::max(by1, c.y());
  }
  const double tol = options.max_sagitta_px;

  std::vector<Eigen::Vector2d> board;
  if (!synth_detail::project_rectangle_outline(camera, cam_from_board, bx0 - margin, bx1 + margin, by0 - margin,
                                               by1 + margin, tol, &board))
    return {};
  std::vector<std::vector<Eigen::Vector2d>> outlines(centers.size());
  for (std::size_t i = 0; i < centers.size(); ++i) {
    if (!project_circle_outline(camera, cam_from_board, centers[i], grid.radius_m, tol, &outlines[i])) return {};
  }

  RenderedView view;
  view.dots.resize(centers.size());
  const std::size_t npix = static_cast<std::size_t>(W) * static_cast<std::size_t>(H);
  std::vector<double> acc(npix, 0.0);
  coverage::accumulate_polygon_coverage(board, 0, 0, W, H, &acc);
  const PhotometricOptions& photo = options.photometric;
  std::vector<double> board_coverage;
  if (photo.print_texture > 0.0) board_coverage = acc;
  const double bg = options.background_grey;
  const double k_board = options.board_grey - options.background_grey;
  const double k_dot = options.dot_grey - options.board_grey;
  for (double& v : acc) v = bg + k_board * v;

  std::vector<double> local;
  for (std::size_t i = 0; i < centers.size(); ++i) {
    const auto& poly = outlines[i];
    RenderedDot& dot = view.dots[i];
    const auto center = project(camera, transform(cam_from_board, centers[i]));
    if (center) dot.projected_center_px = *center;
    dot.region_centroid_px = coverage::polygon_centroid(poly);
    dot.in_frame = synth_detail::min_inside_distance(poly, W, H) >= 2.0;

    double minx = poly[0].x(), maxx = minx, miny = poly[0].y(), maxy = miny;
    for (const auto& p : poly) {
      minx = std::min(minx, p.x());
      maxx = std::max(maxx, p.x());
      miny = std::min(miny, p.y());
      maxy = std::max(maxy, p.y());
    }
    const int x0 = static_cast<int>(std::max(0.0, std::floor(minx + 0.5)));
    const int x1 = static_cast<int>(std::min(W - 1.0, std::floor(maxx + 0.5)));
    const int y0 = static_cast<int>(std::max(0.0, std::floor(miny + 0.5)));
    const int y1 = static_cast<int>(std::min(H - 1.0, std::floor(maxy + 0.5)));
    if (x1 < x0 || y1 < y0) continue;
    const int w = x1 - x0 + 1;
    const int h = y1 - y0 + 1;
    local.assign(static_cast<std::size_t>(w) * h, 0.0);
    coverage::accumulate_polygon_coverage(poly, x0, y0, w, h, &local);
    for (int y = 0; y < h; ++y) {
      double* row = acc.data() + static_cast<std::size_t>(y0 + y) * W + x0;
      const double* c = local.data() + static_cast<std::size_t>(y) * w;
      for (int x = 0; x < w; ++x) row[x] += k_dot * c[x];
    }
  }

  if (photo.vignetting > 0.0 || photo.gradient > 0.0 || photo.print_texture > 0.0)
    synth_detail::illuminate(camera, cam_from_board, grid, photo, bg, board_coverage, &acc);

  view.image = GrayImage(W, H);
  for (std::size_t i = 0; i < npix; ++i) view.image.pixels[i] = static_cast<float>(acc[i]);
  finish_image(&view.image, options.blur_sigma_px, options.noise, std::abs(k_dot), options.depth, photo);
  return view;
}

}  // namespace circlecal
