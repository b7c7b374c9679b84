// Undistortion: images of a known strongly distorting lens (our renderer) remapped to the
// pinhole camera show the grid's rows and columns straight; the maps agree with OpenCV's;
// alpha; camera files of every form; bad input.
#include <circlecal/calib_io.hpp>
#include <circlecal/camera_file.hpp>
#include <circlecal/error.hpp>
#include <circlecal/grid_detect.hpp>
#include <circlecal/image_io.hpp>
#include <circlecal/projection_diff.hpp>
#include <circlecal/synth.hpp>
#include <circlecal/undistort.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <Eigen/Eigenvalues>
#include <fstream>
#include <random>

using namespace circlecal;
using circlecal::test::run_app;
using circlecal::test::TempDir;
namespace fs = std::filesystem;

namespace {

constexpr double kStraightPx = 0.05;  // RMS distance of a row's or column's dots from its line

// 17% radial displacement at the image corners.
CameraIntrinsics distorting_camera() {
  return {CameraModel::opencv5, 640, 480, {500.0, 498.0, 321.3, 238.2, -0.35, 0.15, 1e-3, -5e-4, -0.03}};
}

const GridSpec kGrid{GridKind::symmetric, 9, 7, 0.03, 0.008};

// Fronto-parallel views (circles stay circles under a pinhole camera, so their centres lie
// exactly on the board's straight lines once the lens is undone): one centred, one rolled
// and shifted.
std::vector<Pose> frontal_poses() {
  Pose a;
  a.translation_m = {-0.12, -0.09, 0.25};
  Pose b;
  b.rotation_rad = {0.0, 0.0, 0.3};
  b.translation_m = {-0.09, -0.12, 0.27};
  return {a, b};
}

// The largest RMS distance of the grid's rows and columns from their own fitted lines.
double worst_line_rms(const std::vector<Eigen::Vector2d>& p, const GridSpec& g) {
  auto rms = [](const std::vector<Eigen::Vector2d>& q) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& x : q) mean += x / static_cast<double>(q.size());
    Eigen::Matrix2d s = Eigen::Matrix2d::Zero();
    for (const auto& x : q) s += (x - mean) * (x - mean).transpose();
    return std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(s).eigenvalues()(0) / q.size());
  };
  double worst = 0.0;
  for (int i = 0; i < g.rows; ++i) {
    std::vector<Eigen::Vector2d> row;
    for (int j = 0; j < g.cols; ++j) row.push_back(p[static_cast<std::size_t>(i * g.cols + j)]);
    worst = std::max(worst, rms(row));
  }
  for (int j = 0; j < g.cols; ++j) {
    std::vector<Eigen::Vector2d> col;
    for (int i = 0; i < g.rows; ++i) col.push_back(p[static_cast<std::size_t>(i * g.cols + j)]);
    worst = std::max(worst, rms(col));
  }
  return worst;
}

double worst_line_rms_in(const GrayImage& image) {
  const GridObservation obs = detect_grid(image, kGrid, GridDetectOptions{});
  EXPECT_TRUE(obs.found()) << obs.message;
  return obs.found() ? worst_line_rms(obs.points_px, kGrid) : 1e9;
}

CalibrationResult as_result(const CameraIntrinsics& c) {
  CalibrationResult r;
  r.status = CalibrationStatus::converged;
  r.intrinsics = c;
  return r;
}

// Renders the views into dir/view_K.png; returns their paths.
std::vector<std::string> render_views(const TempDir& dir, const CameraIntrinsics& camera) {
  std::vector<std::string> paths;
  for (const Pose& pose : frontal_poses()) {
    const RenderedView v = render_grid_view(camera, pose, kGrid, ViewRenderOptions{});
    EXPECT_EQ(v.dots.size(), static_cast<std::size_t>(kGrid.num_points()));
    paths.push_back(dir.file("view_" + std::to_string(paths.size()) + ".png"));
    write_png(paths.back(), v.image, SampleDepth::u8);
  }
  return paths;
}

cv::Mat as_mat(const std::vector<float>& v, const UndistortMaps& m) {
  return cv::Mat(m.height, m.width, CV_32FC1, const_cast<float*>(v.data())).clone();
}

}  // namespace

