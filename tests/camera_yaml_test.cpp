// camera.yaml: read_camera_yaml() reads what write_opencv_yaml() writes, at full precision,
// and OpenCV's own files; every mistake names the file and the key.

#include <circlecal/calib_io.hpp>
#include <circlecal/camera_yaml.hpp>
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
    read_camera_yaml(path);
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
    const CameraFile back = read_camera_yaml(path);
    EXPECT_EQ(back.camera.model, model);
    EXPECT_EQ(back.camera.width, 1280);
    EXPECT_EQ(back.camera.height, 1024);
    EXPECT_EQ(back.camera.params, params) << to_string(model);
    EXPECT_EQ(back.rms_px, 0.123456789);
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
  const CameraFile c = read_camera_yaml(path);
  EXPECT_EQ(c.camera.model, CameraModel::opencv4);
  EXPECT_EQ(c.camera.params, (std::vector<double>{500, 501, 320, 240, -0.1, 0.01, 0.001, 0.002}));
  EXPECT_TRUE(std::isnan(c.rms_px));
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
  EXPECT_EQ(error_of(dir.file("none.yaml")), dir.file("none.yaml") + ": cannot open camera file (no such file)");
  EXPECT_EQ(with("image_height: 480\n" + k + d5), path + ": image_width: missing required key");
  EXPECT_EQ(with("image_width: -3\nimage_height: 480\n" + k + d5), path + ": image_width: expected a positive integer");
  EXPECT_EQ(with(size + d5), path + ": camera_matrix: missing required key");
  EXPECT_EQ(with(size + k), path + ": distortion_coefficients: missing required key");
  EXPECT_EQ(with("model: opencv8\n" + size + k + d5), path + ": distortion_coefficients: 5 coefficients, model opencv8 has 8");
  EXPECT_NE(with("model: opencv6\n" + size + k + d5).find(path + ": model: unknown model 'opencv6'"), std::string::npos);
  EXPECT_NE(with("model: pinhole\n" + size + k + d5).find(path + ": distortion_coefficients: model pinhole with a non-zero"),
            std::string::npos);
  const std::string skew = "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                           "   data: [ 500., 2., 320., 0., 501., 240., 0., 0., 1. ]\n";
  EXPECT_NE(with(size + skew + d5).find(path + ": camera_matrix: expected [fx 0 cx; 0 fy cy; 0 0 1]"), std::string::npos);
  EXPECT_NE(with("camera_matrix: [1, 2\n").find(path + ": "), std::string::npos);  // a syntax error, named
  EXPECT_EQ(error_of("/dev/null"), "/dev/null: cannot read camera file: not a regular file");
}

}  // namespace
}  // namespace circlecal
