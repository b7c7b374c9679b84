// The rig's writers (rig_io.hpp) on a hand-built RigResult of a known synthetic rig:
// stereo.yaml against OpenCV's conventions (epipolar geometry, rectification), the
// .cameramodel extrinsics read back by libmrcal and python's mrcal, report.json, and the
// rig's truth file.

#include <circlecal/calib_io.hpp>
#include <circlecal/camera_file.hpp>
#include <circlecal/error.hpp>
#include <circlecal/rig_io.hpp>
#include <circlecal/truth.hpp>

#include "test_util.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <yaml-cpp/yaml.h>

#include <fstream>
#include <random>

extern "C" {
#include <mrcal/mrcal.h>
}

namespace circlecal {
namespace {

namespace fs = std::filesystem;

CameraIntrinsics camera(CameraModel model, std::vector<double> params) {
  CameraIntrinsics c;
  c.model = model;
  c.width = 640;
  c.height = 480;
  c.params = std::move(params);
  return c;
}

RigCameraResult rig_camera(const std::string& name, const CameraIntrinsics& c, const Pose& cam_from_ref) {
  RigCameraResult r;
  r.name = name;
  r.calibration.status = CalibrationStatus::converged;
  r.calibration.converged = true;
  r.calibration.intrinsics = c;
  r.calibration.param_stddev.assign(c.params.size(), 0.01);
  r.calibration.view_used = {true, false, true};
  r.calibration.cam_from_board.resize(3);
  r.cam_from_ref = cam_from_ref;
  r.cam_from_ref_stddev = {1e-4, 2e-4, 3e-4, 1e-5, 2e-5, 3e-5};
  return r;
}

// Camera 1 ("right") 0.1 m along camera 0's +x, turned a little: the known rig.
const Pose kRightFromRef{{0.02, 0.05, -0.01}, {-0.1, 0.003, 0.002}};

RigResult make_rig(const CameraIntrinsics& a, const CameraIntrinsics& b, const Pose& left_from_ref = Pose{},
                   const Pose& right_from_ref = kRightFromRef) {
  RigResult rig;
  rig.status = CalibrationStatus::converged;
  rig.converged = true;
  rig.cameras = {rig_camera("left", a, left_from_ref), rig_camera("right", b, right_from_ref)};
  rig.ref_from_board.resize(3);
  rig.instant_used = {true, false, true};
  rig.rms_reprojection_error_px = 0.123;
  return rig;
}

const CameraIntrinsics kLeft = camera(CameraModel::opencv5, {600, 602, 321, 238, -0.2, 0.07, 0.0004, -0.0002, -0.01});
const CameraIntrinsics kRight = camera(CameraModel::opencv5, {615, 613, 316, 242, -0.18, 0.06, -0.0003, 0.0001, 0.0});

cv::Mat read_mat(const cv::FileStorage& fs, const char* key) {
  cv::Mat m;
  fs[key] >> m;
  EXPECT_FALSE(m.empty()) << key;
  return m;
}

Eigen::Matrix3d eig3(const cv::Mat& m) {
  Eigen::Matrix3d e;
  cv::cv2eigen(m, e);
  return e;
}

// Points in front of both cameras, in the reference frame.
std::vector<Eigen::Vector3d> scene_points() {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.15, 0.15), z(0.4, 1.5);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 60; ++i) pts.emplace_back(u(rng) - 0.05, u(rng), z(rng));
  return pts;
}

Eigen::Vector3d apply(const Pose& p, const Eigen::Vector3d& x) { return rotation_matrix(p.rotation_rad) * x + p.translation_m; }

class RigIo : public ::testing::Test {
 protected:
  test::TempDir dir_;
};

