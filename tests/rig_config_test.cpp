// Rig configs (cameras:, pair_by): parsing, the errors with file:line:col, pairing images into instants.

#include <circlecal/config.hpp>
#include <circlecal/error.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

namespace circlecal {
namespace {

const char* const kFile = "/cfg/rig.yaml";

const char* const kRig =
    "cameras:\n"                                                                     // 1
    "  - name: left\n"                                                               // 2
    "    images: \"left/*.png\"\n"                                                   // 3
    "    camera: {model: opencv5, fix: [k3]}\n"                                      // 4
    "    polarity: light\n"                                                          // 5
    "  - {name: right, images: [\"right/*.png\"], camera: {model: fisheye4}}\n"     // 6
    "grid: {kind: symmetric, cols: 7, rows: 5, spacing_m: 0.02, radius_m: 0.006}\n"  // 7
    "polarity: dark\n"                                                               // 8
    "output: out\n"                                                                  // 9
    "loss: {kind: huber, scale_px: 1.5}\n"                                           // 10
    "max_iterations: 40\n"                                                           // 11
    "pair_by: stem\n";                                                               // 12

std::string error_of(const std::string& text) {
  try {
    parse_config(text, kFile);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

std::string replaced(const std::string& from, const std::string& to) {
  std::string s = kRig;
  const std::size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

#define EXPECT_ERROR_HAS(text, substring)                                                   \
  do {                                                                                      \
    const std::string msg_ = error_of(text);                                                \
    EXPECT_NE(msg_.find(substring), std::string::npos) << "message: '" << msg_ << "'\nexpected: " << (substring); \
  } while (0)

TEST(RigConfig, ParsesCamerasAndSharesTheRest) {
  const RunConfig c = parse_config(kRig, kFile);
  ASSERT_TRUE(c.is_rig());
  EXPECT_TRUE(c.images.empty());
  ASSERT_EQ(c.cameras.size(), 2u);
  EXPECT_EQ(c.cameras[0].name, "left");
  EXPECT_EQ(c.cameras[0].images, std::vector<std::string>{"/cfg/left/*.png"});
  EXPECT_EQ(c.cameras[0].images_at, "/cfg/rig.yaml:3:13");
  EXPECT_EQ(c.cameras[0].polarity, Polarity::light);      // its own
  EXPECT_EQ(c.cameras[1].polarity, Polarity::dark);       // the top level's
  EXPECT_EQ(c.cameras[0].calibration.model, CameraModel::opencv5);
  EXPECT_TRUE(c.cameras[0].calibration.fix_k3);
  EXPECT_EQ(c.cameras[1].calibration.model, CameraModel::fisheye4);
  EXPECT_FALSE(c.cameras[1].calibration.fix_k3);
  for (const RigCameraConfig& cam : c.cameras) {
    EXPECT_EQ(cam.calibration.loss, RobustLoss::huber);  // shared
    EXPECT_DOUBLE_EQ(cam.calibration.loss_scale_px, 1.5);
  }
  EXPECT_EQ(c.calibration.max_iterations, 40);
  EXPECT_EQ(c.pair_by, RigPairing::stem);
  EXPECT_EQ(c.grid.cols, 7);
  EXPECT_EQ(c.output_dir, "/cfg/out");
  // pair_by defaults to order.
  EXPECT_EQ(parse_config(replaced("pair_by: stem\n", ""), kFile).pair_by, RigPairing::order);
}

TEST(RigConfig, ErrorsNameTheLineAndKey) {
  // images or camera beside cameras
  EXPECT_ERROR_HAS(std::string(kRig) + "images: a.png\n", "/cfg/rig.yaml:13:9: images: a rig config gives its images");
  EXPECT_ERROR_HAS(std::string(kRig) + "camera: {model: opencv5}\n", "/cfg/rig.yaml:13:9: camera: a rig config");
  // one camera only
  EXPECT_ERROR_HAS(replaced("  - {name: right, images: [\"right/*.png\"], camera: {model: fisheye4}}\n", ""),
                   "/cfg/rig.yaml:2:3: cameras: expected a list of at least 2 cameras");
  // duplicate names
  EXPECT_ERROR_HAS(replaced("name: right", "name: left"),
                   "/cfg/rig.yaml:6:12: cameras[1].name: camera name 'left' is already used by cameras[0]");
  // names unusable in file names
  EXPECT_ERROR_HAS(replaced("name: right", "name: \"a/b\""), "/cfg/rig.yaml:6:12: cameras[1].name: expected a name usable");
  EXPECT_ERROR_HAS(replaced("name: right", "name: .hidden"), "cameras[1].name: expected a name usable");
  // bad pair_by
  EXPECT_ERROR_HAS(replaced("pair_by: stem", "pair_by: name"),
                   "/cfg/rig.yaml:12:10: pair_by: expected one of order, stem, got 'name'");
  // a missing key of a camera, an unknown one
  EXPECT_ERROR_HAS(replaced(", camera: {model: fisheye4}", ""), "/cfg/rig.yaml:6:5: cameras[1].camera: missing required key");
  EXPECT_ERROR_HAS(replaced("polarity: light", "polarty: light"), "/cfg/rig.yaml:5:5: cameras[0].polarty: unknown key");
  // its lens keys are located under cameras[i].camera
  EXPECT_ERROR_HAS(replaced("fix: [k3]", "fix: [k9]"), "/cfg/rig.yaml:4:36: cameras[0].camera.fix[0]: expected one of");
  EXPECT_ERROR_HAS(replaced("model: fisheye4", "model: fisheye5"), "/cfg/rig.yaml:6:60: cameras[1].camera.model");
  EXPECT_ERROR_HAS(replaced("fix: [k3]", "max_iterations: 5"),
                   "cameras[0].camera.max_iterations: a rig is solved as one problem");
  EXPECT_ERROR_HAS(replaced("polarity: light", "polarity: grey"), "/cfg/rig.yaml:5:15: cameras[0].polarity: expected one of");
  // rig-only keys in a one-camera config
  EXPECT_ERROR_HAS("images: a.png\ngrid: {kind: symmetric, cols: 3, rows: 3, spacing_m: 1, radius_m: 0.2}\n"
                   "camera: {model: pinhole}\noutput: o\npair_by: stem\n",
                   "/cfg/rig.yaml:5:10: pair_by: only for a rig");
  // cameras not a list
  EXPECT_ERROR_HAS("cameras: left\ngrid: {kind: symmetric, cols: 3, rows: 3, spacing_m: 1, radius_m: 0.2}\noutput: o\n",
                   "/cfg/rig.yaml:1:10: cameras: expected a list of at least 2 cameras");
}

TEST(RigConfig, StemKeys) {
  EXPECT_EQ(rig_stem_key("/a/left_0007.png", "left"), "0007");
  EXPECT_EQ(rig_stem_key("/a/0007-left.png", "left"), "0007");
  EXPECT_EQ(rig_stem_key("/a/img_left_07.png", "left"), "img_07");
  EXPECT_EQ(rig_stem_key("/a/left/0007.png", "left"), "0007");     // the folder is not the stem
  EXPECT_EQ(rig_stem_key("/a/img-right.png", "right"), "img");         // none after: the one before
  EXPECT_EQ(rig_stem_key("/a/right.v2_07.png", "right"), "v2_07");     // the last dot starts the extension
  EXPECT_EQ(rig_stem_key("/a/cam1_cam1_3.png", "cam1"), "cam1_3");  // the first occurrence only
  EXPECT_EQ(rig_stem_key("/a/Left_3.png", "left"), "Left_3");       // case-sensitive
}

class RigImagePairing : public ::testing::Test {
 protected:
  void touch(const std::string& rel) {
    std::filesystem::create_directories((dir_.path() / rel).parent_path());
    std::ofstream(dir_.file(rel)) << "x";
  }
  RunConfig config(const std::string& pair_by) {
    return parse_config("cameras:\n"
                        "  - {name: left, images: \"left/*.png\", camera: {model: opencv5}}\n"
                        "  - {name: right, images: \"right/*.png\", camera: {model: opencv5}}\n"
                        "grid: {kind: symmetric, cols: 7, rows: 5, spacing_m: 0.02, radius_m: 0.006}\n"
                        "output: out\npair_by: " + pair_by + "\n",
                        dir_.file("rig.yaml"));
  }
  std::string error_of_pairing(const RunConfig& c) {
    try {
      pair_rig_images(c);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }
  test::TempDir dir_;
};

TEST_F(RigImagePairing, ByOrderNeedsEqualCounts) {
  for (const char* f : {"left/a1.png", "left/a2.png", "right/b1.png", "right/b2.png"}) touch(f);
  const RigImages ok = pair_rig_images(config("order"));
  ASSERT_EQ(ok.instants.size(), 2u);
  EXPECT_EQ(ok.paths[0][1], dir_.file("left/a2.png"));
  EXPECT_EQ(ok.paths[1][1], dir_.file("right/b2.png"));
  touch("right/b3.png");
  const std::string msg = error_of_pairing(config("order"));
  EXPECT_NE(msg.find(dir_.file("rig.yaml") + ":3:27: cameras[1].images: 3 images for camera 'right', but camera 'left' "
                     "(cameras[0]) has 2"),
            std::string::npos)
      << msg;
}

TEST_F(RigImagePairing, ByStemLeavesMissingPartnersEmpty) {
  for (const char* f : {"left/left_01.png", "left/left_02.png", "left/left_04.png", "right/right_01.png",
                        "right/right_03.png", "right/right_04.png"})
    touch(f);
  const RigImages r = pair_rig_images(config("stem"));
  EXPECT_EQ(r.instants, (std::vector<std::string>{"01", "02", "03", "04"}));
  EXPECT_EQ(r.paths[0], (std::vector<std::string>{dir_.file("left/left_01.png"), dir_.file("left/left_02.png"), "",
                                                  dir_.file("left/left_04.png")}));
  EXPECT_EQ(r.paths[1], (std::vector<std::string>{dir_.file("right/right_01.png"), "", dir_.file("right/right_03.png"),
                                                  dir_.file("right/right_04.png")}));
  // Two images of one camera with the same key: an error naming both.
  touch("left/01_left.png");
  const std::string msg = error_of_pairing(config("stem"));
  EXPECT_NE(msg.find("cameras[0].images: '"), std::string::npos) << msg;
  EXPECT_NE(msg.find("have the same stem key '01'"), std::string::npos) << msg;
  // A camera whose pattern matches nothing.
  std::filesystem::remove_all(dir_.path() / "right");
  const std::string none = error_of_pairing(config("stem"));
  EXPECT_NE(none.find(":3:27: cameras[1].images: pattern '" + dir_.file("right/*.png") + "' matches no file"),
            std::string::npos)
      << none;
}

}  // namespace
}  // namespace circlecal
