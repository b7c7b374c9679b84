// ROS camera_info.yaml (write_ros_camera_info): read back with yaml-cpp, every value
// against the result it was written from.
#include <circlecal/calib_io.hpp>
#include <circlecal/error.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

using namespace circlecal;
using circlecal::test::TempDir;

namespace {

// {rows, cols, data} with data.size() == rows * cols.
std::vector<double> ros_matrix(const YAML::Node& n, int rows, int cols) {
  EXPECT_TRUE(n.IsMap());
  EXPECT_EQ(n["rows"].as<int>(), rows);
  EXPECT_EQ(n["cols"].as<int>(), cols);
  const std::vector<double> data = n["data"].as<std::vector<double>>();
  EXPECT_EQ(data.size(), static_cast<std::size_t>(rows * cols));
  return data;
}

}  // namespace

TEST(RosCameraInfo, EveryFieldReadsBackAsTheResult) {
  TempDir dir;
  const struct {
    CameraModel model;
    std::vector<double> params;
    const char* distortion_model;
    std::vector<double> coefficients;
  } cases[] = {
      {CameraModel::opencv5, {912.34567890123456, 905.1, 645.98765432109876, 478.0, -0.21234567890123456, 0.08, 1.2e-3, -5.4e-4, -0.011},
       "plumb_bob", {-0.21234567890123456, 0.08, 1.2e-3, -5.4e-4, -0.011}},
      {CameraModel::opencv4, {700, 701, 320, 240, -0.1, 0.02, 1e-3, -2e-3}, "plumb_bob", {-0.1, 0.02, 1e-3, -2e-3, 0.0}},
      {CameraModel::pinhole, {700, 701, 320, 240}, "plumb_bob", {0, 0, 0, 0, 0}},
      {CameraModel::opencv8, {610, 612, 401, 299, -0.2, 0.05, 1e-3, 2e-4, 0.01, 0.1, -0.02, 0.003}, "rational_polynomial",
       {-0.2, 0.05, 1e-3, 2e-4, 0.01, 0.1, -0.02, 0.003}},
      {CameraModel::fisheye4, {300, 301, 400, 300, 0.05, -0.02, 0.004, -0.001}, "equidistant", {0.05, -0.02, 0.004, -0.001}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(to_string(c.model));
    CalibrationResult r;
    r.status = CalibrationStatus::converged;
    r.intrinsics = {c.model, 1280, 960, c.params};
    const std::string path = dir.file("camera_info.yaml");
    write_ros_camera_info(path, r, "left cam");
    const YAML::Node y = YAML::LoadFile(path);
    EXPECT_EQ(y["image_width"].as<int>(), 1280);
    EXPECT_EQ(y["image_height"].as<int>(), 960);
    EXPECT_EQ(y["camera_name"].as<std::string>(), "left_cam");
    const double fx = c.params[0], fy = c.params[1], cx = c.params[2], cy = c.params[3];
    EXPECT_EQ(ros_matrix(y["camera_matrix"], 3, 3), (std::vector<double>{fx, 0, cx, 0, fy, cy, 0, 0, 1}));
    EXPECT_EQ(y["distortion_model"].as<std::string>(), c.distortion_model);
    EXPECT_EQ(ros_matrix(y["distortion_coefficients"], 1, static_cast<int>(c.coefficients.size())), c.coefficients);
    EXPECT_EQ(ros_matrix(y["rectification_matrix"], 3, 3), (std::vector<double>{1, 0, 0, 0, 1, 0, 0, 0, 1}));
    EXPECT_EQ(ros_matrix(y["projection_matrix"], 3, 4), (std::vector<double>{fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0}));
    EXPECT_EQ(y.size(), 8u);  // nothing else
  }
}

TEST(RosCameraInfo, InvalidResultOrUnwritablePathIsAnErrorNamingTheFile) {
  TempDir dir;
  CalibrationResult r;
  r.intrinsics = {CameraModel::opencv5, 640, 480, {500, 500, 320, 240}};  // 4 of 9 parameters
  EXPECT_THROW(write_ros_camera_info(dir.file("a.yaml"), r), Error);
  r.intrinsics.params = {500, 500, 320, 240, 0, 0, 0, 0, 0};
  try {
    write_ros_camera_info(dir.file("no/such/dir/camera_info.yaml"), r);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no/such/dir/camera_info.yaml"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}