TEST_F(RigIo, StereoYamlIsOpenCvsStereoPair) {
  // Camera 0 not at the reference origin either: R, T must still map camera 1's frame to camera 2's.
  const Pose left_from_ref{{-0.01, 0.03, 0.02}, {0.02, -0.01, 0.005}};
  const RigResult rig = make_rig(kLeft, kRight, left_from_ref);
  const std::string path = dir_.file("stereo.yaml");
  write_stereo_yaml(path, rig);
  cv::FileStorage fs(path, cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  EXPECT_EQ(static_cast<std::string>(fs["camera_name1"]), "left");
  EXPECT_EQ(static_cast<std::string>(fs["camera_name2"]), "right");
  EXPECT_EQ(static_cast<std::string>(fs["model2"]), "opencv5");
  EXPECT_EQ(static_cast<int>(fs["image_width1"]), 640);
  EXPECT_EQ(static_cast<int>(fs["image_height2"]), 480);
  const cv::Mat M1 = read_mat(fs, "M1"), D1 = read_mat(fs, "D1"), M2 = read_mat(fs, "M2"), D2 = read_mat(fs, "D2");
  EXPECT_DOUBLE_EQ(M1.at<double>(0, 0), 600);
  EXPECT_DOUBLE_EQ(M2.at<double>(1, 2), 242);
  ASSERT_EQ(D2.total(), 5u);
  EXPECT_DOUBLE_EQ(D2.at<double>(0, 0), -0.18);
  const Eigen::Matrix3d R = eig3(read_mat(fs, "R")), E = eig3(read_mat(fs, "E")), F = eig3(read_mat(fs, "F"));
  Eigen::Vector3d T;
  cv::cv2eigen(read_mat(fs, "T"), T);
  // x2 = R x1 + T for a point's coordinates in the two cameras.
  for (const Eigen::Vector3d& x : scene_points()) {
    const Eigen::Vector3d x1 = apply(left_from_ref, x), x2 = apply(kRightFromRef, x);
    EXPECT_LT((R * x1 + T - x2).norm(), 1e-12);
  }
  Eigen::Matrix3d Tx;
  Tx << 0, -T.z(), T.y(), T.z(), 0, -T.x(), -T.y(), T.x(), 0;
  EXPECT_LT((E - Tx * R).norm(), 1e-12);
  EXPECT_LT((F - eig3(M2).inverse().transpose() * E * eig3(M1).inverse()).norm(), 1e-12 * F.norm());

  // The epipolar constraint on the cameras' own (distorted) projections, undistorted by
  // OpenCV, and the rectified rows of true correspondences.
  const cv::Mat R1 = read_mat(fs, "R1"), R2 = read_mat(fs, "R2"), P1 = read_mat(fs, "P1"), P2 = read_mat(fs, "P2");
  read_mat(fs, "Q");
  std::vector<cv::Point2d> p1, p2;
  for (const Eigen::Vector3d& x : scene_points()) {
    const auto a = project(kLeft, apply(left_from_ref, x)), b = project(kRight, apply(kRightFromRef, x));
    ASSERT_TRUE(a && b);
    p1.emplace_back(a->x(), a->y());
    p2.emplace_back(b->x(), b->y());
  }
  const cv::TermCriteria exact(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-14);
  std::vector<cv::Point2d> u1, u2, r1, r2;
  cv::undistortPoints(p1, u1, M1, D1, cv::noArray(), M1, exact);
  cv::undistortPoints(p2, u2, M2, D2, cv::noArray(), M2, exact);
  cv::undistortPoints(p1, r1, M1, D1, R1, P1, exact);
  cv::undistortPoints(p2, r2, M2, D2, R2, P2, exact);
  double worst_epipolar = 0.0, worst_row = 0.0;
  for (std::size_t i = 0; i < p1.size(); ++i) {
    const Eigen::Vector3d a(u1[i].x, u1[i].y, 1.0), b(u2[i].x, u2[i].y, 1.0);
    const Eigen::Vector3d line = F * a;  // in image 2
    worst_epipolar = std::max(worst_epipolar, std::abs(b.dot(line)) / line.head<2>().norm());
    worst_row = std::max(worst_row, std::abs(r1[i].y - r2[i].y));
  }
  EXPECT_LT(worst_epipolar, 1e-6) << "px from the epipolar line";
  EXPECT_LT(worst_row, 1e-6) << "px between rectified rows";
}

TEST_F(RigIo, StereoYamlForFisheyePairs) {
  const CameraIntrinsics a = camera(CameraModel::fisheye4, {400, 401, 320, 240, 0.05, -0.01, 0.002, -0.0005});
  const CameraIntrinsics b = camera(CameraModel::fisheye4, {410, 409, 318, 241, 0.04, -0.008, 0.001, 0.0});
  const std::string path = dir_.file("stereo.yaml");
  write_stereo_yaml(path, make_rig(a, b));
  cv::FileStorage fs(path, cv::FileStorage::READ);
  const cv::Mat M1 = read_mat(fs, "M1"), D1 = read_mat(fs, "D1"), M2 = read_mat(fs, "M2"), D2 = read_mat(fs, "D2");
  const cv::Mat R1 = read_mat(fs, "R1"), R2 = read_mat(fs, "R2"), P1 = read_mat(fs, "P1"), P2 = read_mat(fs, "P2");
  ASSERT_EQ(D1.total(), 4u);
  std::vector<cv::Point2d> p1, p2, r1, r2;
  for (const Eigen::Vector3d& x : scene_points()) {
    const auto u = project(a, x), v = project(b, apply(kRightFromRef, x));
    ASSERT_TRUE(u && v);
    p1.emplace_back(u->x(), u->y());
    p2.emplace_back(v->x(), v->y());
  }
  cv::fisheye::undistortPoints(p1, r1, M1, D1, R1, P1);
  cv::fisheye::undistortPoints(p2, r2, M2, D2, R2, P2);
  double worst = 0.0;
  for (std::size_t i = 0; i < p1.size(); ++i) worst = std::max(worst, std::abs(r1[i].y - r2[i].y));
  EXPECT_LT(worst, 1e-3) << "px between rectified rows (cv::fisheye's undistortion iterates 10 times)";
}

TEST_F(RigIo, MixedFisheyeAndPinholeHasNoRectification) {
  const CameraIntrinsics a = camera(CameraModel::fisheye4, {400, 401, 320, 240, 0.05, -0.01, 0.002, -0.0005});
  const std::string path = dir_.file("stereo.yaml");
  write_stereo_yaml(path, make_rig(a, kRight));
  cv::FileStorage fs(path, cv::FileStorage::READ);
  EXPECT_FALSE(fs["R"].empty());
  EXPECT_TRUE(fs["R1"].empty());
  EXPECT_TRUE(fs["Q"].empty());
}

TEST_F(RigIo, KalibrCamchainChainsTheCameras) {
  // Three cameras, camera 0 not at the reference origin: T_cn_cnm1 maps camN-1's frame to camN's.
  const Pose left_from_ref{{-0.01, 0.03, 0.02}, {0.02, -0.01, 0.005}};
  const CameraIntrinsics fish = camera(CameraModel::fisheye4, {400, 401, 320, 240, 0.05, -0.01, 0.002, -0.0005});
  const CameraIntrinsics plain = camera(CameraModel::opencv4, {615, 613, 316, 242, -0.18, 0.06, -0.0003, 0.0001});
  RigResult rig = make_rig(kRight, fish, left_from_ref);  // kRight: opencv5 with k3 = 0
  const Pose third_from_ref{{0.0, -0.04, 0.01}, {-0.2, 0.01, 0.0}};
  rig.cameras.push_back(rig_camera("thermal", plain, third_from_ref));
  ASSERT_TRUE(kalibr_camchain_supported(rig, nullptr));
  const std::string path = dir_.file("camchain.yaml");
  write_kalibr_camchain(path, rig);
  const YAML::Node y = YAML::LoadFile(path);
  ASSERT_TRUE(y["cam0"] && y["cam1"] && y["cam2"] && !y["cam3"]);
  EXPECT_FALSE(y["cam0"]["T_cn_cnm1"]);
  EXPECT_EQ(y["cam0"]["distortion_model"].as<std::string>(), "radtan");
  EXPECT_EQ(y["cam0"]["distortion_coeffs"].as<std::vector<double>>(),
            std::vector<double>(kRight.params.begin() + 4, kRight.params.begin() + 8));
  EXPECT_EQ(y["cam1"]["distortion_model"].as<std::string>(), "equidistant");
  EXPECT_EQ(y["cam1"]["intrinsics"].as<std::vector<double>>(), std::vector<double>(fish.params.begin(), fish.params.begin() + 4));
  EXPECT_EQ(y["cam2"]["resolution"].as<std::vector<int>>(), (std::vector<int>{640, 480}));
  EXPECT_EQ(y["cam2"]["rostopic"].as<std::string>(), "/thermal/image_raw");
  EXPECT_EQ(y["cam2"]["cam_overlaps"].as<std::vector<int>>(), std::vector<int>{1});
  const Pose from_ref[3] = {left_from_ref, kRightFromRef, third_from_ref};
  for (const Eigen::Vector3d& x : scene_points()) {
    for (int n = 1; n < 3; ++n) {
      Eigen::Matrix4d t;
      const YAML::Node rows = y["cam" + std::to_string(n)]["T_cn_cnm1"];
      ASSERT_EQ(rows.size(), 4u);
      for (int i = 0; i < 4; ++i)
        for (int k = 0; k < 4; ++k) t(i, k) = rows[i][k].as<double>();
      const Eigen::Vector3d prev = apply(from_ref[n - 1], x), mine = apply(from_ref[n], x);
      EXPECT_LT((t * prev.homogeneous() - mine.homogeneous()).norm(), 1e-12) << "cam" << n;
    }
  }
  // A lens Kalibr cannot hold: refused with the camera named, nothing written.
  rig.cameras[0].calibration.intrinsics = kLeft;  // opencv5, k3 = -0.01
  std::string why;
  EXPECT_FALSE(kalibr_camchain_supported(rig, &why));
  EXPECT_NE(why.find("'left'"), std::string::npos) << why;
  const std::string refused = dir_.file("refused.yaml");
  EXPECT_THROW(write_kalibr_camchain(refused, rig), Error);
  EXPECT_FALSE(fs::exists(refused));
}

TEST_F(RigIo, CameramodelCarriesRtCamRef) {
  const RigResult rig = make_rig(kLeft, kRight);
  const std::string path = dir_.file("camera-right.cameramodel");
  write_mrcal_cameramodel(path, rig.cameras[1].calibration, rig.cameras[1].cam_from_ref);
  mrcal_cameramodel_t* m = mrcal_read_cameramodel_file(path.c_str());
  ASSERT_NE(m, nullptr);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(m->rt_cam_ref[k], kRightFromRef.rotation_rad[k]);  // %.17g: exact
    EXPECT_EQ(m->rt_cam_ref[3 + k], kRightFromRef.translation_m[k]);
  }
  mrcal_free_cameramodel(&m);
  const CameraIntrinsics back = read_camera_file(path);
  EXPECT_EQ(back.params, kRight.params);

  // python's mrcal: the same extrinsics, and the relative pose it composes from the two
  // models is stereo.yaml's R, T.
  std::string python;
  for (const char* candidate : {"python3", "/usr/bin/python3"}) {
    const std::string probe = std::string(candidate) + " -c 'import mrcal' >/dev/null 2>&1";
    if (std::system(probe.c_str()) == 0) {
      python = candidate;
      break;
    }
  }
  if (python.empty()) GTEST_SKIP() << "Python mrcal not importable";
  const std::string left = dir_.file("camera-left.cameramodel");
  write_mrcal_cameramodel(left, rig.cameras[0].calibration, rig.cameras[0].cam_from_ref);
  const std::string out = dir_.file("py.txt");
  const std::string cmd =
      python + " -c \"import mrcal,sys; a=mrcal.cameramodel(sys.argv[1]); b=mrcal.cameramodel(sys.argv[2]); "
               "print(*b.extrinsics_rt_fromref()); "
               "rt21=mrcal.compose_rt(b.extrinsics_rt_fromref(), a.extrinsics_rt_toref()); "
               "print(*mrcal.R_from_r(rt21[:3]).ravel(), *rt21[3:])\" '" + left + "' '" + path + "' > '" + out + "'";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(out);
  double v[6];
  for (double& x : v) in >> x;
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(v[k], kRightFromRef.rotation_rad[k], 1e-15);
    EXPECT_NEAR(v[3 + k], kRightFromRef.translation_m[k], 1e-15);
  }
  write_stereo_yaml(dir_.file("stereo.yaml"), rig);
  cv::FileStorage fs(dir_.file("stereo.yaml"), cv::FileStorage::READ);
  const cv::Mat R = read_mat(fs, "R"), T = read_mat(fs, "T");
  for (int i = 0; i < 9; ++i) {
    double x = 0;
    in >> x;
    EXPECT_NEAR(x, R.at<double>(i / 3, i % 3), 1e-12);
  }
  for (int i = 0; i < 3; ++i) {
    double x = 0;
    in >> x;
    EXPECT_NEAR(x, T.at<double>(i), 1e-12);
  }
}

