// The compact covariance (calibrate.hpp): products with it in O(N).

#include <circlecal/calibrate.hpp>

#include <algorithm>

namespace circlecal {

Eigen::MatrixXd covariance_product(const CompactCovariance& covariance, const Eigen::MatrixXd& left,
                                   const Eigen::MatrixXd& right) {
  Eigen::MatrixXd out = (left * covariance.map) * covariance.shared * (right * covariance.map).transpose();
  for (std::size_t b = 0; b < covariance.block.size(); ++b) {
    const int s = covariance.block_start[b], z = static_cast<int>(covariance.block[b].rows());
    out.noalias() += left.middleCols(s, z) * covariance.block[b] * right.middleCols(s, z).transpose();
  }
  return out;
}

Eigen::MatrixXd covariance_block(const CompactCovariance& covariance, int first, int count) {
  const auto rows = covariance.map.middleRows(first, count);
  Eigen::MatrixXd out = rows * covariance.shared * rows.transpose();
  for (std::size_t b = 0; b < covariance.block.size(); ++b) {
    const int s = covariance.block_start[b], z = static_cast<int>(covariance.block[b].rows());
    const int lo = std::max(first, s), hi = std::min(first + count, s + z);
    if (lo < hi)
      out.block(lo - first, lo - first, hi - lo, hi - lo) += covariance.block[b].block(lo - s, lo - s, hi - lo, hi - lo);
  }
  return out;
}

}  // namespace circlecal
