// Grid detection end to end: real photographs, rendered sets with known truth, bad input.
#include <circlecal/batch.hpp>
#include <circlecal/grid_detect.hpp>
#include <circlecal/image_io.hpp>
#include <circlecal/synth.hpp>

#include "geometry/coverage.hpp"
#include "test_util.hpp"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include <fstream>
#include <random>

using namespace circlecal;

namespace {

const std::string kReal = test::real_data_dir_or_empty();

std::vector<std::string> files(const std::string& dir, const std::vector<std::string>& names) {
  std::vector<std::string> out;
  for (const auto& n : names) out.push_back(kReal + dir + "/" + n);
  return out;
}

// Calibrates OpenCV's pinhole+5 model on the ordered points: a misordered grid cannot reach
// a sub-pixel RMS (a swapped pair alone costs several px).
double opencv_rms(const std::vector<ImageDetection>& dets, const GridSpec& grid) {
  const auto obj = grid_object_points(grid);
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  cv::Size size;
  for (const auto& d : dets) {
    if (!d.observation.found()) continue;
    size = cv::Size(d.width, d.height);
    std::vector<cv::Point3f> o;
    std::vector<cv::Point2f> p;
    for (int k = 0; k < grid.num_points(); ++k) {
      o.emplace_back(obj[k].x(), obj[k].y(), 0.0f);
      p.emplace_back(d.observation.points_px[k].x(), d.observation.points_px[k].y());
    }
    object.push_back(o);
    image.push_back(p);
  }
  cv::Mat K, dist;
  std::vector<cv::Mat> rv, tv;
  return cv::calibrateCamera(object, image, size, K, dist, rv, tv);
}

void expect_all_found(const std::vector<ImageDetection>& dets) {
  for (const auto& d : dets) {
    ASSERT_TRUE(d.read_ok) << d.error;
    EXPECT_TRUE(d.observation.found()) << d.path << ": " << to_string(d.observation.status) << ": "
                                       << d.observation.message;
  }
}

}  // namespace

TEST(DetectReal, BoofcvCircleRegularAllSixOrdered) {
  CIRCLECAL_SKIP_WITHOUT_REAL_DATA();
  const GridSpec grid{GridKind::symmetric, 10, 8, 0.025, 0.0075};
  const auto dets = detect_grids_in_files(
      files("boofcv-sony-hx5v/circle_regular",
            {"image00000.jpg", "image00001.jpg", "image00002.jpg", "image00003.jpg", "image00004.jpg", "image00005.jpg"}),
      grid, {});
  expect_all_found(dets);
  // Sub-pixel RMS: findCirclesGrid's misordered result gives 1.0 px here (README of the data).
  EXPECT_LT(opencv_rms(dets, grid), 0.5);
}

// BoofCV's numRows 24 x numCols 28 target is hexagonal:12x28 in our layout: the RMS below
// tells the physical layout from the one turned by 90 degrees (docs/conventions.md).
TEST(DetectReal, BoofcvHexagonalAllSevenOrdered) {
  CIRCLECAL_SKIP_WITHOUT_REAL_DATA();
  const GridSpec grid{GridKind::hexagonal, 12, 28, 0.012, 0.005};
  const auto dets = detect_grids_in_files(files("boofcv-sony-hx5v/circle_hexagonal",
                                                {"image01.jpg", "image02.jpg", "image03.jpg", "image04.jpg",
                                                 "image05.jpg", "image06.jpg", "image07.jpg"}),
                                          grid, {});
  expect_all_found(dets);
  const double rms = opencv_rms(dets, grid);
  std::printf("[hexagonal] OpenCV calibration RMS on our ordered points: %.4f px\n", rms);
  EXPECT_LT(rms, 0.5);
}

TEST(DetectReal, KalibrCircleGrid) {
  CIRCLECAL_SKIP_WITHOUT_REAL_DATA();
  const GridSpec grid{GridKind::symmetric, 7, 5, 0.01, 0.003};
  const auto dets = detect_grids_in_files(files("kalibr-circlegrid", {"testImageCircleGrid.jpg"}), grid, {});
  expect_all_found(dets);
}