TEST(Undistort, RowsAndColumnsOfTheGridBecomeStraight) {
  TempDir dir;
  const CameraIntrinsics camera = distorting_camera();
  const std::vector<std::string> views = render_views(dir, camera);
  const UndistortResult u = undistort_maps(camera, UndistortOptions{});
  ASSERT_TRUE(u.ok()) << u.message;
  EXPECT_EQ(u.maps.failed_border_samples, 0);
  for (const std::string& view : views) {
    SCOPED_TRACE(view);
    const std::string out = dir.file("u_" + fs::path(view).filename().string());
    undistort_image_file(view, out, u.maps);
    const double distorted = worst_line_rms_in(read_image(view));
    const double straight = worst_line_rms_in(read_image(out));
    std::printf("%s: worst row/column RMS from its line: distorted %.3f px, undistorted %.4f px\n",
                fs::path(view).filename().c_str(), distorted, straight);
    EXPECT_LT(straight, kStraightPx);
    EXPECT_GT(distorted, 40.0 * kStraightPx);  // the lens bends them by px
  }
}

TEST(Undistort, MapsAgreeWithOpenCvForOpenCvAndFisheyeModels) {
  const CameraIntrinsics pinhole_like = distorting_camera();
  const CameraIntrinsics fisheye{CameraModel::fisheye4, 640, 480, {300.0, 301.0, 318.0, 242.0, 0.05, -0.02, 0.004, -0.001}};
  for (const CameraIntrinsics& c : {pinhole_like, fisheye}) {
    SCOPED_TRACE(to_string(c.model));
    for (double alpha : {0.0, 0.5, 1.0}) {
      UndistortOptions o;
      o.alpha = alpha;
      const UndistortResult u = undistort_maps(c, o);
      ASSERT_TRUE(u.ok()) << u.message;
      const std::vector<double>& k = u.maps.undistorted.params;
      const cv::Mat K = (cv::Mat_<double>(3, 3) << c.params[0], 0, c.params[2], 0, c.params[1], c.params[3], 0, 0, 1);
      const cv::Mat Knew = (cv::Mat_<double>(3, 3) << k[0], 0, k[2], 0, k[1], k[3], 0, 0, 1);
      const cv::Mat D(1, static_cast<int>(c.params.size() - 4), CV_64F, const_cast<double*>(c.params.data() + 4));
      cv::Mat mx, my;
      if (c.model == CameraModel::fisheye4)
        cv::fisheye::initUndistortRectifyMap(K, D, cv::Mat::eye(3, 3, CV_64F), Knew, cv::Size(c.width, c.height), CV_32FC1,
                                             mx, my);
      else
        cv::initUndistortRectifyMap(K, D, cv::Mat::eye(3, 3, CV_64F), Knew, cv::Size(c.width, c.height), CV_32FC1, mx, my);
      const cv::Mat ox = as_mat(u.maps.map_x, u.maps), oy = as_mat(u.maps.map_y, u.maps);
      double worst = 0.0;
      int compared = 0;
      for (int y = 0; y < c.height; ++y)
        for (int x = 0; x < c.width; ++x) {
          const float sx = ox.at<float>(y, x), sy = oy.at<float>(y, x);
          if (sx < -1 || sy < -1 || sx > c.width || sy > c.height) continue;  // outside the source
          worst = std::max({worst, std::abs(double(sx) - mx.at<float>(y, x)), std::abs(double(sy) - my.at<float>(y, x))});
          ++compared;
        }
      EXPECT_GT(compared, c.width * c.height / 4);
      EXPECT_LT(worst, 2e-3) << "alpha " << alpha;  // float maps
    }
  }
}

