// calib_circles compare on a small rendered set with truth: one row per locator and bias
// setting with numeric truth columns, and a complete calibration directory per row.
#include <circlecal/truth.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

namespace fs = std::filesystem;
using circlecal::test::run_app;
using circlecal::test::TempDir;

namespace {

std::vector<std::string> split_row(const std::string& line) {
  std::vector<std::string> cells;
  std::istringstream in(line);
  std::string cell;
  std::getline(in, cell, '|');  // before the first '|'
  while (std::getline(in, cell, '|')) {
    const auto b = cell.find_first_not_of(' '), e = cell.find_last_not_of(' ');
    cells.push_back(b == std::string::npos ? std::string() : cell.substr(b, e - b + 1));
  }
  return cells;
}

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class Compare : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto r = run_app("render grid --out '" + dir_.file("set") +
                           "' --grid symmetric:7x6 --spacing-m 0.03 --radius-m 0.009 --views 6 --size 640x480 "
                           "--seed 5 --snr 40");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    config_ = dir_.file("compare.yaml");
    std::ofstream(config_) << "images: [\"set/view_*.png\"]\n"
                              "grid: {kind: symmetric, cols: 7, rows: 6, spacing_m: 0.03, radius_m: 0.009}\n"
                              "camera: {model: opencv5}\n"
                              "output: out\n"
                              "truth: set/truth.json\n"
                              "locators: [model_fit, centroid]\n";
  }
  TempDir dir_;
  std::string config_;
};

}  // namespace

TEST_F(Compare, RowsPerLocatorAndBiasWithTruthColumnsAndADirectoryEach) {
  const auto r = run_app("compare --config '" + config_ + "'");  // locators from the config
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const std::string md = slurp(dir_.file("out/comparison.md"));
  ASSERT_FALSE(md.empty());
  EXPECT_NE(r.out.find("| model_fit | none |"), std::string::npos) << "the table is printed too";
  EXPECT_NE(md.find("flatters"), std::string::npos) << "the explanation under the table";

  std::vector<std::string> header;
  std::map<std::string, std::vector<std::string>> rows;  // "locator/bias" -> cells
  std::istringstream in(md);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("| locator", 0) == 0) header = split_row(line);
    else if (line.rfind("| ", 0) == 0) {
      const auto cells = split_row(line);
      rows[cells[0] + "/" + cells[1]] = cells;
    }
  }
  ASSERT_FALSE(header.empty()) << md;
  ASSERT_EQ(rows.size(), 4u) << md;
  auto column = [&](const std::string& starts) {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i].rfind(starts, 0) == 0) return i;
    ADD_FAILURE() << "no column " << starts << " in " << md;
    return std::size_t(0);
  };
  const std::size_t grids = column("grids"), rms = column("RMS"), region = column("centre err vs region"),
                    projected = column("centre err vs projected"), vs_truth = column("proj. err vs truth");
  for (const char* key : {"model_fit/none", "model_fit/model", "centroid/none", "centroid/model"}) {
    ASSERT_TRUE(rows.count(key)) << key << "\n" << md;
    const auto& c = rows[key];
    ASSERT_EQ(c.size(), header.size()) << key;
    EXPECT_EQ(c[grids], "6/6") << key;
    for (std::size_t col : {rms, region, projected, vs_truth}) {
      const double v = std::stod(c[col]);
      EXPECT_TRUE(std::isfinite(v) && v >= 0.0) << key << " " << header[col];
      EXPECT_LT(v, 1.0) << key << " " << header[col] << ": a sub-pixel set";
    }
    // Centres of dots seen in perspective are off the projected 3-D centres by far more
    // than a good locator is off the true region centroids.
    EXPECT_GT(std::stod(c[projected]), 3.0 * std::stod(c[region])) << key;
  }
  // Detection runs once per locator: both bias settings share it.
  EXPECT_EQ(rows["model_fit/none"][region], rows["model_fit/model"][region]);

  const circlecal::RenderTruth truth = circlecal::read_truth(dir_.file("set/truth.json"));
  for (const char* sub : {"model_fit", "model_fit-bias", "centroid", "centroid-bias"}) {
    const std::string yaml = dir_.file(std::string("out/") + sub + "/camera.yaml");
    cv::FileStorage fs(yaml, cv::FileStorage::READ);
    ASSERT_TRUE(fs.isOpened()) << yaml;
    cv::Mat k;
    fs["camera_matrix"] >> k;
    ASSERT_EQ(k.rows, 3) << yaml;
    EXPECT_NEAR(k.at<double>(0, 0), truth.camera.params[0], 0.02 * truth.camera.params[0]) << yaml;
    for (const char* f : {"report.json", "camera.cameramodel", "detections.vnl", "residuals.png", "bias.png"})
      EXPECT_TRUE(fs::exists(dir_.file(std::string("out/") + sub + "/" + f))) << sub << "/" << f;
    EXPECT_NE(slurp(dir_.file(std::string("out/") + sub + "/report.json")).find("\"projection_rms_px\""),
              std::string::npos)
        << sub;
  }
}

