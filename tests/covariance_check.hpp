#pragma once
// Checks of a calibration's compact covariance (calibrate.hpp) against its dense
// full_covariance: every figure the library takes from the compact form.

#include <circlecal/calibrate.hpp>
#include <circlecal/projection_diff.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace circlecal::test {

// A dense N x N row-major covariance in compact form: shared = it, map = identity.
inline CompactCovariance dense_as_compact(const std::vector<double>& full, int size) {
  CompactCovariance c;
  c.shared = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(full.data(), size,
                                                                                                     size);
  c.map = Eigen::MatrixXd::Identity(size, size);
  return c;
}

inline void expect_relatively_near(double a, double b, double rel, const char* what) {
  EXPECT_LE(std::abs(a - b), rel * std::max(std::abs(a), std::abs(b)) + 1e-300) << what << ": " << a << " vs " << b;
}

// The compact form against full_covariance: the matrix, param_covariance, the warp sigma and
// the projection covariance at several pixels, at infinity and at 2 m, to 1e-9 relative.
inline void expect_compact_matches_dense(const CalibrationResult& r) {
  const int size = r.compact_covariance.size();
  ASSERT_GT(size, 0);
  ASSERT_EQ(r.full_covariance.size(), static_cast<std::size_t>(size) * size);
  const Eigen::MatrixXd compact = covariance_block(r.compact_covariance, 0, size);
  const double scale = compact.cwiseAbs().maxCoeff();
  for (int i = 0; i < size; ++i)
    for (int k = 0; k < size; ++k)
      ASSERT_NEAR(compact(i, k), r.full_covariance[static_cast<std::size_t>(i) * size + k], 1e-12 * scale);
  const int n = static_cast<int>(r.intrinsics.params.size());
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < n; ++k)
      expect_relatively_near(r.param_covariance[static_cast<std::size_t>(i) * n + k],
                             r.full_covariance[static_cast<std::size_t>(i) * size + k], 1e-9, "param_covariance");
  for (std::size_t k = 0; k < r.calobject_warp_sigma_m.size(); ++k) {
    const std::size_t d = size - 2 + k;
    expect_relatively_near(r.calobject_warp_sigma_m[k], std::sqrt(r.full_covariance[d * size + d]), 1e-9, "warp sigma");
  }
  CalibrationResult dense = r;
  dense.compact_covariance = dense_as_compact(r.full_covariance, size);
  const double w = r.intrinsics.width, h = r.intrinsics.height;
  const std::vector<Eigen::Vector2d> pixels = {
      {0.5 * w, 0.5 * h}, {0.1 * w, 0.15 * h}, {0.9 * w, 0.2 * h}, {0.3 * w, 0.85 * h}, {0.75 * w, 0.7 * h}};
  for (double range_m : {0.0, 2.0}) {
    UncertaintyOptions uo;
    uo.range_m = range_m;
    for (const Eigen::Vector2d& q : pixels) {
      const auto a = projection_covariance(r, q, uo), b = projection_covariance(dense, q, uo);
      ASSERT_TRUE(a && b);
      for (int i = 0; i < 2; ++i)
        for (int k = 0; k < 2; ++k) EXPECT_NEAR((*a)(i, k), (*b)(i, k), 1e-9 * b->trace()) << q.transpose();
    }
  }
}

}  // namespace circlecal::test
