// The compact covariance (calibrate.hpp, calib/stages.hpp's inverse_jtj): against the dense
// inverse of J^T J on a small problem, every consumer against the dense full_covariance,
// and a calibration of many views (linear in their number).

#include <circlecal/calibrate.hpp>
#include <circlecal/projection_diff.hpp>
#include <circlecal/synth.hpp>

#include <gtest/gtest.h>

#include "calib/stages.hpp"
#include "covariance_check.hpp"
#include "test_util.hpp"

#include <random>

namespace circlecal {
namespace {

// r = M [x; y] - c: a linear residual of 4 rows on the shared block x (3) and one pose-like
// block y (6).
class LinearCost : public ceres::SizedCostFunction<4, 3, 6> {
 public:
  explicit LinearCost(std::mt19937_64* rng) {
    std::normal_distribution<double> d(0.0, 1.0);
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k < 9; ++k) m_(i, k) = d(*rng);
  }
  bool Evaluate(double const* const* p, double* r, double** jac) const override {
    Eigen::Matrix<double, 9, 1> v;
    for (int k = 0; k < 3; ++k) v[k] = p[0][k];
    for (int k = 0; k < 6; ++k) v[3 + k] = p[1][k];
    Eigen::Map<Eigen::Vector4d> out(r);
    out = m_ * v;
    for (int b = 0; b < 2 && jac; ++b)
      if (jac[b])
        for (int i = 0; i < 4; ++i)
          for (int k = 0; k < (b ? 6 : 3); ++k) jac[b][i * (b ? 6 : 3) + k] = m_(i, (b ? 3 : 0) + k);
    return true;
  }