TEST_F(Compare, UnknownLocatorIsNamedAndNothingIsWritten) {
  const auto r = run_app("compare --config '" + config_ + "' --locators model_fit,nosuch --out '" + dir_.file("o") + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("nosuch"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--locators"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_.file("o")));
}

TEST(CompareDemo, EveryLocatorCalibratesTheSameViews) {
  // Views 00 and 02 have a dot near the border, which the centroid's window refused before
  // windows were clipped to the image: now every locator finds all three views, and the
  // comparison says that every row calibrates the same ones.
  TempDir dir;
  const std::string demo = std::string(CIRCLECAL_SOURCE_DIR) + "/data/demo";
  const std::string cfg = dir.file("three.yaml");
  std::ofstream(cfg) << "images: ['" << demo << "/view_0[023].png']\n"
                        "grid: {kind: symmetric, cols: 10, rows: 8, spacing_m: 0.025, radius_m: 0.0075}\n"
                        "camera: {model: opencv5}\n"
                        "output: out\n"
                        "detection: {partial: false}\n"
                        "truth: '" << demo << "/truth.json'\n";
  const auto r = run_app("compare --config '" + cfg + "' --locators model_fit,centroid");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const std::string md = slurp(dir.file("out/comparison.md"));
  std::map<std::string, std::vector<std::string>> rows;
  std::istringstream in(md);
  for (std::string line; std::getline(in, line);)
    if (line.rfind("| ", 0) == 0 && line.rfind("| locator", 0) != 0) {
      const auto cells = split_row(line);
      rows[cells[0] + "/" + cells[1]] = cells;
    }
  ASSERT_EQ(rows.size(), 4u) << md;
  EXPECT_EQ(rows["model_fit/none"][2], "3/3");
  EXPECT_EQ(rows["centroid/none"][2], "3/3");
  EXPECT_NE(md.find("Every row calibrates the same 3 of 3 listed images"), std::string::npos) << md;
  EXPECT_TRUE(fs::exists(dir.file("out/model_fit/camera.yaml")));
  EXPECT_TRUE(fs::exists(dir.file("out/centroid-bias/camera.yaml")));
}

TEST_F(Compare, WhenNoLocatorWorksItFailsNamingThemAndWritesNothing) {
  // --locators overrides the config's list; no image shows a 5x4 grid.
  const std::string cfg = dir_.file("wrong_grid.yaml");
  std::ofstream(cfg) << "images: [\"set/view_*.png\"]\n"
                        "grid: {kind: symmetric, cols: 5, rows: 4, spacing_m: 0.03, radius_m: 0.009}\n"
                        "camera: {model: opencv5}\n"
                        "output: out2\n";
  const auto r = run_app("compare --config '" + cfg + "' --locators centroid,lyvers");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("centroid"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("lyvers"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("complete grid"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("model_fit"), std::string::npos) << "not in the list: " << r.err;
  EXPECT_FALSE(fs::exists(dir_.file("out2")));
}
