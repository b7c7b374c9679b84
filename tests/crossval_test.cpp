// calib_circles crossval on the rendered demo set (data/demo: 12 views, noise-limited, the
// lens is opencv5 as the config's model): the two halves' difference must be of the order
// of their combined predicted uncertainty, and the outputs must be consistent with `diff`.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_util.hpp"

#include <cmath>
#include <fstream>

namespace circlecal {
namespace {

const std::string kDemo = std::string(CIRCLECAL_SOURCE_DIR) + "/config/demo.yaml";

TEST(CliCrossval, DemoHalvesAgreeWithinTheirPredictedUncertainty) {
  test::TempDir dir;
  const test::CommandResult r = test::run_app("crossval --config '" + kDemo + "' --out '" + dir.file("cv") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("more than 2x"), std::string::npos) << r.out;
  std::ifstream in(dir.file("cv") + "/crossval.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  const double diff = j["diff_rms_px"].get<double>(), predicted = j["predicted_rms_px"].get<double>();
  std::printf("demo crossval: diff %.4f px, predicted %.4f px, ratio %.2f\n", diff, predicted, diff / predicted);
  EXPECT_GT(diff, 0.0);
  EXPECT_GT(predicted, 0.0);
  // A model that fits gives a ratio of about 1 (mrcal's criterion: above 2, it does not fit).
  EXPECT_LT(diff / predicted, 2.0);
  EXPECT_GT(diff / predicted, 0.2);
  EXPECT_EQ(j["verdict"], "consistent");
  EXPECT_EQ(j["splits"][0]["a_views"].size(), 6u);
  EXPECT_EQ(j["splits"][0]["b_views"].size(), 6u);
  for (const char* f : {"camera-A.yaml", "camera-B.yaml", "camera-A.cameramodel", "camera-B.cameramodel", "crossval.png"})
    EXPECT_TRUE(std::filesystem::exists(dir.file("cv") + "/" + f)) << f;
  // The written models differ by what `diff` measures over the whole image (more than over
  // the observed region, never zero).
  const test::CommandResult d =
      test::run_app("diff '" + dir.file("cv") + "/camera-A.yaml' '" + dir.file("cv") + "/camera-B.cameramodel' --json");
  ASSERT_EQ(d.exit_code, 0) << d.err;
  EXPECT_GT(nlohmann::json::parse(d.out)["rms_px"].get<double>(), 0.5 * diff);
}

TEST(CliCrossval, TooFewViewsIsAnError) {
  test::TempDir dir;
  std::ifstream in(kDemo);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string from = "\"../data/demo/view_*.png\"";
  text.replace(text.find(from), from.size(), "\"" + std::string(CIRCLECAL_SOURCE_DIR) + "/data/demo/view_0[0-4].png\"");
  std::ofstream(dir.file("five.yaml")) << text;
  const test::CommandResult r = test::run_app("crossval --config '" + dir.file("five.yaml") + "' --out '" + dir.file("o") + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("at least 6 views"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("o") + "/crossval.json"));
}

}  // namespace
}  // namespace circlecal
