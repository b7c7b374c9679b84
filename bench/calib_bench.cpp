// Calibration speed: our calibrate() (covariance on and off) against cv::calibrateCamera on
// the same points in the same run.
//
//   calib_bench [--reps N] [--views N] [--threads-note]
//
// 20 views x 100 points (symmetric 10x10), opencv5, true projections + N(0, 0.05^2) px.
// OpenCV gets the same (float-rounded) points as we do and the same model (flags 0:
// k1 k2 p1 p2 k3), and ours the same problem (bias model off: the points are projected
// centres). A last row times ours with the bias model, for the record (bench/bias_bench
// compares the two on rendered images).
//
// --speed: 200 views x 100 points (the same grid and camera), one repetition by default.
// Targets: ours with the bias model and sigma <= 3 s; ours without sigma <= 1x
// cv::calibrateCamera without standard deviations (both the plain problem, and the bias
// model's row for the record). It prints the figures that must not change with a speed-up
// (fx, sigma of fx and k1, the projection uncertainty) for a before/after comparison.
#include <circlecal/calibrate.hpp>
#include <circlecal/synth.hpp>

#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <string>
#include <vector>

namespace {

using namespace circlecal;
using Clock = std::chrono::steady_clock;

double seconds(const std::function<void()>& f) {
  const auto t0 = Clock::now();
  f();
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Data {
  GridSpec grid;
  CameraIntrinsics truth;
  std::vector<ViewObservation> views;  // float-rounded, as OpenCV sees them
  std::vector<std::vector<cv::Point3f>> cv_object;
  std::vector<std::vector<cv::Point2f>> cv_image;
};

Data make_data(int num_views) {
  Data d;
  d.grid = {GridKind::symmetric, 10, 10, 0.03, 0.008};
  d.truth.model = CameraModel::opencv5;
  d.truth.width = 1280;
  d.truth.height = 960;
  d.truth.params = {910.0, 905.0, 645.0, 478.0, -0.2, 0.08, 0.001, -0.0005, -0.01};
  PoseSamplingOptions po;
  po.count = num_views;
  po.seed = 1;
  const auto poses = sample_board_poses(d.truth, d.grid, po);
  const auto object = grid_object_points(d.grid);
  std::vector<cv::Point3f> o;
  for (const auto& p : object) o.emplace_back(p.x(), p.y(), p.z());
  std::mt19937_64 rng(2);
  std::normal_distribution<double> noise(0.0, 0.05);
  for (const Pose& pose : poses) {
    ViewObservation v;
    std::vector<cv::Point2f> img;
    for (const auto& p : object) {
      const double nx = noise(rng);
      const double ny = noise(rng);
      const Eigen::Vector2d uv = *project(d.truth, transform(pose, p)) + Eigen::Vector2d(nx, ny);
      img.emplace_back(static_cast<float>(uv.x()), static_cast<float>(uv.y()));
      v.points_px.emplace_back(img.back().x, img.back().y);
    }
    d.views.push_back(v);
    d.cv_object.push_back(o);
    d.cv_image.push_back(img);
  }
  return d;
}

}  // namespace

std::string fmt9(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

// Issue 13's speed target: every row on the same points in the same run.
int speed(const Data& d, int reps) {
  const cv::Size size(d.truth.width, d.truth.height);
  struct Variant {
    const char* label;
    BiasCorrection bias;
    bool covariance;
    std::vector<double> t;
    CalibrationResult r;
  };
  std::vector<Variant> ours = {{"ours, bias model, sigma", BiasCorrection::model, true, {}, {}},
                               {"ours, bias model, no sigma", BiasCorrection::model, false, {}, {}},
                               {"ours, plain, sigma", BiasCorrection::none, true, {}, {}},
                               {"ours, plain, no sigma", BiasCorrection::none, false, {}, {}}};
  std::vector<double> t_cv;
  double cv_rms = 0.0;
  cv::Mat k, dist;
  for (int rep = 0; rep < reps; ++rep) {
    for (Variant& v : ours) {
      CalibrationOptions o;
      o.bias = v.bias;
      o.compute_covariance = v.covariance;
      v.t.push_back(seconds([&] { v.r = calibrate(d.views, d.grid, size.width, size.height, o); }));
    }
    t_cv.push_back(seconds([&] {
      std::vector<cv::Mat> rv, tv;
      cv_rms = cv::calibrateCamera(d.cv_object, d.cv_image, size, k, dist, rv, tv, 0);
    }));
  }
  const double m_cv = median(t_cv);
  std::printf("calib_bench --speed: %zu views x %d points, opencv5, noise 0.05 px, %d repetition(s) (medians), one "
              "thread\n\n",
              d.views.size(), d.grid.num_points(), reps);
  std::printf("| solver | time (s) | ratio to cv::calibrateCamera | RMS (px) | fx | sigma fx | sigma k1 | projection "
              "sigma RMS (px) |\n|---|---|---|---|---|---|---|---|\n");
  for (const Variant& v : ours) {
    const bool s = !v.r.param_stddev.empty();
    std::printf("| %s | %.3f | %.3f | %.9f | %.9f | %s | %s | %s |\n", v.label, median(v.t), median(v.t) / m_cv,
                v.r.rms_reprojection_error_px, v.r.intrinsics.params[0],
                s ? fmt9(v.r.param_stddev[0]).c_str() : "", s ? fmt9(v.r.param_stddev[4]).c_str() : "",
                s ? fmt9(v.r.projection_sigma_rms_px).c_str() : "");
  }
  std::printf("| cv::calibrateCamera, no std deviations | %.3f | 1.000 | %.6f | %.6f | | | |\n\n", m_cv, cv_rms,
              k.at<double>(0, 0));
  const double t_bias_sigma = median(ours[0].t);
  const double ratio_plain = median(ours[3].t) / m_cv;
  std::printf("target: bias model + sigma <= 3 s: %.3f s (%s)\n", t_bias_sigma, t_bias_sigma <= 3.0 ? "met" : "missed");
  std::printf("target: ours without sigma <= 1x cv::calibrateCamera without: plain %.3f (%s), bias model %.3f\n",
              ratio_plain, ratio_plain <= 1.0 ? "met" : "missed", median(ours[1].t) / m_cv);
  return 0;
}

int main(int argc, char** argv) {
  int reps = 7, num_views = 20;
  bool speed_mode = false, reps_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--reps" && i + 1 < argc) reps = std::max(1, std::atoi(argv[++i])), reps_given = true;
    else if (a == "--views" && i + 1 < argc) num_views = std::max(3, std::atoi(argv[++i]));
    else if (a == "--speed") speed_mode = true;
    else {
      std::fprintf(stderr, "usage: calib_bench [--reps N] [--views N] | calib_bench --speed [--reps N]\n");
      return 2;
    }
  }
  if (speed_mode) {
    const Data d = make_data(200);
    if (d.views.size() != 200u) {
      std::fprintf(stderr, "pose sampling gave %zu views\n", d.views.size());
      return 1;
    }
    return speed(d, reps_given ? reps : 1);
  }
  const Data d = make_data(num_views);
  if (static_cast<int>(d.views.size()) != num_views) {
    std::fprintf(stderr, "pose sampling gave %zu views\n", d.views.size());
    return 1;
  }
  const cv::Size size(d.truth.width, d.truth.height);
  std::vector<double> t_cov, t_nocov, t_cv, t_cv_std, t_bias;
  CalibrationResult r_cov, r_nocov, r_bias;
  double cv_rms = 0.0;
  cv::Mat k, dist;
  for (int rep = 0; rep < reps; ++rep) {
    CalibrationOptions on, off, bias;
    on.bias = off.bias = BiasCorrection::none;
    off.compute_covariance = false;
    bias.bias = BiasCorrection::model;
    t_cov.push_back(seconds([&] { r_cov = calibrate(d.views, d.grid, size.width, size.height, on); }));
    t_nocov.push_back(seconds([&] { r_nocov = calibrate(d.views, d.grid, size.width, size.height, off); }));
    t_cv.push_back(seconds([&] {
      std::vector<cv::Mat> rv, tv;
      cv_rms = cv::calibrateCamera(d.cv_object, d.cv_image, size, k, dist, rv, tv, 0);
    }));
    t_cv_std.push_back(seconds([&] {
      std::vector<cv::Mat> rv, tv;
      cv::Mat si, se, pv;
      cv::Mat k2, dist2;
      cv::calibrateCamera(d.cv_object, d.cv_image, size, k2, dist2, rv, tv, si, se, pv, 0);
    }));
    t_bias.push_back(seconds([&] { r_bias = calibrate(d.views, d.grid, size.width, size.height, bias); }));
  }

  const double m_cov = median(t_cov), m_nocov = median(t_nocov), m_cv = median(t_cv), m_cv_std = median(t_cv_std);
  std::printf("calib_bench: %d views x %d points, opencv5, noise 0.05 px, %d repetitions (medians), one thread\n\n",
              num_views, d.grid.num_points(), reps);
  std::printf("| solver | median time (ms) | ratio to cv::calibrateCamera | RMS (px) | fx |\n|---|---|---|---|---|\n");
  std::printf("| ours, covariance on | %.1f | %.2f | %.5f | %.4f |\n", 1e3 * m_cov, m_cov / m_cv,
              r_cov.rms_reprojection_error_px, r_cov.intrinsics.params[0]);
  std::printf("| ours, covariance off | %.1f | %.2f | %.5f | %.4f |\n", 1e3 * m_nocov, m_nocov / m_cv,
              r_nocov.rms_reprojection_error_px, r_nocov.intrinsics.params[0]);
  std::printf("| cv::calibrateCamera | %.1f | 1.00 | %.5f | %.4f |\n", 1e3 * m_cv, cv_rms, k.at<double>(0, 0));
  std::printf("| cv::calibrateCamera with std deviations | %.1f | %.2f | | |\n", 1e3 * m_cv_std, m_cv_std / m_cv);
  std::printf("| ours, covariance on, bias model on | %.1f | %.2f | %.5f | %.4f |\n\n", 1e3 * median(t_bias),
              median(t_bias) / m_cv, r_bias.rms_reprojection_error_px, r_bias.intrinsics.params[0]);
  std::printf("ours covariance on / OpenCV with std deviations: %.2f\n", m_cov / m_cv_std);
  return 0;
}