namespace {

CameraIntrinsics test_camera(CameraModel model = CameraModel::opencv5) {
  CameraIntrinsics c;
  c.model = model;
  c.width = 1280;
  c.height = 1024;
  c.params = {1000, 1000, 639.5, 511.5};
  if (model == CameraModel::opencv5) c.params.insert(c.params.end(), {-0.35, 0.12, 0.0005, -0.0003, -0.02});
  if (model == CameraModel::fisheye4) c.params.insert(c.params.end(), {0.02, -0.01, 0.002, -0.0005});
  return c;
}

// Index of the truth dot nearest to each found point.
std::vector<int> truth_index(const GridObservation& obs, const RenderedView& view) {
  std::vector<int> t;
  for (const Eigen::Vector2d& p : obs.points_px) {
    int best = 0;
    for (std::size_t k = 0; k < view.dots.size(); ++k)
      if ((view.dots[k].region_centroid_px - p).norm() <
          (view.dots[static_cast<std::size_t>(best)].region_centroid_px - p).norm())
        best = static_cast<int>(k);
    t.push_back(best);
  }
  return t;
}

// The permutations of the canonical order that map the pattern onto itself by an in-plane
// rotation, computed from the object points (independently of the detector).

struct SetCase {
  const char* label;
  GridSpec grid;
  CameraModel model;
  double tilt_deg;
  bool light;
};

}  // namespace

TEST(DetectRendered, EveryKindPolarityTiltAndDistortionOrderedAsTheTruth) {
  const SetCase cases[] = {
      {"symmetric 9x7 opencv5 tilt 60", {GridKind::symmetric, 9, 7, 0.03, 0.009}, CameraModel::opencv5, 60, false},
      {"symmetric 6x6 light tilt 45", {GridKind::symmetric, 6, 6, 0.04, 0.012}, CameraModel::opencv5, 45, true},
      {"asymmetric 4x11 fisheye", {GridKind::asymmetric, 4, 11, 0.02, 0.008}, CameraModel::fisheye4, 50, false},
      {"asymmetric 5x8 light", {GridKind::asymmetric, 5, 8, 0.02, 0.008}, CameraModel::opencv5, 55, true},
      {"hexagonal 8x9 tilt 50", {GridKind::hexagonal, 8, 9, 0.03, 0.011}, CameraModel::opencv5, 50, false},
  };
  for (const SetCase& c : cases) {
    PoseSamplingOptions po;
    po.count = 5;
    po.max_tilt_deg = c.tilt_deg;
    po.min_fill = 0.4;
    po.seed = 5;
    const CameraIntrinsics cam = test_camera(c.model);
    const auto poses = sample_board_poses(cam, c.grid, po);
    ASSERT_EQ(poses.size(), 5u) << c.label;
    const auto allowed = test::grid_symmetries(c.grid);
    ASSERT_FALSE(allowed.empty());
    for (std::size_t v = 0; v < poses.size(); ++v) {
      ViewRenderOptions ro;
      if (c.light) std::swap(ro.dot_grey, ro.board_grey);
      ro.blur_sigma_px = 0.7;
      ro.noise.snr_db = 40;
      ro.noise.seed = v + 1;
      const RenderedView view = render_grid_view(cam, poses[v], c.grid, ro);
      const GridObservation obs = detect_grid(view.image, c.grid, {});
      ASSERT_TRUE(obs.found()) << c.label << " view " << v << ": " << to_string(obs.status) << ": " << obs.message;
      const std::vector<int> t = truth_index(obs, view);
      EXPECT_NE(std::find(allowed.begin(), allowed.end(), t), allowed.end())
          << c.label << " view " << v << ": the order is not the truth's up to the pattern's symmetry";
      double worst = 0.0;
      for (std::size_t k = 0; k < t.size(); ++k)
        worst = std::max(worst, (obs.points_px[k] - view.dots[static_cast<std::size_t>(t[k])].region_centroid_px).norm());
      // Sub-pixel centres: blur 0.7 px, 40 dB; far below the dot radius.
      EXPECT_LT(worst, 0.05) << c.label << " view " << v;
    }
  }
}