TEST(Undistort, AlphaZeroKeepsOnlyValidPixelsAndAlphaOneEverySourcePixel) {
  const CameraIntrinsics c = distorting_camera();
  UndistortOptions zero, one;
  one.alpha = 1.0;
  const UndistortResult a0 = undistort_maps(c, zero), a1 = undistort_maps(c, one);
  ASSERT_TRUE(a0.ok() && a1.ok());
  // alpha 0: every output pixel samples inside the source image, and the rectangle is tight
  // (some output pixel samples the source's left edge).
  float min_x = 1e9f, max_x = -1e9f, min_y = 1e9f, max_y = -1e9f;
  for (std::size_t k = 0; k < a0.maps.map_x.size(); ++k) {
    min_x = std::min(min_x, a0.maps.map_x[k]), max_x = std::max(max_x, a0.maps.map_x[k]);
    min_y = std::min(min_y, a0.maps.map_y[k]), max_y = std::max(max_y, a0.maps.map_y[k]);
  }
  EXPECT_GE(min_x, -1e-3);
  EXPECT_GE(min_y, -1e-3);
  EXPECT_LE(max_x, c.width - 1 + 1e-3);
  EXPECT_LE(max_y, c.height - 1 + 1e-3);
  EXPECT_LT(min_x, 0.01);
  // alpha 1: every source border pixel lands inside the output image, and some on its edge.
  const std::vector<double>& k = a1.maps.undistorted.params;
  double lo = 1e9;
  for (int v = 0; v < c.height; v += 7)
    for (int u : {0, c.width - 1}) {
      const auto ray = unproject(c, Eigen::Vector2d(u, v));
      ASSERT_TRUE(ray);
      const double x = k[0] * ray->x() / ray->z() + k[2], y = k[1] * ray->y() / ray->z() + k[3];
      EXPECT_GE(x, -1e-6);
      EXPECT_LE(x, c.width - 1 + 1e-6);
      EXPECT_GE(y, -1e-6);
      EXPECT_LE(y, c.height - 1 + 1e-6);
      lo = std::min(lo, x);
    }
  EXPECT_LT(lo, 0.5);
  // As cv::getOptimalNewCameraMatrix on a mild lens, to 0.5%: OpenCV samples a 9x9 grid
  // from 0 to W and H (one pixel beyond the last pixel centres), we every border pixel.
  const CameraIntrinsics mild{CameraModel::opencv5, 640, 480, {500.0, 500.0, 319.5, 239.5, -0.08, 0.01, 0.0, 0.0, 0.0}};
  const cv::Mat K = (cv::Mat_<double>(3, 3) << 500, 0, 319.5, 0, 500, 239.5, 0, 0, 1);
  const cv::Mat D = (cv::Mat_<double>(1, 5) << -0.08, 0.01, 0.0, 0.0, 0.0);
  for (double alpha : {0.0, 1.0}) {
    UndistortOptions o;
    o.alpha = alpha;
    const std::vector<double> ours = undistort_maps(mild, o).maps.undistorted.params;
    const cv::Mat theirs = cv::getOptimalNewCameraMatrix(K, D, cv::Size(640, 480), alpha);
    EXPECT_NEAR(ours[0], theirs.at<double>(0, 0), 0.005 * ours[0]) << "alpha " << alpha;
    EXPECT_NEAR(ours[1], theirs.at<double>(1, 1), 0.005 * ours[1]) << "alpha " << alpha;
    EXPECT_NEAR(ours[2], theirs.at<double>(0, 2), 1.0) << "alpha " << alpha;
    EXPECT_NEAR(ours[3], theirs.at<double>(1, 2), 1.0) << "alpha " << alpha;
  }
  UndistortOptions bad;
  bad.alpha = 1.5;
  EXPECT_EQ(undistort_maps(c, bad).status, UndistortStatus::invalid_input);
}

TEST(CameraFile, OurYamlRosCameraInfoAndMrcalGiveTheSameCamera) {
  TempDir dir;
  for (const CameraIntrinsics& c :
       {distorting_camera(), CameraIntrinsics{CameraModel::opencv8, 800, 600, {610, 612, 401, 299, -0.2, 0.05, 1e-3, 2e-4, 0.01, 0.1, -0.02, 0.003}},
        CameraIntrinsics{CameraModel::fisheye4, 800, 600, {300, 301, 400, 300, 0.05, -0.02, 0.004, -0.001}},
        CameraIntrinsics{CameraModel::pinhole, 320, 240, {250, 251, 160, 120}},
        CameraIntrinsics{CameraModel::opencv4, 320, 240, {250, 251, 160, 120, -0.1, 0.02, 1e-3, -1e-3}}}) {
    SCOPED_TRACE(to_string(c.model));
    const CalibrationResult r = as_result(c);
    write_opencv_yaml(dir.file("camera.yaml"), r);
    write_ros_camera_info(dir.file("camera_info.yaml"), r);
    std::vector<std::string> files = {dir.file("camera.yaml"), dir.file("camera_info.yaml")};
    if (c.model != CameraModel::fisheye4) {
      write_mrcal_cameramodel(dir.file("camera.cameramodel"), r);
      files.push_back(dir.file("camera.cameramodel"));
    }
    for (const std::string& f : files) {
      SCOPED_TRACE(f);
      const CameraIntrinsics back = read_camera_file(f);
      EXPECT_EQ(back.width, c.width);
      EXPECT_EQ(back.height, c.height);
      // ROS's plumb_bob has 5 coefficients: opencv4 comes back as opencv5 with k3 = 0.
      std::vector<double> expected = c.params;
      CameraModel model = c.model;
      if (c.model == CameraModel::opencv4 && f.find("camera_info") != std::string::npos) {
        model = CameraModel::opencv5;
        expected.push_back(0.0);
      }
      EXPECT_EQ(back.model, model);
      ASSERT_EQ(back.params.size(), expected.size());
      for (std::size_t i = 0; i < expected.size(); ++i) EXPECT_DOUBLE_EQ(back.params[i], expected[i]) << i;
    }
  }
}

