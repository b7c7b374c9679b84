#pragma once
// A camera's OpenCV matrices, as every writer lays them out. Private to the library.

#include <circlecal/camera.hpp>

#include <opencv2/core.hpp>

#include <vector>

namespace circlecal::io_detail {

// The 3x3 camera matrix [fx 0 cx; 0 fy cy; 0 0 1].
inline cv::Mat camera_matrix(const CameraIntrinsics& c) {
  const std::vector<double>& p = c.params;
  return (cv::Mat_<double>(3, 3) << p[0], 0.0, p[2], 0.0, p[1], p[3], 0.0, 0.0, 1.0);
}

// 1xN distortion in OpenCV's order (docs/conventions.md); pinhole: 1x5 zeros (no
// distortion), as cv::calibrateCamera gives with everything fixed.
inline cv::Mat distortion_row(const CameraIntrinsics& c) {
  std::vector<double> d = c.params.size() > 4 ? std::vector<double>(c.params.begin() + 4, c.params.end())
                                              : std::vector<double>(5, 0.0);
  return cv::Mat(d, true).reshape(1, 1);
}

}  // namespace circlecal::io_detail
