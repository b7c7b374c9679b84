// camera.yaml: read_camera_file() (camera_file.hpp) reads what write_opencv_yaml() writes,
// at full precision, and OpenCV's own files; every mistake names the file and the key.

#include <circlecal/calib_io.hpp>
#include <circlecal/camera_file.hpp>
#include <circlecal/error.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

namespace circlecal {
namespace {

CalibrationResult result_with(CameraModel model, std::vector<double> params) {
  CalibrationResult r;
  r.intrinsics = {model, 1280, 1024, std::move(params)};
  r.rms_reprojection_error_px = 0.123456789;
  return r;
}

std::string error_of(const std::string& path) {
  try {
    read_camera_file(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(CameraYaml, RoundTripsEveryModelAtFullPrecision) {
  test::TempDir dir;
  const std::vector<std::pair<CameraModel, std::vector<double>>> cases = {
      {CameraModel::pinhole, {1000.1234567890123, 999.9, 640.5, 511.25}},
      {CameraModel::opencv4, {800.1, 801.2, 639.7, 512.3, -0.1, 0.01, 1e-4, -2e-4}},
      {CameraModel::opencv5, {800.1, 801.2, 639.7, 512.3, -0.1, 0.01, 1e-4, -2e-4, 1.0 / 3.0}},
      {CameraModel::opencv8, {800.1, 801.2, 639.7, 512.3, -0.1, 0.01, 1e-4, -2e-4, 3e-3, 0.01, -0.002, 1e-5}},
      {CameraModel::fisheye4, {400.5, 400.25, 640.0, 512.0, 0.05, -0.01, 0.002, -3e-4}},
  };
  for (const auto& [model, params] : cases) {
    const std::string path = dir.file(std::string(to_string(model)) + ".yaml");
    write_opencv_yaml(path, result_with(model, params));
    const CameraIntrinsics back = read_camera_file(path);
    EXPECT_EQ(back.model, model);
    EXPECT_EQ(back.width, 1280);
    EXPECT_EQ(back.height, 1024);
    EXPECT_EQ(back.params, params) << to_string(model);
  }
}

TEST(CameraYaml, ReadsOpenCVFilesWithoutAModelKey) {
  test::TempDir dir;
  const std::string path = dir.file("cv.yaml");
  std::ofstream(path) << "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
                         "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                         "   data: [ 500., 0., 320., 0., 501., 240., 0., 0., 1. ]\n"
                         "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 4\n   dt: d\n"
                         "   data: [ -0.1, 0.01, 0.001, 0.002 ]\n";
  const CameraIntrinsics c = read_camera_file(path);
  EXPECT_EQ(c.model, CameraModel::opencv4);
  EXPECT_EQ(c.params, (std::vector<double>{500, 501, 320, 240, -0.1, 0.01, 0.001, 0.002}));
}

TEST(CameraYaml, MistakesNameTheFileAndTheKey) {
  test::TempDir dir;
  const std::string path = dir.file("camera.yaml");
  auto with = [&](const std::string& body) {
    std::ofstream(path) << "%YAML:1.0\n---\n" << body;
    return error_of(path);
  };
  const std::string k = "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                        "   data: [ 500., 0., 320., 0., 501., 240., 0., 0., 1. ]\n";
  const std::string d5 = "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
                         "   data: [ -0.1, 0.01, 0., 0., 0.002 ]\n";
  const std::string size = "image_width: 640\nimage_height: 480\n";
  // Each names the file (with line and column where YAML has one) and the key.
  const auto names = [&](const std::string& message, const std::string& key) {
    return message.rfind(path, 0) == 0 && message.find(key) != std::string::npos;
  };
  EXPECT_NE(error_of(dir.file("none.yaml")).find(dir.file("none.yaml")), std::string::npos);
  EXPECT_TRUE(names(with("image_height: 480\n" + k + d5), "image_width"));
  EXPECT_TRUE(names(with("image_width: -3\nimage_height: 480\n" + k + d5), "image_width"));
  EXPECT_TRUE(names(with(size + d5), "camera_matrix"));
  EXPECT_TRUE(names(with(size + k), "distortion_coefficients"));
  EXPECT_TRUE(names(with("model: opencv8\n" + size + k + d5), "distortion_coefficients"));
  EXPECT_TRUE(names(with("model: opencv6\n" + size + k + d5), "model"));
  EXPECT_TRUE(names(with("camera_matrix: [1, 2\n"), ""));  // a syntax error, named
  EXPECT_NE(error_of("/dev/null").find("/dev/null"), std::string::npos);
}

}  // namespace
}  // namespace circlecal
