// Calibration speed: our calibrate() (covariance on and off) against cv::calibrateCamera on
// the same points in the same run, plus where our time goes, stage by stage.
//
//   calib_bench [--reps N] [--views N] [--threads-note]
//
// 20 views x 100 points (symmetric 10x10), opencv5, true projections + N(0, 0.05^2) px.
// OpenCV gets the same (float-rounded) points as we do and the same model (flags 0:
// k1 k2 p1 p2 k3). The stage profile re-runs calibrate()'s steps one by one with the
// library's own pieces (calib/init.hpp, calib/reprojection_cost.hpp) and the same Ceres
// settings as lib/src/calib/calibrate.cpp; "rest" is calibrate() minus their sum.
#include <circlecal/calibrate.hpp>
#include <circlecal/synth.hpp>

#include "calib/init.hpp"
#include "calib/reprojection_cost.hpp"

#include <ceres/ceres.h>
#include <opencv2/calib3d.hpp>

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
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
      const Eigen::Vector2d uv = *project(d.truth, transform(pose, p)) + Eigen::Vector2d(noise(rng), noise(rng));
      img.emplace_back(static_cast<float>(uv.x()), static_cast<float>(uv.y()));
      v.points_px.emplace_back(img.back().x, img.back().y);
    }
    d.views.push_back(v);
    d.cv_object.push_back(o);
    d.cv_image.push_back(img);
  }
  return d;
}

// calibrate()'s steps, one at a time, with the library's pieces and Ceres settings.
struct StageTimes {
  double zhang = 0, pnp = 0, stage1 = 0, stage2 = 0, covariance = 0;
  int stage1_iterations = 0, stage2_iterations = 0;
  // Alternatives, for the record: stage 1 to 1e-8 instead of 1e-14; the intrinsics'
  // covariance by SPARSE_QR, and as the 9x9 block of (J'J)^-1 from the Jacobian (dense LDLT).
  double stage1_loose = 0, cov_sparse_qr = 0, cov_normal = 0;
  int stage1_loose_iterations = 0;
  double max_rel_diff_normal = 0;  // max |sigma_normal / sigma_svd - 1| over the 9 intrinsics
};

