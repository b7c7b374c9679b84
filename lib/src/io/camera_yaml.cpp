// camera.yaml (OpenCV FileStorage) -> CameraIntrinsics, the inverse of write_opencv_yaml().

#include <circlecal/camera_yaml.hpp>

#include <circlecal/error.hpp>

#include <opencv2/core.hpp>

#include <cmath>
#include <filesystem>

namespace circlecal {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& key, const std::string& what) {
  throw Error(path + ": " + (key.empty() ? "" : key + ": ") + what);
}

int read_size(const cv::FileStorage& fs, const std::string& path, const char* key) {
  const cv::FileNode n = fs[key];
  if (n.empty()) fail(path, key, "missing required key");
  if (!n.isInt() || static_cast<int>(n) <= 0) fail(path, key, "expected a positive integer");
  return static_cast<int>(n);
}

cv::Mat read_matrix(const cv::FileStorage& fs, const std::string& path, const char* key) {
  const cv::FileNode n = fs[key];
  if (n.empty()) fail(path, key, "missing required key");
  cv::Mat m;
  try {
    n >> m;
  } catch (const cv::Exception& e) {
    fail(path, key, std::string("expected an opencv-matrix: ") + e.what());
  }
  if (!n.isMap() || (m.empty() && n["rows"].empty())) fail(path, key, "expected an opencv-matrix (rows, cols, dt, data)");
  m.convertTo(m, CV_64F);
  for (int i = 0; i < m.rows; ++i)
    for (int j = 0; j < m.cols; ++j)
      if (!std::isfinite(m.at<double>(i, j))) fail(path, key, "non-finite value");
  return m;
}

}  // namespace

CameraFile read_camera_yaml(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    fail(path, "", std::filesystem::exists(path, ec) ? "cannot read camera file: not a regular file"
                                                     : "cannot open camera file (no such file)");
  if (std::filesystem::file_size(path, ec) > (std::uintmax_t{16} << 20))
    fail(path, "", "cannot read camera file: larger than 16 MiB, not a camera description");
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ | cv::FileStorage::FORMAT_YAML)) fail(path, "", "cannot open camera file");
  } catch (const cv::Exception& e) {
    fail(path, "", std::string("not an OpenCV FileStorage YAML file: ") + e.what());
  }
  CameraFile out;
  CameraIntrinsics& c = out.camera;
  c.width = read_size(fs, path, "image_width");
  c.height = read_size(fs, path, "image_height");

  const cv::Mat K = read_matrix(fs, path, "camera_matrix");
  if (K.rows != 3 || K.cols != 3) fail(path, "camera_matrix", "expected a 3x3 matrix");
  const auto k = [&](int i, int j) { return K.at<double>(i, j); };
  if (k(0, 1) != 0.0 || k(1, 0) != 0.0 || k(2, 0) != 0.0 || k(2, 1) != 0.0 || k(2, 2) != 1.0)
    fail(path, "camera_matrix", "expected [fx 0 cx; 0 fy cy; 0 0 1] (no skew)");

  const cv::Mat D = read_matrix(fs, path, "distortion_coefficients");
  if (D.rows != 1 && D.cols != 1 && !D.empty()) fail(path, "distortion_coefficients", "expected a 1xN or Nx1 matrix");
  std::vector<double> dist;
  for (int i = 0; i < static_cast<int>(D.total()); ++i) dist.push_back(D.at<double>(i));

  const cv::FileNode model = fs["model"];
  if (!model.empty()) {
    if (!model.isString()) fail(path, "model", "expected a model name (pinhole, opencv4, opencv5, opencv8, fisheye4)");
    const auto m = camera_model_from_string(static_cast<std::string>(model));
    if (!m) fail(path, "model", "unknown model '" + static_cast<std::string>(model) + "' (pinhole, opencv4, opencv5, opencv8, fisheye4)");
    c.model = *m;
  } else {
    switch (dist.size()) {
      case 0: c.model = CameraModel::pinhole; break;
      case 4: c.model = CameraModel::opencv4; break;
      case 5: c.model = CameraModel::opencv5; break;
      case 8: c.model = CameraModel::opencv8; break;
      default:
        fail(path, "distortion_coefficients",
             std::to_string(dist.size()) + " coefficients: circlecal has models with 0, 4, 5 or 8 (give 'model' for fisheye4)");
    }
  }
  const int n_dist = num_params(c.model) - 4;
  if (c.model == CameraModel::pinhole) {
    for (double d : dist)
      if (d != 0.0) fail(path, "distortion_coefficients", "model pinhole with a non-zero distortion coefficient");
    dist.clear();
  } else if (static_cast<int>(dist.size()) != n_dist) {
    fail(path, "distortion_coefficients",
         std::to_string(dist.size()) + " coefficients, model " + to_string(c.model) + " has " + std::to_string(n_dist));
  }
  c.params = {k(0, 0), k(1, 1), k(0, 2), k(1, 2)};
  c.params.insert(c.params.end(), dist.begin(), dist.end());
  std::string why;
  if (!c.IsValid(&why)) fail(path, "camera_matrix", why);
  if (const cv::FileNode rms = fs["avg_reprojection_error"]; !rms.empty() && rms.isReal()) out.rms_px = static_cast<double>(rms);
  return out;
}

}  // namespace circlecal