TEST(DetectRendered, PartlyOutOfFrameIsACleanNotFound) {
  const GridSpec grid{GridKind::symmetric, 9, 7, 0.03, 0.009};
  const CameraIntrinsics cam = test_camera();
  Pose pose;
  pose.rotation_rad = {0.2, -0.1, 0.05};
  pose.translation_m = {0.22, -0.05, 0.45};  // shifted so the right columns leave the image
  ViewRenderOptions ro;
  const RenderedView view = render_grid_view(cam, pose, grid, ro);
  int in_frame = 0;
  for (const auto& d : view.dots) in_frame += d.in_frame;
  ASSERT_LT(in_frame, grid.num_points());
  ASSERT_GT(in_frame, grid.num_points() / 3);
  const GridObservation obs = detect_grid(view.image, grid, {});
  EXPECT_FALSE(obs.found());
  EXPECT_TRUE(obs.status == GridStatus::incomplete) << to_string(obs.status) << ": " << obs.message;
  EXPECT_TRUE(obs.points_px.empty());
}

TEST(DetectRendered, WrongGridSizeIsASizeMismatch) {
  const GridSpec grid{GridKind::symmetric, 9, 7, 0.03, 0.009};
  const CameraIntrinsics cam = test_camera();
  Pose pose;
  pose.rotation_rad = {0.3, 0.2, 0.1};
  pose.translation_m = {-0.12, -0.09, 0.5};
  const RenderedView view = render_grid_view(cam, pose, grid, {});
  for (const GridSpec wrong : {GridSpec{GridKind::symmetric, 7, 5, 0.03, 0.009},
                               GridSpec{GridKind::symmetric, 10, 7, 0.03, 0.009}}) {
    const GridObservation obs = detect_grid(view.image, wrong, {});
    EXPECT_FALSE(obs.found()) << wrong.cols << "x" << wrong.rows;
    EXPECT_TRUE(obs.points_px.empty());
  }
  EXPECT_TRUE(detect_grid(view.image, grid, {}).found());
}

TEST(DetectBadInput, NoGridEmptyTinyAndUnreadable) {
  const GridSpec grid{GridKind::symmetric, 4, 4, 0.01, 0.003};
  EXPECT_EQ(detect_grid(GrayImage(), grid, {}).status, GridStatus::invalid_input);
  EXPECT_FALSE(detect_grid(GrayImage(1, 1, 3.0f), grid, {}).found());
  EXPECT_FALSE(detect_grid(GrayImage(640, 480, 128.0f), grid, {}).found());
  DiskRenderOptions one;
  one.width = one.height = 200;
  one.center_px = {100, 100};
  EXPECT_FALSE(detect_grid(render_disk(one), grid, {}).found());

  test::TempDir dir;
  std::ofstream(dir.file("corrupt.png")) << "not an image";
  const auto dets = detect_grids_in_files({dir.file("corrupt.png"), dir.file("missing.png")}, grid, {});
  ASSERT_EQ(dets.size(), 2u);
  for (const auto& d : dets) {
    EXPECT_FALSE(d.read_ok);
    EXPECT_NE(d.error.find(d.path), std::string::npos) << d.error;
  }
}

TEST(DetectBatch, ResultsDoNotDependOnTheThreadCount) {
  const GridSpec grid{GridKind::symmetric, 10, 8, 0.025, 0.0075};
  const auto paths = files("boofcv-sony-hx5v/circle_regular", {"image00000.jpg", "image00001.jpg", "image00003.jpg"});
  BatchOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const auto a = detect_grids_in_files(paths, grid, {}, one);
  const auto b = detect_grids_in_files(paths, grid, {}, two);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].observation.status, b[i].observation.status);
    ASSERT_EQ(a[i].observation.points_px.size(), b[i].observation.points_px.size());
    for (std::size_t k = 0; k < a[i].observation.points_px.size(); ++k)
      EXPECT_EQ(a[i].observation.points_px[k], b[i].observation.points_px[k]);  // bit-identical
  }
}

