// `calib_circles render rig` and `calibrate` on a rig config, run as a user would: a small
// rendered stereo rig calibrated end to end against its truth, and failures that leave no
// outputs.

#include <circlecal/truth.hpp>

#include "test_util.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include <fstream>
#include <memory>

using circlecal::test::run_app;
using circlecal::test::TempDir;

namespace circlecal {
namespace {

namespace fs = std::filesystem;

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// One rendered rig shared by the tests: 2 cameras, a symmetric board (so that the cameras
// may number it differently), 8 instants of which 2 some camera does not see whole.
class RigCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<TempDir>();
    const auto r = run_app("render rig --out '" + rig() + "' --size 640x480 --views 8 --lone-views 2 --grid symmetric:7x5 "
                           "--spacing-m 0.02 --radius-m 0.006 --baseline-m 0.08 --toe-in-deg 4 --snr 40 --seed 3");
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() { dir_.reset(); }
  static std::string rig() { return dir_->file("rig"); }
  static std::unique_ptr<TempDir> dir_;
};
std::unique_ptr<TempDir> RigCli::dir_;

TEST_F(RigCli, RenderRigWritesFoldersTruthAndConfig) {
  for (const char* f : {"rig.yaml", "truth.json", "left/truth.json", "right/truth.json", "left/left_00.png", "right/right_07.png"})
    EXPECT_TRUE(fs::exists(fs::path(rig()) / f)) << f;
  const RigTruth t = read_rig_truth(rig() + "/truth.json");
  ASSERT_EQ(t.cameras.size(), 2u);
  ASSERT_EQ(t.ref_from_board.size(), 8u);
  EXPECT_EQ(t.cameras[0].cam_from_ref.translation_m.norm(), 0.0);
  // Camera 1: 0.08 m along camera 0's x, turned 4 degrees about y.
  const Pose& right = t.cameras[1].cam_from_ref;
  EXPECT_NEAR(right.rotation_rad.y(), 4.0 * M_PI / 180.0, 1e-15);
  const Eigen::Vector3d centre = -(rotation_matrix(right.rotation_rad).transpose() * right.translation_m);
  EXPECT_NEAR((centre - Eigen::Vector3d(0.08, 0, 0)).norm(), 0.0, 1e-15);
  // Each view's pose is cam_from_ref * ref_from_board of its instant.
  for (const RigCameraTruth& c : t.cameras)
    for (std::size_t v = 0; v < c.truth.views.size(); ++v) {
      const Pose& rb = t.ref_from_board[static_cast<std::size_t>(c.instants[v])];
      const Eigen::Vector3d x(0.03, 0.02, 0.0);
      const Eigen::Vector3d a = transform(c.truth.views[v].cam_from_board, x);
      const Eigen::Vector3d b = transform(c.cam_from_ref, transform(rb, x));
      EXPECT_LT((a - b).norm(), 1e-12);
    }
  // Of the 8 instants, at least 6 have the whole grid in frame in both cameras; the
  // others not in some camera (--lone-views 2).
  int whole_in_both = 0;
  for (std::size_t k = 0; k < 8; ++k) {
    bool both = true;
    for (const RigCameraTruth& c : t.cameras) {
      bool whole = false;
      for (std::size_t v = 0; v < c.instants.size(); ++v)
        if (c.instants[v] == static_cast<int>(k)) {
          whole = true;
          for (const RenderedDot& d : c.truth.views[v].dots) whole = whole && d.in_frame;
        }
      both = both && whole;
    }
    whole_in_both += both ? 1 : 0;
  }
  EXPECT_EQ(whole_in_both, 6);
}

TEST_F(RigCli, CalibratesTheRenderedRigAgainstItsTruth) {
  const std::string out = dir_->file("calib");
  const auto r = run_app("calibrate --config '" + rig() + "/rig.yaml' --out '" + out + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  for (const char* f : {"camera-left.yaml", "camera-right.yaml", "camera-left.cameramodel", "camera-right.cameramodel",
                        "camera-left-report.json", "camera-right-residuals.png", "camera-right-report.html",
                        "stereo.yaml", "report.json"})
    EXPECT_TRUE(fs::exists(fs::path(out) / f)) << f;
  const RigTruth t = read_rig_truth(rig() + "/truth.json");
  const Pose& truth = t.cameras[1].cam_from_ref;

  // The baseline and the relative pose from stereo.yaml (x2 = R x1 + T; camera 0 is the reference).
  cv::FileStorage fs(out + "/stereo.yaml", cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat Rcv, Tcv;
  fs["R"] >> Rcv;
  fs["T"] >> Tcv;
  Eigen::Matrix3d R;
  Eigen::Vector3d T;
  cv::cv2eigen(Rcv, R);
  cv::cv2eigen(Tcv, T);
  const double baseline_error_m = std::abs(T.norm() - truth.translation_m.norm());
  const double rotation_error_deg =
      Eigen::AngleAxisd(R * rotation_matrix(truth.rotation_rad).transpose()).angle() * 180.0 / M_PI;
  const double translation_error_m = (T - truth.translation_m).norm();
  std::printf("rig: baseline %.6f m (true %.6f), error %.2e m; rotation error %.2e deg; translation error %.2e m\n",
              T.norm(), truth.translation_m.norm(), baseline_error_m, rotation_error_deg, translation_error_m);
  // 40 dB, 8 instants of a 7x5 board at 0.2-0.5 m: a tenth of a millimetre, a hundredth of a degree.
  EXPECT_LT(baseline_error_m, 1e-4);
  EXPECT_LT(translation_error_m, 2e-4);
  EXPECT_LT(rotation_error_deg, 0.01);

  // report.json: the same pose, the truth figures, the instants.
  std::ifstream in(out + "/report.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["status"], "converged");
  ASSERT_EQ(j["cameras"].size(), 2u);
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(j["cameras"][1]["cam_from_ref"]["translation_m"][k].get<double>(), T[k], 1e-12);
  EXPECT_NEAR(j["truth"]["cameras"][1]["true_baseline_m"].get<double>(), 0.08, 1e-12);
  EXPECT_EQ(j["instants"].size(), 8u);
  EXPECT_LT(j["rms_reprojection_error_px"].get<double>(), 0.1);
  // The printed summary names the truth's figures too.
  EXPECT_NE(r.out.find("against the truth: baseline"), std::string::npos) << r.out;
}

TEST_F(RigCli, AFailedRigLeavesThePreviousOutputs) {
  // Only 2 of the right camera's images: too few views for it; the outputs stay as they were.
  const std::string bad = dir_->file("bad");
  fs::create_directories(bad + "/right");
  for (const char* f : {"right_01.png", "right_02.png"}) fs::copy_file(rig() + "/right/" + f, bad + "/right/" + f);
  const std::string out = dir_->file("bad_out");
  fs::create_directories(out);
  std::ofstream(out + "/report.json") << "previous\n";
  std::ofstream(bad + "/rig.yaml") << "cameras:\n"
                                      "  - {name: left, images: \"" << rig() << "/left/*.png\", camera: {model: opencv5}}\n"
                                      "  - {name: right, images: \"right/*.png\", camera: {model: opencv5}}\n"
                                      "pair_by: stem\n"
                                      "grid: {kind: symmetric, cols: 7, rows: 5, spacing_m: 0.02, radius_m: 0.006}\n"
                                      "output: " << out << "\n";
  const auto r = run_app("calibrate --config '" + bad + "/rig.yaml'");
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.err.find("rig calibration failed"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(out + "/report.json"), "previous\n");
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(out)) left.push_back(e.path().filename().string());
  EXPECT_EQ(left, std::vector<std::string>{"report.json"}) << "staged files left behind";

  // pair_by: order with different counts: the config's line, no output directory.
  const std::string out2 = dir_->file("never");
  std::ofstream(bad + "/order.yaml") << "cameras:\n"
                                        "  - {name: left, images: \"" << rig() << "/left/*.png\", camera: {model: opencv5}}\n"
                                        "  - {name: right, images: \"right/*.png\", camera: {model: opencv5}}\n"
                                        "grid: {kind: symmetric, cols: 7, rows: 5, spacing_m: 0.02, radius_m: 0.006}\n"
                                        "output: " << out2 << "\n";
  const auto o = run_app("calibrate --config '" + bad + "/order.yaml'");
  EXPECT_EQ(o.exit_code, 1);
  EXPECT_NE(o.err.find(bad + "/order.yaml:3:27: cameras[1].images: 2 images for camera 'right', but camera 'left' "
                             "(cameras[0]) has 8"),
            std::string::npos)
      << o.err;
  EXPECT_FALSE(fs::exists(out2));
  // Commands other than calibrate refuse a rig config clearly.
  const auto c = run_app("compare --config '" + rig() + "/rig.yaml' --out '" + dir_->file("cmp") + "'");
  EXPECT_EQ(c.exit_code, 1);
  EXPECT_NE(c.err.find("only `calibrate` runs a rig"), std::string::npos) << c.err;
}

TEST(RigCliUsage, RenderRigRejectsBadNames) {
  TempDir dir;
  const auto r = run_app("render rig --out '" + dir.file("x") + "' --names left,left --views 3");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--names"), std::string::npos) << r.err;
  const auto one = run_app("render rig --out '" + dir.file("x") + "' --names solo --views 3");
  EXPECT_EQ(one.exit_code, 2);
  EXPECT_NE(one.err.find("at least 2 cameras"), std::string::npos) << one.err;
}

}  // namespace
}  // namespace circlecal