TEST(CameraFile, MalformedFilesAreNamedWithLineAndKey) {
  TempDir dir;
  auto expect_error = [&](const std::string& name, const std::string& text, const std::string& message) {
    const std::string path = dir.file(name);
    std::ofstream(path) << text;
    try {
      read_camera_file(path);
      ADD_FAILURE() << "no error for " << name;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  };
  expect_error("syntax.yaml", "image_width: 640\nimage_height: 480\ncamera_matrix: [1, 2\n", ":4:1: YAML syntax error");
  expect_error("nine.yaml",
               "image_width: 640\nimage_height: 480\ncamera_matrix: [500, 0, 320, 0, 500, 240, 0, 0]\n"
               "distortion_coefficients: [0, 0, 0, 0, 0]\n",
               ":3:16: camera_matrix: expected 3x3 = 9 numbers, got 8");
  expect_error("width.yaml", "image_width: -4\n", ":1:14: image_width: expected an integer in [1, 1000000], got '-4'");
  expect_error("missing.yaml", "image_width: 640\nimage_height: 480\n", ":1:1: camera_matrix: missing required key");
  expect_error("rows.yaml",
               "image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 3, cols: 3, data: [500, 0, 320, 0, 500, 240, 0, 0, 1]}\n"
               "distortion_coefficients: {rows: 1, cols: 4, data: [0.1, 0, 0, 0, 0]}\n",
               ":4:51: distortion_coefficients.data: expected rows x cols = 4 numbers, got 5");
  expect_error("ros.yaml",
               "image_width: 640\nimage_height: 480\ncamera_matrix: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n"
               "distortion_model: fisheye\ndistortion_coefficients: [0, 0, 0, 0]\n",
               ":4:19: distortion_model: expected plumb_bob, rational_polynomial or equidistant, got 'fisheye'");
  expect_error("model.yaml",
               "model: opencv5\nimage_width: 640\nimage_height: 480\ncamera_matrix: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n"
               "distortion_coefficients: [0.1, 0, 0, 0]\n",
               ":5:26: distortion_coefficients: model opencv5 takes 5 coefficients, got 4 coefficients");
  expect_error("empty.yaml", "", "the file is empty");
  try {
    read_camera_file(dir.file("absent.yaml"));
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "cannot read camera file '" + dir.file("absent.yaml") + "': no such file");
  }
  expect_error("bad.cameramodel", "{ 'lensmodel': 'LENSMODEL_OPENCV5', 'intrinsics': [1,2,3] }", "not a valid mrcal .cameramodel");
  expect_error("splined.cameramodel",
               "{ 'lensmodel': 'LENSMODEL_STEREOGRAPHIC', 'intrinsics': [500, 500, 320, 240], "
               "'extrinsics': [0,0,0,0,0,0], 'imagersize': [640, 480] }",
               "lens model LENSMODEL_STEREOGRAPHIC is not supported");
}

