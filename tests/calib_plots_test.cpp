// Calibration plots: valid PNGs of the documented size, ink where the points and arrows
// are, none where nothing was drawn.
#include <circlecal/calib_plots.hpp>
#include <circlecal/error.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

using circlecal::test::TempDir;

namespace {

cv::Mat read_png(const std::string& path) {
  cv::Mat m = cv::imread(path, cv::IMREAD_COLOR);
  return m;
}

bool white(const cv::Mat& m, int x, int y) {
  const cv::Vec3b p = m.at<cv::Vec3b>(y, x);
  return p[0] == 255 && p[1] == 255 && p[2] == 255;
}

// Red-dominated (the arrows).
bool reddish(const cv::Mat& m, int x, int y) {
  const cv::Vec3b p = m.at<cv::Vec3b>(y, x);
  return p[2] > 150 && p[0] < 120 && p[1] < 120;
}

bool png_signature(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return false;
  unsigned char b[8] = {};
  const bool ok = std::fread(b, 1, 8, f) == 8 && b[0] == 0x89 && b[1] == 'P' && b[2] == 'N' && b[3] == 'G';
  std::fclose(f);
  return ok;
}

circlecal::CalibrationResult result_with(int w, int h, const std::vector<circlecal::ViewObservation>& views,
                                         const std::vector<std::vector<Eigen::Vector2d>>& residuals) {
  circlecal::CalibrationResult r;
  r.status = circlecal::CalibrationStatus::converged;
  r.intrinsics.model = circlecal::CameraModel::pinhole;
  r.intrinsics.width = w;
  r.intrinsics.height = h;
  r.intrinsics.params = {500, 500, w / 2.0, h / 2.0};
  r.residuals_px = residuals;
  r.view_used.assign(views.size(), true);
  return r;
}

}  // namespace

TEST(PlotVectors, PngOfTheImageSizeWithInkAtThePointsOnly) {
  TempDir dir;
  const std::string path = dir.file("v.png");
  circlecal::PlotOptions o;
  o.arrow_scale = 20.0;  // a 1 px vector is drawn 20 px long
  circlecal::plot_vectors(path, 640, 480, {{300, 240}, {500, 400}}, {{1.0, 0.0}, {0.0, -0.5}}, "test", o);
  ASSERT_TRUE(png_signature(path));
  const cv::Mat m = read_png(path);
  ASSERT_EQ(m.cols, 640);
  ASSERT_EQ(m.rows, 480);
  EXPECT_FALSE(white(m, 300, 240));
  EXPECT_FALSE(white(m, 500, 400));
  EXPECT_TRUE(reddish(m, 310, 240)) << "the arrow from (300,240) to (320,240)";
  EXPECT_TRUE(reddish(m, 500, 395)) << "the arrow from (500,400) to (500,390)";
  EXPECT_TRUE(white(m, 330, 240)) << "beyond the arrow's tip";
  EXPECT_TRUE(white(m, 400, 300));
  EXPECT_TRUE(white(m, 200, 400));
}

TEST(PlotVectors, LargeImagesAreScaledDownToTheLongestSide) {
  TempDir dir;
  const std::string path = dir.file("big.png");
  circlecal::PlotOptions o;
  o.max_side_px = 1000;
  circlecal::plot_vectors(path, 4000, 3000, {{2000, 2000}}, {{0.2, 0.1}}, "big", o);
  const cv::Mat m = read_png(path);
  EXPECT_EQ(m.cols, 1000);
  EXPECT_EQ(m.rows, 750);
  EXPECT_FALSE(white(m, 500, 500)) << "(2000, 2000) scaled by 1/4";
  const auto size = circlecal::plot_frame_size(4000, 3000, o);
  EXPECT_EQ(size.width, 1000);
  EXPECT_EQ(size.height, 750);
}