TEST(DetectBadInput, TwoCompleteGridsAreAmbiguousNotAGuess) {
  const GridSpec grid{GridKind::symmetric, 5, 4, 0.03, 0.009};
  CameraIntrinsics cam = test_camera(CameraModel::pinhole);
  cam.width = 640;
  cam.params[2] = 319.5;
  Pose pose;
  pose.rotation_rad = {0.2, 0.1, 0.05};
  pose.translation_m = {-0.06, -0.045, 0.4};
  const RenderedView left = render_grid_view(cam, pose, grid, {});
  pose.rotation_rad = {-0.1, 0.25, -0.3};
  const RenderedView right = render_grid_view(cam, pose, grid, {});
  ASSERT_TRUE(detect_grid(left.image, grid, {}).found());
  ASSERT_TRUE(detect_grid(right.image, grid, {}).found());
  GrayImage both(2 * cam.width, cam.height);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      both.at(x, y) = left.image.at(x, y);
      both.at(x + cam.width, y) = right.image.at(x, y);
    }
  const GridObservation obs = detect_grid(both, grid, {});
  EXPECT_EQ(obs.status, GridStatus::ambiguous) << to_string(obs.status) << ": " << obs.message;
  EXPECT_TRUE(obs.points_px.empty());
}

TEST(DetectBadInput, HugeImageWithoutAGridEndsWithAStatus) {
  // 48 MP of flat grey with mild noise: nothing to find, and no crash or runaway work.
  GrayImage huge(8000, 6000, 128.0f);
  add_gaussian_noise(&huge, 2.0, 3);
  const GridObservation obs = detect_grid(huge, GridSpec{GridKind::symmetric, 10, 8, 0.02, 0.006}, {});
  EXPECT_FALSE(obs.found());
  EXPECT_FALSE(obs.message.empty() && obs.status != GridStatus::no_dots);
}

TEST(DetectRendered, CloselyPackedHexagonalDotsKeepTheirNeighboursOutOfTheFit) {
  // BoofCV's hexagonal target: dots 1.0 across at 1.2 apart, so neighbours are a sixth of the
  // spacing (~3 px) away and their rims lie in every dot's fit disc, some cut by the fit
  // window's edge. The clutter mask must take those out too: before it looked for a
  // neighbour's seeds inside the window only, and a neighbour cut by the window's edge
  // stayed in the fit as a dark sliver at its rim, which the light's slopes then bent the
  // centre towards (0.056 px RMS over the dots inside the board, 0.56 px at worst; now 0.020 and
  // 0.09).
  const GridSpec grid{GridKind::hexagonal, 12, 28, 0.012, 0.005};
  const CameraIntrinsics cam{CameraModel::opencv5, 640, 480, {576, 576, 319.5, 239.5, -0.25, 0.08, 0.0005, -0.0003, -0.01}};
  PoseSamplingOptions poses;
  poses.count = 3;
  poses.max_tilt_deg = 30.0;
  poses.min_fill = 0.75;
  poses.max_fill = 0.9;
  poses.seed = 11;
  ViewRenderOptions ro;
  ro.blur_sigma_px = 0.8;
  ro.noise.snr_db = 34;
  double sum2 = 0.0, worst = 0.0;
  int n = 0;
  for (const Pose& pose : sample_board_poses(cam, grid, poses)) {
    const RenderedView view = render_grid_view(cam, pose, grid, ro);
    const GridObservation obs = detect_grid(view.image, grid, {});
    ASSERT_TRUE(obs.found()) << to_string(obs.status) << ": " << obs.message;
    const std::vector<int> t = truth_index(obs, view);
    for (int row = 1; row + 1 < grid.rows; ++row)  // the dots inside the board (the outer ones
      for (int col = 1; col + 1 < grid.cols; ++col) {  // have a board edge in their windows)
        const std::size_t k = static_cast<std::size_t>(row * grid.cols + col);
        const double e = (obs.points_px[k] - view.dots[static_cast<std::size_t>(t[k])].region_centroid_px).norm();
        sum2 += e * e;
        worst = std::max(worst, e);
        ++n;
      }
  }
  ASSERT_GT(n, 600);
  EXPECT_LT(std::sqrt(sum2 / n), 0.03) << n << " dots";
  EXPECT_LT(worst, 0.2);
}

