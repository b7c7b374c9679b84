// calib_circles diff and the camera readers (camera_file.hpp).
#include <circlecal/calib_io.hpp>
#include <circlecal/camera_file.hpp>
#include <circlecal/error.hpp>
#include <circlecal/projection_diff.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_util.hpp"

#include <cmath>
#include <fstream>

namespace circlecal {
namespace {

CalibrationResult result_with(const CameraIntrinsics& c) {
  CalibrationResult r;
  r.status = CalibrationStatus::converged;
  r.converged = true;
  r.intrinsics = c;
  return r;
}

CameraIntrinsics opencv5_camera() {
  return CameraIntrinsics{CameraModel::opencv5, 1280, 1024,
                          {910.123456789, 905.5, 645.25, 478.75, -0.2, 0.08, 0.001, -0.0005, -0.01}};
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

nlohmann::json diff_json(const std::string& a, const std::string& b, const std::string& more = "") {
  const test::CommandResult r = test::run_app("diff '" + a + "' '" + b + "' --json" + more);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return nlohmann::json::parse(r.out);
}

TEST(CameraRead, YamlAndCameramodelRoundTripExactly) {
  test::TempDir dir;
  const CameraIntrinsics c = opencv5_camera();
  write_opencv_yaml(dir.file("c.yaml"), result_with(c));
  write_mrcal_cameramodel(dir.file("c.cameramodel"), result_with(c));
  for (const std::string& f : {dir.file("c.yaml"), dir.file("c.cameramodel")}) {
    const CameraIntrinsics back = read_camera_file(f);
    EXPECT_EQ(back.model, c.model) << f;
    EXPECT_EQ(back.width, c.width);
    EXPECT_EQ(back.height, c.height);
    ASSERT_EQ(back.params.size(), c.params.size());
    for (std::size_t i = 0; i < c.params.size(); ++i) EXPECT_EQ(back.params[i], c.params[i]) << f << " " << i;
  }
  const CameraIntrinsics pin{CameraModel::pinhole, 640, 480, {500.0, 501.0, 320.0, 240.0}};
  write_opencv_yaml(dir.file("p.yaml"), result_with(pin));
  EXPECT_EQ(read_camera_file(dir.file("p.yaml")).model, CameraModel::pinhole);
  EXPECT_EQ(read_camera_file(dir.file("p.yaml")).params.size(), 4u);
}

TEST(CameraRead, BadFilesNameTheFileAndTheKey) {
  test::TempDir dir;
  auto message = [&](const std::string& name, const std::string& text) {
    write_text(dir.file(name), text);
    try {
      read_camera_file(dir.file(name));
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::string m = message("nokey.yaml", "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
                                        "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
                                        "   data: [0, 0, 0, 0, 0]\n");
  // Each error names the file, and the key (the YAML reader with its line and column).
  EXPECT_NE(m.find("nokey.yaml"), std::string::npos) << m;
  EXPECT_NE(m.find("camera_matrix"), std::string::npos) << m;
  m = message("lens.cameramodel", "{ 'lensmodel': 'LENSMODEL_SPLINED_STEREOGRAPHIC_order=3_Nx=16_Ny=12_fov_x_deg=100',\n"
                                  "  'intrinsics': [1, 2, 3], 'imagersize': [640, 480] }\n");
  EXPECT_NE(m.find("lens.cameramodel"), std::string::npos) << m;
  EXPECT_NE(m.find("not"), std::string::npos) << m;
  m = message("short.cameramodel", "{ 'lensmodel': 'LENSMODEL_OPENCV5', 'intrinsics': [500, 500, 320, 240],\n"
                                   "  'imagersize': [640, 480] }\n");
  EXPECT_NE(m.find("short.cameramodel"), std::string::npos) << m;
  m = message("syntax.cameramodel", "# comment\n{ 'lensmodel': 'LENSMODEL_OPENCV4',\n  'intrinsics': [1, 2,, ],\n}\n");
  EXPECT_NE(m.find("syntax.cameramodel"), std::string::npos) << m;
  m = message("garbage.txt", "hello\n");
  EXPECT_NE(m.find("garbage.txt"), std::string::npos) << m;
}

TEST(CliDiff, IdenticalFilesGiveZeroAndYamlMatchesCameramodel) {
  test::TempDir dir;
  write_opencv_yaml(dir.file("c.yaml"), result_with(opencv5_camera()));
  write_mrcal_cameramodel(dir.file("c.cameramodel"), result_with(opencv5_camera()));
  nlohmann::json j = diff_json(dir.file("c.yaml"), dir.file("c.yaml"));
  EXPECT_LT(j["rms_px"].get<double>(), 1e-9);
  EXPECT_GT(j["samples"].get<int>(), 1000);
  j = diff_json(dir.file("c.yaml"), dir.file("c.cameramodel"));
  EXPECT_LT(j["max_px"].get<double>(), 1e-9);
}

TEST(CliDiff, OnePixelOfFocalLengthGivesItsExpectedDifference) {
  // Pinhole, fx changed by 1 px: x - cx = fx X / Z moves by (x - cx) / fx, nothing in y. A
  // rotation cannot absorb a change of scale (to first order it only shifts), so the RMS
  // over the whole image is that of |x - cx| / fx over the sample grid.
  test::TempDir dir;
  const CameraIntrinsics a{CameraModel::pinhole, 1280, 1024, {910.0, 905.0, 639.5, 511.5}};
  CameraIntrinsics b = a;
  b.params[0] += 1.0;
  write_opencv_yaml(dir.file("a.yaml"), result_with(a));
  write_mrcal_cameramodel(dir.file("b.cameramodel"), result_with(b));
  double sum2 = 0.0;
  int n = 0;
  for (const Eigen::Vector2d& q : image_samples(1280, 1024, 16.0)) {
    sum2 += std::pow((q.x() - 639.5) / 910.0, 2);
    ++n;
  }
  const double expected = std::sqrt(sum2 / n);  // ~0.41 px
  const nlohmann::json j = diff_json(dir.file("a.yaml"), dir.file("b.cameramodel"), " --out '" + dir.file("o") + "'");
  EXPECT_NEAR(j["rms_px"].get<double>(), expected, 0.1 * expected);
  EXPECT_GT(j["max_px"].get<double>(), 0.5);
  EXPECT_LT(j["max_px"].get<double>(), 1.0);
  EXPECT_TRUE(std::filesystem::exists(dir.file("o") + "/diff.png"));
  // Over a region: a list of pixels near the centre moves far less.
  write_text(dir.file("region.json"), "[[600, 480], [680, 480], [680, 540], [600, 540]]");
  const nlohmann::json r = diff_json(dir.file("a.yaml"), dir.file("b.cameramodel"), " --region '" + dir.file("region.json") + "'");
  EXPECT_LT(r["max_px"].get<double>(), 50.0 / 910.0);
  EXPECT_LT(r["samples"].get<int>(), 40);
}

TEST(CliDiff, BadInputIsAClearErrorWithExitOne) {
  test::TempDir dir;
  write_opencv_yaml(dir.file("c.yaml"), result_with(opencv5_camera()));
  test::CommandResult r = test::run_app("diff '" + dir.file("c.yaml") + "' '" + dir.file("missing.yaml") + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("missing.yaml"), std::string::npos) << r.err;
  write_text(dir.file("bad.json"), "[[1, 2], [3]]");
  r = test::run_app("diff '" + dir.file("c.yaml") + "' '" + dir.file("c.yaml") + "' --region '" + dir.file("bad.json") + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("point 1"), std::string::npos) << r.err;
  const CameraIntrinsics small{CameraModel::pinhole, 640, 480, {500.0, 500.0, 320.0, 240.0}};
  write_opencv_yaml(dir.file("small.yaml"), result_with(small));
  r = test::run_app("diff '" + dir.file("c.yaml") + "' '" + dir.file("small.yaml") + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("different image sizes"), std::string::npos) << r.err;
  r = test::run_app("diff '" + dir.file("c.yaml") + "'");
  EXPECT_EQ(r.exit_code, 2);
}

}  // namespace
}  // namespace circlecal