TEST(PlotVectors, FailuresNameTheFile) {
  TempDir dir;
  const std::string path = dir.file("no/such/dir/v.png");
  try {
    circlecal::plot_vectors(path, 100, 100, {{1, 1}}, {{1, 1}}, "x");
    FAIL() << "expected an error";
  } catch (const circlecal::Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  EXPECT_THROW(circlecal::plot_vectors(dir.file("a.png"), 100, 100, {{1, 1}}, {}, "x"), circlecal::Error);
  EXPECT_FALSE(std::filesystem::exists(dir.file("a.png")));
}

TEST(PlotResiduals, OutliersAreLeftOut) {
  TempDir dir;
  const std::vector<circlecal::ViewObservation> views = {{{{100, 100}, {300, 100}}}, {{{100, 300}, {300, 300}}}};
  circlecal::CalibrationResult r =
      result_with(400, 400, views, {{{0.5, 0}, {0.5, 0}}, {{0.5, 0}, {0.5, 0}}});
  r.outliers.push_back({1, 1});  // the point at (300, 300)
  circlecal::PlotOptions o;
  o.arrow_scale = 40.0;
  const std::string path = dir.file("res.png");
  circlecal::plot_residuals(path, views, r, o);
  const cv::Mat m = read_png(path);
  ASSERT_EQ(m.cols, 400);
  ASSERT_EQ(m.rows, 400);
  for (const auto& p : std::vector<cv::Point>{{100, 100}, {300, 100}, {100, 300}}) {
    EXPECT_FALSE(white(m, p.x, p.y)) << p;
    EXPECT_TRUE(reddish(m, p.x + 10, p.y)) << p;
  }
  EXPECT_TRUE(white(m, 300, 300)) << "the outlier";
  EXPECT_TRUE(white(m, 310, 300));
}

TEST(PlotBias, WithoutABiasModelThePointsAreStillShown) {
  TempDir dir;
  const std::vector<circlecal::ViewObservation> views = {{{{100, 100}, {300, 200}}}};
  circlecal::CalibrationResult r = result_with(400, 300, views, {{{0, 0}, {0, 0}}});
  EXPECT_FALSE(circlecal::has_bias(r));
  r.bias_px = {{{0, 0}, {0, 0}}};
  EXPECT_FALSE(circlecal::has_bias(r)) << "all zero";
  circlecal::plot_bias(dir.file("b0.png"), views, r);
  cv::Mat m = read_png(dir.file("b0.png"));
  ASSERT_EQ(m.cols, 400);
  EXPECT_FALSE(white(m, 300, 200));
  r.bias_px = {{{0, 0.25}, {0, 0.25}}};
  EXPECT_TRUE(circlecal::has_bias(r));
  circlecal::PlotOptions o;
  o.arrow_scale = 40.0;
  circlecal::plot_bias(dir.file("b1.png"), views, r, o);
  m = read_png(dir.file("b1.png"));
  EXPECT_TRUE(reddish(m, 300, 205)) << "10 px below (300, 200)";
}

TEST(PlotViewRms, BarsOfTheRightHeights) {
  TempDir dir;
  const std::string path = dir.file("rms.png");
  circlecal::plot_view_rms(path, {0.1, 0.4, 0.2}, {"0", "1", "2"}, 0.25, 600, 300);
  const cv::Mat m = read_png(path);
  ASSERT_EQ(m.cols, 600);
  ASSERT_EQ(m.rows, 300);
  // The highest bar ink belongs to the second of three bars, in the middle third.
  int tall_x = 0, tall_top = m.rows;
  for (int x = 0; x < m.cols; ++x)
    for (int y = 0; y < m.rows; ++y) {
      const cv::Vec3b p = m.at<cv::Vec3b>(y, x);
      if (p[0] > p[2] + 60 && y < tall_top)  // bluish: a bar
        tall_top = y, tall_x = x;
    }
  ASSERT_LT(tall_top, m.rows) << "no bar drawn";
  EXPECT_GT(tall_x, m.cols / 3);
  EXPECT_LT(tall_x, 2 * m.cols / 3) << "the tallest bar is the middle one";
}

TEST(PlotCoverage, ShadedCellsWherePointsAreWhiteElsewhere) {
  TempDir dir;
  const std::string path = dir.file("cov.png");
  std::vector<circlecal::ViewObservation> views(2);
  for (int i = 0; i < 10; ++i) views[0].points_px.push_back({10.0 + 3 * i, 10.0 + 2 * i});  // cell (0, 0)
  views[1].points_px.push_back({250, 150});                                            // cell (2, 1)
  circlecal::PlotOptions o;
  o.coverage_cell_px = 100;
  circlecal::plot_coverage(path, 400, 300, views, o);
  const cv::Mat m = read_png(path);
  ASSERT_EQ(m.cols, 400);
  ASSERT_EQ(m.rows, 300);
  EXPECT_FALSE(white(m, 80, 80)) << "shaded cell (0,0), away from its points";
  EXPECT_FALSE(white(m, 220, 180)) << "shaded cell (2,1)";
  EXPECT_FALSE(white(m, 250, 150)) << "the point";
  EXPECT_TRUE(white(m, 350, 250)) << "empty cell (3,2)";
  EXPECT_TRUE(white(m, 150, 250)) << "empty cell (1,2)";
  // The densest cell is darker than the one with a single point.
  const cv::Vec3b dense = m.at<cv::Vec3b>(80, 80), single = m.at<cv::Vec3b>(180, 220);
  EXPECT_LT(dense[0] + dense[1] + dense[2], single[0] + single[1] + single[2]);
}
