// report.html (report_html.hpp): base64, and what `calibrate` writes. The browser check
// (headless Chromium) is scripts/report_html_check.sh, a ctest of its own.
#include <circlecal/report_html.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_util.hpp"

#include <fstream>

namespace circlecal {
namespace {

TEST(ReportHtml, Base64MatchesRfc4648) {
  // RFC 4648 section 10 test vectors.
  EXPECT_EQ(base64_encode(""), "");
  EXPECT_EQ(base64_encode("f"), "Zg==");
  EXPECT_EQ(base64_encode("fo"), "Zm8=");
  EXPECT_EQ(base64_encode("foo"), "Zm9v");
  EXPECT_EQ(base64_encode("foob"), "Zm9vYg==");
  EXPECT_EQ(base64_encode("fooba"), "Zm9vYmE=");
  EXPECT_EQ(base64_encode("foobar"), "Zm9vYmFy");
  EXPECT_EQ(base64_encode(std::string("\xff\xfe\x00", 3)), "//4A");
}

TEST(ReportHtml, CalibrateWritesASelfContainedReport) {
  test::TempDir dir;
  const test::CommandResult r = test::run_app("calibrate --config '" + std::string(CIRCLECAL_SOURCE_DIR) +
                                              "/config/demo.yaml' --bias none --out '" + dir.file("out") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(dir.file("out") + "/report.html");
  const std::string html((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ifstream jin(dir.file("out") + "/report.json");
  const nlohmann::json j = nlohmann::json::parse(jin);
  char fx[64], rms[64];
  std::snprintf(fx, sizeof fx, "%.6f", j["parameters"][0]["value"].get<double>());
  std::snprintf(rms, sizeof rms, "%.4f", j["rms_reprojection_error_px"].get<double>());
  EXPECT_NE(html.find(fx), std::string::npos) << fx;
  EXPECT_NE(html.find(rms), std::string::npos) << rms;
  // Every image inline, each a PNG (base64 of the 8-byte signature starts "iVBORw0KGgo").
  int images = 0;
  for (std::size_t at = html.find("<img "); at != std::string::npos; at = html.find("<img ", at + 1), ++images) {
    const std::size_t src = html.find("src=\"", at);
    ASSERT_NE(src, std::string::npos);
    EXPECT_EQ(html.compare(src + 5, 33, "data:image/png;base64,iVBORw0KGgo"), 0) << html.substr(src, 60);
  }
  EXPECT_EQ(images, 5);  // residuals, view RMS, coverage, uncertainty, bias
  EXPECT_EQ(html.find("http://"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_NE(html.find("Rejected images"), std::string::npos);
  // The uncertainty figures, as in report.json.
  char unc[64];
  std::snprintf(unc, sizeof unc, "%.4f", j["projection_uncertainty"]["rms_px_observed"].get<double>());
  EXPECT_NE(html.find(unc), std::string::npos) << unc;
}

TEST(ReportHtml, CrossvalAddsItsMapAndFigures) {
  test::TempDir dir;
  const test::CommandResult r = test::run_app("calibrate --config '" + std::string(CIRCLECAL_SOURCE_DIR) +
                                              "/config/demo.yaml' --bias none --crossval --out '" + dir.file("out") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("cross-validation (interleaved halves)"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(dir.file("out") + "/crossval.png"));
  std::ifstream in(dir.file("out") + "/report.html");
  const std::string html((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(html.find("id=\"crossval\""), std::string::npos);
  EXPECT_NE(html.find("alt=\"cross-validation difference\""), std::string::npos);
}

}  // namespace
}  // namespace circlecal
