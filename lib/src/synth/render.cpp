// Ground-truth renderer: exact area sampling of disks and of projected circle grids, then
// blur, noise and quantisation.
#include <circlecal/synth.hpp>

#include "geometry/coverage.hpp"
#include "synth/render_internal.hpp"

#include <opencv2/core.hpp>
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

namespace {

void finish_image(GrayImage* image, double blur_sigma_px, const NoiseOptions& noise, double contrast,
                  SampleDepth depth) {
  gaussian_blur(image, blur_sigma_px);
  add_gaussian_noise(image, noise_sigma(noise.snr_db, contrast), noise.seed);
  quantize(image, depth);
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

double min_inside_distance(const std::vector<Eigen::Vector2d>& polygon, int width, int height) {
  double d = std::numeric_limits<double>::infinity();
  for (const auto& p : polygon) {
    d = std::min({d, p.x() + 0.5, (width - 0.5) - p.x(), p.y() + 0.5, (height - 0.5) - p.y()});
  }
  return d;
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

  view.image = GrayImage(W, H);
  for (std::size_t i = 0; i < npix; ++i) view.image.pixels[i] = static_cast<float>(acc[i]);
  finish_image(&view.image, options.blur_sigma_px, options.noise, std::abs(k_dot), options.depth);
  return view;
}

}  // namespace circlecal
