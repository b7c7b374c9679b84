#pragma once
// Small helpers shared by the benchmarks: OpenCV image conversion, a clock, number
// formatting, medians and a camera with the principal point at the image centre.

#include <circlecal/atomic_file.hpp>
#include <circlecal/camera.hpp>
#include <circlecal/error.hpp>
#include <circlecal/grid.hpp>
#include <circlecal/image.hpp>
#include <circlecal/synth.hpp>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/calib3d.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

namespace circlecal::bench {

// Pose sampling for a bench scene: any struct with max_tilt_deg, min_fill and max_fill.
template <typename Scene>
PoseSamplingOptions scene_poses(const Scene& s, int count, std::uint64_t seed) {
  PoseSamplingOptions po;
  po.count = count;
  po.max_tilt_deg = s.max_tilt_deg;
  po.min_fill = s.min_fill;
  po.max_fill = s.max_fill;
  po.seed = seed;
  return po;
}

inline cv::Mat to_cv(const GrayImage& img) {
  cv::Mat m(img.height, img.width, CV_8UC1);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) m.at<uchar>(y, x) = cv::saturate_cast<uchar>(img.at(x, y));
  return m;
}

// OpenCV's opencv5 result (camera matrix k, 5 distortion coefficients d) as ours.
inline CameraIntrinsics opencv5_from_cv(const cv::Mat& k, const cv::Mat& d, int width, int height) {
  CameraIntrinsics c{CameraModel::opencv5, width, height,
                     {k.at<double>(0, 0), k.at<double>(1, 1), k.at<double>(0, 2), k.at<double>(1, 2)}};
  for (int i = 0; i < 5; ++i) c.params.push_back(d.at<double>(i));
  return c;
}

// findCirclesGrid's blob detector sized for every dot of the benches (the default maxArea
// misses big dots), with the polarity given, and its grid flag.
inline cv::Ptr<cv::SimpleBlobDetector> opencv_blob_detector(Polarity polarity) {
  cv::SimpleBlobDetector::Params bp;
  bp.minArea = 10;
  bp.maxArea = 1e6;
  bp.blobColor = polarity == Polarity::light ? 255 : 0;
  return cv::SimpleBlobDetector::create(bp);
}
inline int opencv_grid_flags(GridKind kind) {
  return kind == GridKind::asymmetric ? cv::CALIB_CB_ASYMMETRIC_GRID : cv::CALIB_CB_SYMMETRIC_GRID;
}

inline double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

inline std::string fmt(double v, const char* f = "%.3f") {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// opencv5 camera, square pixels, principal point at the image centre.
inline CameraIntrinsics centred_camera(int w, int h, double f, std::vector<double> dist) {
  CameraIntrinsics c;
  c.model = CameraModel::opencv5;
  c.width = w;
  c.height = h;
  c.params = {f, f, 0.5 * (w - 1), 0.5 * (h - 1)};
  c.params.insert(c.params.end(), dist.begin(), dist.end());
  return c;
}

// OpenCV's own object points for its symmetric or asymmetric grid (calcBoardCornerPositions
// in its samples): the points cv::findCirclesGrid's centres go with.
inline std::vector<cv::Point3f> opencv_object_points(const GridSpec& g) {
  std::vector<cv::Point3f> pts;
  for (int i = 0; i < g.rows; ++i)
    for (int j = 0; j < g.cols; ++j) {
      const double x = g.kind == GridKind::asymmetric ? (2 * j + i % 2) * g.spacing_m : j * g.spacing_m;
      pts.emplace_back(static_cast<float>(x), static_cast<float>(i * g.spacing_m), 0.0f);
    }
  return pts;
}

// Squared distance from p to the nearest of `truth`: a located centre's error when the
// detected order may start at another corner of a symmetric pattern than the board's.
inline double nearest_squared_error(const Eigen::Vector2d& p, const std::vector<Eigen::Vector2d>& truth) {
  double best = 1e300;
  for (const Eigen::Vector2d& t : truth) best = std::min(best, (p - t).squaredNorm());
  return best;
}

// Writes a benchmark's markdown report (atomically) unless `path` is empty; the exit code:
// 0, or 1 with the error on stderr.
inline int write_report(const std::string& path, const std::string& text) {
  if (path.empty()) return 0;
  try {
    write_file_atomically(path, text);
  } catch (const Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}

}  // namespace circlecal::bench