TEST(CameraFile, AnyTextIsACameraOrALocatedError) {
  // Nasty documents, then seeded random mutations of a valid camera.yaml: each parses to
  // a valid camera or throws circlecal::Error starting with the file name; never anything else.
  const std::string name = "fuzzed.yaml";
  const std::string good =
      "%YAML:1.0\n---\nmodel: opencv5\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
      "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n"
      "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
      "   data: [ -0.2, 0.05, 0.001, -0.001, 0.01 ]\n";
  ASSERT_NO_THROW(parse_camera_yaml(good, name));
  std::vector<std::string> inputs = {
      std::string(200000, '['), std::string("\x89PNG\r\n\x1a\n\0\0", 10), "camera_matrix: &a [*a]\n",
      "image_width: 640\nimage_height: 480\ncamera_matrix: &a [1, *a]\ndistortion_coefficients: []\n",
      "image_width: 99999999999999999999\n", "image_width: 640\nimage_height: 480\ncamera_matrix: [.nan, 0, 1, 0, 1, 1, 0, 0, 1]\n",
      "image_width: 640\nimage_height: 480\ncamera_matrix: [1e999, 0, 1, 0, 1, 1, 0, 0, 1]\ndistortion_coefficients: []\n",
      "image_width: 640\nimage_height: 480\ncamera_matrix: [-5, 0, 1, 0, 1, 1, 0, 0, 1]\ndistortion_coefficients: []\n",
      "- a\n- b\n", "\t\n", "[[[[1]]]]"};
  std::mt19937_64 rng(14);
  for (int k = 0; k < 3000; ++k) {
    std::string t = good;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits && !t.empty(); ++e) {
      const std::size_t at = rng() % t.size();
      const char c = "[]{}:,-#&*!'\"\n 0123456789.eE+x\t"[rng() % 31];
      switch (rng() % 3) {
        case 0: t[at] = c; break;
        case 1: t.insert(at, 1, c); break;
        default: t.erase(at, 1);
      }
    }
    inputs.push_back(t);
  }
  int cameras = 0;
  for (const std::string& text : inputs) {
    try {
      std::string why;
      EXPECT_TRUE(parse_camera_yaml(text, name).IsValid(&why)) << why << "\n" << text;
      ++cameras;
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()).rfind(name, 0), 0u) << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not a circlecal::Error: " << e.what() << "\n" << text.substr(0, 300);
    }
  }
  EXPECT_GT(cameras, 100);  // the mutations also keep many documents valid
}