StageTimes profile_stages(const Data& d) {
  StageTimes t;
  const auto object = grid_object_points(d.grid);
  const int w = d.truth.width, h = d.truth.height;
  const double cx0 = 0.5 * (w - 1), cy0 = 0.5 * (h - 1);
  calib::FocalInit focal;
  t.zhang = seconds([&] {
    std::vector<Eigen::Matrix3d> hs;
    for (const auto& v : d.views) {
      Eigen::Matrix3d hm;
      calib::board_homography(object, v.points_px, &hm);
      hs.push_back(hm);
    }
    focal = calib::zhang_focal(hs, cx0, cy0, std::max(w, h));
  });
  std::vector<double> intrinsics = {focal.fx, focal.fy, cx0, cy0, 0, 0, 0, 0, 0};
  std::vector<std::array<double, 6>> poses(d.views.size());
  t.pnp = seconds([&] {
    for (size_t v = 0; v < d.views.size(); ++v) {
      Pose pose;
      calib::pnp_pose(object, d.views[v].points_px, focal.fx, focal.fy, cx0, cy0, &pose);
      poses[v] = {pose.rotation_rad.x(), pose.rotation_rad.y(), pose.rotation_rad.z(),
                  pose.translation_m.x(), pose.translation_m.y(), pose.translation_m.z()};
    }
  });
  using Cost = calib::ReprojectionCost<OpenCV5Model>;
  auto build = [&](ceres::Problem* problem) {
    for (size_t v = 0; v < d.views.size(); ++v)
      for (size_t i = 0; i < object.size(); ++i)
        problem->AddResidualBlock(new ceres::AutoDiffCostFunction<Cost, 2, 9, 6>(
                                      new Cost(d.views[v].points_px[i], object[i], 0.0)),
                                  nullptr, intrinsics.data(), poses[v].data());
  };
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = 100;
  so.function_tolerance = 1e-14;
  so.gradient_tolerance = 1e-16;
  so.parameter_tolerance = 1e-14;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  {
    std::vector<double> i0 = intrinsics;
    std::vector<std::array<double, 6>> p0 = poses;
    ceres::Solver::Options loose = so;
    loose.function_tolerance = loose.parameter_tolerance = 1e-8;
    loose.gradient_tolerance = 1e-10;
    t.stage1_loose = seconds([&] {
      ceres::Problem problem;
      build(&problem);
      problem.SetManifold(intrinsics.data(), new ceres::SubsetManifold(9, {4, 5, 6, 7, 8}));
      ceres::Solver::Summary s;
      ceres::Solve(loose, &problem, &s);
      t.stage1_loose_iterations = static_cast<int>(s.iterations.size());
    });
    intrinsics = i0;
    poses = p0;
  }
  t.stage1 = seconds([&] {
    ceres::Problem problem;
    build(&problem);
    problem.SetManifold(intrinsics.data(), new ceres::SubsetManifold(9, {4, 5, 6, 7, 8}));
    ceres::Solver::Summary s;
    ceres::Solve(so, &problem, &s);
    t.stage1_iterations = static_cast<int>(s.iterations.size());
  });
  ceres::Problem problem;
  t.stage2 = seconds([&] {
    build(&problem);
    ceres::Solver::Summary s;
    ceres::Solve(so, &problem, &s);
    t.stage2_iterations = static_cast<int>(s.iterations.size());
  });
  t.covariance = seconds([&] {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.num_threads = 1;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> blocks = {{intrinsics.data(), intrinsics.data()}};
    std::vector<double> c(81);
    if (cov.Compute(blocks, &problem)) cov.GetCovarianceBlock(intrinsics.data(), intrinsics.data(), c.data());
  });
  std::vector<double> c_svd(81), c_qr(81);
  {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> blocks = {{intrinsics.data(), intrinsics.data()}};
    cov.Compute(blocks, &problem);
    cov.GetCovarianceBlock(intrinsics.data(), intrinsics.data(), c_svd.data());
  }
  t.cov_sparse_qr = seconds([&] {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::SPARSE_QR;
    co.num_threads = 1;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> blocks = {{intrinsics.data(), intrinsics.data()}};
    if (cov.Compute(blocks, &problem)) cov.GetCovarianceBlock(intrinsics.data(), intrinsics.data(), c_qr.data());
  });
  Eigen::MatrixXd inv;
  t.cov_normal = seconds([&] {
    ceres::CRSMatrix j;
    ceres::Problem::EvaluateOptions eo;
    std::vector<double*> blocks = {intrinsics.data()};
    for (auto& p : poses) blocks.push_back(p.data());
    eo.parameter_blocks = blocks;
    problem.Evaluate(eo, nullptr, nullptr, nullptr, &j);
    const int n = j.num_cols;
    Eigen::MatrixXd jtj = Eigen::MatrixXd::Zero(n, n);
    for (int r = 0; r < j.num_rows; ++r)
      for (int a = j.rows[r]; a < j.rows[r + 1]; ++a)
        for (int b = j.rows[r]; b < j.rows[r + 1]; ++b) jtj(j.cols[a], j.cols[b]) += j.values[a] * j.values[b];
    inv = jtj.ldlt().solve(Eigen::MatrixXd::Identity(n, n)).topLeftCorner(9, 9);
  });
  for (int i = 0; i < 9; ++i)
    t.max_rel_diff_normal =
        std::max(t.max_rel_diff_normal, std::abs(std::sqrt(inv(i, i) / c_svd[i * 9 + i]) - 1.0));
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 7, num_views = 20;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--reps" && i + 1 < argc) reps = std::max(1, std::atoi(argv[++i]));
    else if (a == "--views" && i + 1 < argc) num_views = std::max(3, std::atoi(argv[++i]));
    else {
      std::fprintf(stderr, "usage: calib_bench [--reps N] [--views N]\n");
      return 2;
    }
  }
  const Data d = make_data(num_views);
  if (static_cast<int>(d.views.size()) != num_views) {
    std::fprintf(stderr, "pose sampling gave %zu views\n", d.views.size());
    return 1;
  }
  const cv::Size size(d.truth.width, d.truth.height);
  std::vector<double> t_cov, t_nocov, t_cv, t_cv_std, rest;
  std::vector<StageTimes> stages;
  CalibrationResult r_cov, r_nocov;
  double cv_rms = 0.0;
  cv::Mat k, dist;
  for (int rep = 0; rep < reps; ++rep) {
    CalibrationOptions on, off;
    off.compute_covariance = false;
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
    stages.push_back(profile_stages(d));  // interleaved, so that a load change hits all alike
    const StageTimes& st = stages.back();
    rest.push_back(t_cov.back() - (st.zhang + st.pnp + st.stage1 + st.stage2 + st.covariance));
  }

  auto med = [&](double StageTimes::*m) {
    std::vector<double> v;
    for (const auto& s : stages) v.push_back(s.*m);
    return median(v);
  };

  const double m_cov = median(t_cov), m_nocov = median(t_nocov), m_cv = median(t_cv), m_cv_std = median(t_cv_std);
  std::printf("calib_bench: %d views x %d points, opencv5, noise 0.05 px, %d repetitions (medians), one thread\n\n",
              num_views, d.grid.num_points(), reps);
  std::printf("| solver | median time (ms) | ratio to cv::calibrateCamera | RMS (px) | fx |\n|---|---|---|---|---|\n");
  std::printf("| ours, covariance on | %.1f | %.2f | %.5f | %.4f |\n", 1e3 * m_cov, m_cov / m_cv,
              r_cov.rms_reprojection_error_px, r_cov.intrinsics.params[0]);
  std::printf("| ours, covariance off | %.1f | %.2f | %.5f | %.4f |\n", 1e3 * m_nocov, m_nocov / m_cv,
              r_nocov.rms_reprojection_error_px, r_nocov.intrinsics.params[0]);
  std::printf("| cv::calibrateCamera | %.1f | 1.00 | %.5f | %.4f |\n", 1e3 * m_cv, cv_rms, k.at<double>(0, 0));
  std::printf("| cv::calibrateCamera with std deviations | %.1f | %.2f | | |\n\n", 1e3 * m_cv_std, m_cv_std / m_cv);
  std::printf("ours covariance on / OpenCV with std deviations: %.2f\n\n", m_cov / m_cv_std);

  const double zhang = med(&StageTimes::zhang), pnp = med(&StageTimes::pnp), s1 = med(&StageTimes::stage1),
               s2 = med(&StageTimes::stage2), cov = med(&StageTimes::covariance);
  std::printf("Where calibrate() (covariance on) spends its %.1f ms:\n\n| stage | median (ms) | share |\n|---|---|---|\n",
              1e3 * m_cov);
  auto row = [&](const char* name, double s) { std::printf("| %s | %.2f | %.0f%% |\n", name, 1e3 * s, 100.0 * s / m_cov); };
  row("Zhang (homographies + closed form)", zhang);
  row("PnP (IPPE per view)", pnp);
  row("stage 1 solve (distortion fixed)", s1);
  row("stage 2 solve (all free)", s2);
  row("covariance (Ceres DENSE_SVD)", cov);
  row("rest (calibrate() minus the above: residuals, per-point bias, result)", median(rest));
  std::printf("\nstage-1 iterations %d, stage-2 iterations %d; ours reports %d iterations\n",
              stages.front().stage1_iterations, stages.front().stage2_iterations, r_cov.iterations);
  std::printf("\nAlternatives (not what calibrate() does):\n\n| step | median (ms) | note |\n|---|---|---|\n");
  std::printf("| stage 1 to tolerance 1e-8 (not 1e-14) | %.2f | %d iterations |\n", 1e3 * med(&StageTimes::stage1_loose),
              stages.front().stage1_loose_iterations);
  std::printf("| covariance by Ceres SPARSE_QR | %.2f | |\n", 1e3 * med(&StageTimes::cov_sparse_qr));
  {
    // The fisheye4 start replaces Zhang + PnP for that model; its cost on these views.
    std::vector<std::vector<Eigen::Vector2d>> pts;
    for (const auto& v : d.views) pts.push_back(v.points_px);
    const auto object = grid_object_points(d.grid);
    std::vector<double> t;
    for (int rep = 0; rep < reps; ++rep)
      t.push_back(seconds([&] {
        calib::fisheye_start(object, pts, 0.5 * (size.width - 1), 0.5 * (size.height - 1), size.width, size.height);
      }));
    std::printf("| fisheye4 start (calib::fisheye_start), instead of Zhang + PnP | %.2f | only for fisheye4 |\n",
                1e3 * median(t));
  }
  std::printf("| covariance as (J'J)^-1, dense LDLT of the %d x %d normal matrix | %.2f | sigmas within %.1e of DENSE_SVD's |\n",
              9 + 6 * num_views, 9 + 6 * num_views, 1e3 * med(&StageTimes::cov_normal), stages.front().max_rel_diff_normal);
  return 0;
}