TEST_F(RigIo, ReportJsonHasTheRig) {
  const RigResult rig = make_rig(kLeft, kRight);
  RigReportExtras extras;
  extras.instants = {"00", "01", "02"};
  extras.image_paths = {{"l0.png", "l1.png", "l2.png"}, {"r0.png", "", "r2.png"}};
  extras.files = {{"camera-left.yaml"}, {"camera-right.yaml"}};
  const std::string path = dir_.file("report.json");
  write_rig_report_json(path, rig, extras);
  std::ifstream in(path);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["reference"], "left");
  ASSERT_EQ(j["cameras"].size(), 2u);
  const auto& right = j["cameras"][1];
  EXPECT_EQ(right["name"], "right");
  EXPECT_EQ(right["parameters"][0]["name"], "fx");
  EXPECT_EQ(right["parameters"][0]["value"].get<double>(), 615.0);
  EXPECT_EQ(right["parameters"][0]["sigma"].get<double>(), 0.01);
  EXPECT_EQ(right["cam_from_ref"]["translation_m"][0].get<double>(), -0.1);
  EXPECT_EQ(right["cam_from_ref"]["sigma"][5].get<double>(), 3e-5);
  EXPECT_NEAR(right["baseline_m"].get<double>(), kRightFromRef.translation_m.norm(), 1e-15);
  EXPECT_EQ(right["views_used"], 2);
  ASSERT_EQ(j["instants"].size(), 3u);
  EXPECT_EQ(j["instants"][1]["used"], false);
  EXPECT_TRUE(j["instants"][1]["images"]["right"].is_null());
  EXPECT_EQ(j["instants"][2]["images"]["right"], "r2.png");
  EXPECT_EQ(j["instants"][2]["seen_by"], (nlohmann::json{"left", "right"}));
  EXPECT_DOUBLE_EQ(j["rms_reprojection_error_px"].get<double>(), 0.123);
  EXPECT_FALSE(j.contains("truth"));
}