 private:
  Eigen::Matrix<double, 4, 9> m_;
};

TEST(CompactCovariance, IsTheInverseOfJtJ) {
  std::mt19937_64 rng(5);
  std::vector<double> x(3, 0.0);
  std::vector<std::vector<double>> y(5, std::vector<double>(6, 0.0));
  ceres::Problem problem;
  for (auto& yb : y)
    for (int k = 0; k < 3; ++k) problem.AddResidualBlock(new LinearCost(&rng), nullptr, x.data(), yb.data());
  std::vector<double*> blocks = {x.data()};
  std::vector<int> block_size = {3};
  for (auto& yb : y) blocks.push_back(yb.data()), block_size.push_back(6);
  std::vector<bool> eliminate(blocks.size(), true);
  eliminate[0] = false;
  const int total = 3 + 6 * static_cast<int>(y.size());
  std::vector<bool> held(total, false);
  held[1] = true;
  const CompactCovariance c = calib::inverse_jtj(&problem, blocks, block_size, eliminate, &held);
  ASSERT_EQ(c.size(), total);
  // The reference: J^T J over the free columns, inverted densely.
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = blocks;
  ceres::CRSMatrix crs;
  ASSERT_TRUE(problem.Evaluate(eo, nullptr, nullptr, nullptr, &crs));
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(crs.num_rows, total);
  for (int row = 0; row < crs.num_rows; ++row)
    for (int e = crs.rows[row]; e < crs.rows[row + 1]; ++e) j(row, crs.cols[e]) = crs.values[e];
  j.col(1).setZero();
  Eigen::MatrixXd jtj = j.transpose() * j;
  jtj(1, 1) = 1.0;
  Eigen::MatrixXd reference = jtj.inverse();
  reference(1, 1) = 0.0;
  const Eigen::MatrixXd compact = covariance_block(c, 0, total);
  EXPECT_LT((compact - reference).cwiseAbs().maxCoeff(), 1e-10 * reference.cwiseAbs().maxCoeff());
  // A sub-block, a product and A Sigma A^T (the rig's per-camera covariance).
  EXPECT_LT((covariance_block(c, 7, 10) - reference.block(7, 7, 10, 10)).cwiseAbs().maxCoeff(),
            1e-10 * reference.cwiseAbs().maxCoeff());
  const Eigen::MatrixXd left = Eigen::MatrixXd::Random(3, total), right = Eigen::MatrixXd::Random(2, total);
  const Eigen::MatrixXd product = left * reference * right.transpose();
  EXPECT_LT((covariance_product(c, left, right) - product).cwiseAbs().maxCoeff(), 1e-10 * product.cwiseAbs().maxCoeff());
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(3 + 12, total);
  a.topLeftCorner(3, 3).setIdentity();
  a.block(3, 3 + 6, 6, 6) = Eigen::MatrixXd::Random(6, 6);  // pose 1, mixed with x
  a.block(3, 0, 6, 3) = Eigen::MatrixXd::Random(6, 3);
  a.block(9, 3 + 24, 6, 6) = Eigen::MatrixXd::Random(6, 6);  // pose 4
  const Eigen::MatrixXd moved = a * reference * a.transpose();
  const CompactCovariance t = calib::transformed_covariance(c, a.sparseView());
  EXPECT_LT((covariance_block(t, 0, 15) - moved).cwiseAbs().maxCoeff(), 1e-10 * moved.cwiseAbs().maxCoeff());
}

// A calibration of `count` views of `grid` (true centres + N(0, 0.3^2) px), bias model off.
CalibrationResult synthetic(const GridSpec& grid, int count, bool warp, bool fix_aspect = false) {
  const CameraIntrinsics truth{
      CameraModel::opencv5, 1280, 1024, {910.0, 910.0, 645.0, 478.0, -0.2, 0.08, 0.001, -0.0005, -0.01}};
  PoseSamplingOptions po;
  po.count = count;
  po.seed = 9;
  CalibrationOptions options;
  options.bias = BiasCorrection::none;
  options.board_warp = warp;
  options.fix_aspect_ratio = fix_aspect;
  return calibrate(test::project_views(truth, grid, sample_board_poses(truth, grid, po), 0.3, 13), grid, truth.width,
                   truth.height, options);
}

TEST(CompactCovariance, ConsumersMatchTheDenseCovariance) {
  for (const bool warp : {false, true})
    for (const bool aspect : {false, true}) {
      SCOPED_TRACE(testing::Message() << "warp " << warp << " fix_aspect " << aspect);
      const CalibrationResult r = synthetic(GridSpec{GridKind::symmetric, 10, 8, 0.03, 0.009}, 10, warp, aspect);
      ASSERT_TRUE(r.ok()) << r.message;
      EXPECT_EQ(r.calobject_warp_sigma_m.size(), warp ? 2u : 0u);
      test::expect_compact_matches_dense(r);
    }
}

// 400 views of a 4 x 3 grid: N = 9 + 6 * 400 + 2 variables, over full_covariance_max_size,
// so no dense full_covariance: the uncertainty and the warp sigma come from the compact
// form alone. Against 100 views (N = 611: the dense one there too, and the same figures
// from it): sigma about sqrt(100 / 400) = 0.5 of theirs. (Speed is calib_bench's, not a
// test's.)
TEST(CompactCovariance, ManyViews) {
  const GridSpec grid{GridKind::symmetric, 4, 3, 0.06, 0.015};
  const CalibrationResult few = synthetic(grid, 100, true);
  ASSERT_TRUE(few.ok()) << few.message;
  test::expect_compact_matches_dense(few);
  const CalibrationResult r = synthetic(grid, 400, true);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_GT(9 + 6 * 400 + 2, full_covariance_max_size);
  EXPECT_EQ(r.compact_covariance.size(), 9 + 6 * 400 + 2);
  EXPECT_TRUE(r.full_covariance.empty());
  EXPECT_EQ(r.param_stddev.size(), 9u);
  EXPECT_EQ(r.calobject_warp_sigma_m.size(), 2u);
  EXPECT_GT(r.projection_sigma_rms_px, 0.0);
  EXPECT_NEAR(r.projection_sigma_rms_px / few.projection_sigma_rms_px, std::sqrt(100.0 / 400.0), 0.1);
  EXPECT_GE(r.projection_sigma_max_px, r.projection_sigma_rms_px);
}

}  // namespace
}  // namespace circlecal