TEST(CliUndistort, WritesStraightImagesInTheirFormatWithMapsAndTheNewCamera) {
  TempDir dir;
  const CameraIntrinsics camera = distorting_camera();
  const std::vector<std::string> views = render_views(dir, camera);
  write_opencv_yaml(dir.file("camera.yaml"), as_result(camera));
  write_ros_camera_info(dir.file("camera_info.yaml"), as_result(camera));
  write_mrcal_cameramodel(dir.file("camera.cameramodel"), as_result(camera));
  // A colour JPEG of the first view: written back as a colour JPEG.
  cv::Mat grey = cv::imread(views[0], cv::IMREAD_GRAYSCALE), colour;
  cv::cvtColor(grey, colour, cv::COLOR_GRAY2BGR);
  ASSERT_TRUE(cv::imwrite(dir.file("colour.jpg"), colour));

  const std::string images = " '" + views[0] + "' '" + views[1] + "' '" + dir.file("colour.jpg") + "'";
  const auto r = run_app("undistort --camera '" + dir.file("camera.yaml") + "' --alpha 0.25 --maps --out '" +
                         dir.file("out") + "'" + images);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("undistorted 3 images"), std::string::npos) << r.out;
  std::vector<std::string> written;
  for (const auto& e : fs::directory_iterator(dir.file("out"))) written.push_back(e.path().filename().string());
  std::sort(written.begin(), written.end());
  EXPECT_EQ(written, (std::vector<std::string>{"camera_undistorted.yaml", "colour.jpg", "map_x.tiff", "map_y.tiff",
                                               "view_0.png", "view_1.png"}));
  UndistortOptions o;
  o.alpha = 0.25;
  const UndistortResult u = undistort_maps(camera, o);
  ASSERT_TRUE(u.ok());
  for (int v = 0; v < 2; ++v) EXPECT_LT(worst_line_rms_in(read_image(dir.file("out/view_" + std::to_string(v) + ".png"))), kStraightPx);
  const cv::Mat jpg = cv::imread(dir.file("out/colour.jpg"), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(jpg.channels(), 3);
  EXPECT_EQ(jpg.cols, camera.width);
  // The maps, as written, are the library's.
  const cv::Mat mx = cv::imread(dir.file("out/map_x.tiff"), cv::IMREAD_UNCHANGED);
  const cv::Mat my = cv::imread(dir.file("out/map_y.tiff"), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(mx.type(), CV_32FC1);
  ASSERT_EQ(my.type(), CV_32FC1);
  EXPECT_EQ(cv::norm(mx, as_mat(u.maps.map_x, u.maps), cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(my, as_mat(u.maps.map_y, u.maps), cv::NORM_INF), 0.0);
  // The new camera reads back as the pinhole camera of the undistorted images.
  const CameraIntrinsics pinhole = read_camera_file(dir.file("out/camera_undistorted.yaml"));
  EXPECT_EQ(pinhole.model, CameraModel::pinhole);
  for (int i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(pinhole.params[static_cast<std::size_t>(i)], u.maps.undistorted.params[static_cast<std::size_t>(i)]);

  // The same camera from camera_info.yaml and camera.cameramodel: byte-identical images.
  for (const char* file : {"camera_info.yaml", "camera.cameramodel"}) {
    const std::string out = dir.file(std::string("out_") + file);
    const auto again = run_app("undistort --camera '" + dir.file(file) + "' --alpha 0.25 --out '" + out + "'" + images);
    ASSERT_EQ(again.exit_code, 0) << again.err;
    for (const char* name : {"view_0.png", "view_1.png"}) {
      std::ifstream a(dir.file(std::string("out/") + name), std::ios::binary), b(out + "/" + name, std::ios::binary);
      const std::string sa((std::istreambuf_iterator<char>(a)), {}), sb((std::istreambuf_iterator<char>(b)), {});
      EXPECT_TRUE(!sa.empty() && sa == sb) << file << " " << name;
    }
  }
}

TEST(CliUndistort, BadInputIsNamedAndNothingIsWritten) {
  TempDir dir;
  const CameraIntrinsics camera = distorting_camera();
  const std::vector<std::string> views = render_views(dir, camera);
  write_opencv_yaml(dir.file("camera.yaml"), as_result(camera));
  std::ofstream(dir.file("broken.yaml")) << "%YAML:1.0\n---\nimage_width: 640\nimage_height: [480\n";
  std::ofstream(dir.file("corrupt.png")) << "\x89PNG\r\n\x1a\n garbage";
  write_png(dir.file("small.png"), GrayImage(320, 240, 100.0f), SampleDepth::u8);
  const std::string out = dir.file("out");
  const std::string good = " '" + views[0] + "'";
  const std::string cam = " --camera '" + dir.file("camera.yaml") + "'";
  const struct {
    std::string args;
    int exit_code;
    std::string message;
  } cases[] = {
      {" --camera '" + dir.file("nope.yaml") + "'" + good, 1, "cannot read camera file '" + dir.file("nope.yaml") + "': no such file"},
      {" --camera '" + dir.file("broken.yaml") + "'" + good, 1, dir.file("broken.yaml") + ":5:1: YAML syntax error"},
      {cam + good + " '" + dir.file("corrupt.png") + "'", 1, "cannot read image '" + dir.file("corrupt.png") + "'"},
      {cam + good + " '" + dir.file("missing.png") + "'", 1, "cannot read image '" + dir.file("missing.png") + "': no such file"},
      {cam + good + " '" + dir.file("small.png") + "'", 1, "is 320x240, the camera's images are 640x480"},
      {cam + " --alpha 1.5" + good, 2, "--alpha"},
      {cam + " --alpha -0.1" + good, 2, "--alpha"},
      {cam + good + " '" + views[0] + "'", 1, "would be written twice"},
  };
  for (const auto& c : cases) {
    const auto r = run_app("undistort --out '" + out + "'" + c.args);
    EXPECT_EQ(r.exit_code, c.exit_code) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.args;  // not even the directory
  }
  // --out beside the inputs: refused before anything is read or written.
  const auto self = run_app("undistort" + cam + " --out '" + dir.path().string() + "'" + good);
  EXPECT_EQ(self.exit_code, 1);
  EXPECT_NE(self.err.find("would overwrite the input '" + views[0] + "'"), std::string::npos) << self.err;
  // An output directory that already holds a previous result keeps it when a run fails.
  fs::create_directories(out);
  std::ofstream(out + "/view_0.png") << "previous";
  const auto failed = run_app("undistort --out '" + out + "'" + cam + good + " '" + dir.file("corrupt.png") + "'");
  EXPECT_EQ(failed.exit_code, 1);
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(out)) left.push_back(e.path().filename().string());
  EXPECT_EQ(left, std::vector<std::string>{"view_0.png"});
  std::ifstream prev(out + "/view_0.png");
  std::string text;
  prev >> text;
  EXPECT_EQ(text, "previous");
}