TEST_F(RigIo, RigTruthRoundTripsAndIsNotASingleCameraTruth) {
  RigTruth t;
  t.ref_from_board = {Pose{{0.1, 0.2, 0.3}, {0.01, 0.02, 0.5}}, Pose{{-0.1, 0.0, 0.2}, {0.0, 0.03, 0.6}}};
  for (const auto& [name, cam, pose] : {std::tuple{"left", kLeft, Pose{}}, std::tuple{"right", kRight, kRightFromRef}}) {
    RigCameraTruth c;
    c.name = name;
    c.cam_from_ref = pose;
    c.truth.camera = cam;
    c.truth.grid = GridSpec{{GridKind::symmetric, 3, 2}, 0.02, 0.005};
    c.truth.snr_db = 40.0;
    ViewTruth v;
    v.image = std::string(name) + "/x_01.png";
    v.dots.resize(6);
    v.dots[2].projected_center_px = {10.5, 20.25};
    c.truth.views = {v};
    c.instants = {1};
    t.cameras.push_back(c);
  }
  const std::string path = dir_.file("truth.json");
  write_rig_truth(path, t);
  const RigTruth back = read_rig_truth(path);
  ASSERT_EQ(back.cameras.size(), 2u);
  EXPECT_EQ(back.cameras[1].name, "right");
  EXPECT_EQ(back.cameras[1].cam_from_ref.translation_m, kRightFromRef.translation_m);
  EXPECT_EQ(back.cameras[1].truth.camera.params, kRight.params);
  EXPECT_EQ(back.cameras[1].instants, std::vector<int>{1});
  EXPECT_EQ(back.cameras[0].truth.views[0].dots[2].projected_center_px, Eigen::Vector2d(10.5, 20.25));
  EXPECT_EQ(back.ref_from_board[1].translation_m, t.ref_from_board[1].translation_m);
  try {
    read_truth(path);
    ADD_FAILURE() << "a rig's truth read as one camera's";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("a rig's truth"), std::string::npos) << e.what();
  }
  // An instant out of range is refused, naming the file.
  t.cameras[1].instants = {5};
  write_rig_truth(path, t);
  try {
    read_rig_truth(path);
    ADD_FAILURE() << "instant 5 of 2 accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("instant 5 out of range"), std::string::npos) << e.what();
  }
  // Today's single-camera truth files still read.
  EXPECT_NO_THROW(read_truth(std::string(CIRCLECAL_SOURCE_DIR) + "/data/demo/truth.json"));
}

}  // namespace
}  // namespace circlecal