TEST(DetectRendered, BigAndSmallDots) {
  // Fronto-parallel-ish pinhole views: dots of radius ~80 px (OpenCV's blob detector drops
  // anything above 5000 px^2) and ~4 px.
  const CameraIntrinsics cam = test_camera(CameraModel::pinhole);
  struct Case {
    GridSpec grid;
    double z_m;
    double expect_radius_px;
  };
  const Case cases[] = {
      {{GridKind::symmetric, 4, 3, 0.2, 0.07}, 0.9, 78.0},   // f 1000 px: 0.07 m at 0.9 m
      {{GridKind::symmetric, 10, 8, 0.02, 0.0045}, 1.1, 4.1},
  };
  for (const Case& c : cases) {
    Pose pose;
    pose.rotation_rad = {0.25, -0.2, 0.1};
    const double w = (c.grid.cols - 1) * c.grid.spacing_m, h = (c.grid.rows - 1) * c.grid.spacing_m;
    pose.translation_m = {-0.5 * w, -0.5 * h, c.z_m};
    ViewRenderOptions ro;
    ro.blur_sigma_px = 0.6;
    ro.noise.snr_db = 40;
    const RenderedView view = render_grid_view(cam, pose, c.grid, ro);
    for (const auto& d : view.dots) ASSERT_TRUE(d.in_frame);
    const GridObservation obs = detect_grid(view.image, c.grid, {});
    ASSERT_TRUE(obs.found()) << c.expect_radius_px << " px dots: " << to_string(obs.status) << ": " << obs.message;
    EXPECT_NEAR(obs.located.front().radius_px, c.expect_radius_px, 0.25 * c.expect_radius_px);
    const std::vector<int> t = truth_index(obs, view);
    const auto allowed = test::grid_symmetries(c.grid);
    EXPECT_NE(std::find(allowed.begin(), allowed.end(), t), allowed.end());
    for (std::size_t k = 0; k < t.size(); ++k)
      EXPECT_LT((obs.points_px[k] - view.dots[static_cast<std::size_t>(t[k])].region_centroid_px).norm(), 0.05);
  }
}

TEST(DetectRendered, ClutterOfOtherRoundThingsIsIgnored) {
  const GridSpec grid{GridKind::symmetric, 7, 5, 0.03, 0.009};
  const CameraIntrinsics cam = test_camera();
  Pose pose;
  pose.rotation_rad = {0.35, 0.15, 0.4};
  pose.translation_m = {-0.09, -0.06, 0.55};
  ViewRenderOptions ro;
  ro.blur_sigma_px = 0.6;
  ro.noise.snr_db = 40;
  RenderedView view = render_grid_view(cam, pose, grid, ro);
  const GridObservation clean = detect_grid(view.image, grid, {});
  ASSERT_TRUE(clean.found()) << clean.message;
  // 40 dark and light disks of the grid's dot size on the background, away from the board.
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> ux(30, cam.width - 30), uy(30, cam.height - 30), ur(6, 16);
  int placed = 0;
  for (int tries = 0; placed < 40 && tries < 5000; ++tries) {
    const double cx = ux(rng);
    const double cy = uy(rng);
    const Eigen::Vector2d c(cx, cy);
    const double r = ur(rng);
    bool near_board = false;
    for (const auto& d : view.dots) near_board |= (d.region_centroid_px - c).norm() < 160.0;
    if (near_board) continue;
    const float grey = placed % 2 ? 20.0f : 240.0f;
    for (int y = static_cast<int>(c.y() - r - 2); y <= static_cast<int>(c.y() + r + 2); ++y)
      for (int x = static_cast<int>(c.x() - r - 2); x <= static_cast<int>(c.x() + r + 2); ++x) {
        const double cov = coverage::disk_pixel_coverage(c, r, x, y);
        view.image.at(x, y) = static_cast<float>((1 - cov) * view.image.at(x, y) + cov * grey);
      }
    ++placed;
  }
  ASSERT_EQ(placed, 40);
  const GridObservation obs = detect_grid(view.image, grid, {});
  ASSERT_TRUE(obs.found()) << to_string(obs.status) << ": " << obs.message;
  ASSERT_EQ(obs.points_px.size(), clean.points_px.size());
  for (std::size_t k = 0; k < obs.points_px.size(); ++k)
    EXPECT_LT((obs.points_px[k] - clean.points_px[k]).norm(), 1e-9);  // the same order and centres
}
