// Partial grids end to end: boards toward the periphery of a strong barrel lens, where the
// outer dots shrink to a few pixels and some are not found. detect_grid must use such a view
// with the dots it found, every one at its true index, or refuse it.
#include <circlecal/batch.hpp>
#include <circlecal/calibrate.hpp>
#include <circlecal/config.hpp>
#include <circlecal/detections_io.hpp>
#include <circlecal/error.hpp>
#include <circlecal/image_io.hpp>
#include <circlecal/grid_detect.hpp>
#include <circlecal/synth.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <random>
#include <sstream>

using namespace circlecal;
using circlecal::test::run_app;
using circlecal::test::TempDir;

namespace {

// opencv5, 1280x1024, k1 = -0.40: the radial magnification falls to ~0.3 at 450-550 px from
// the centre (k2 keeps the mapping monotonic over the image).
CameraIntrinsics barrel_camera() {
  return CameraIntrinsics{CameraModel::opencv5, 1280, 1024, {650.0, 650.0, 639.5, 511.5, -0.40, 0.10, 0.0, 0.0, 0.0}};
}

// 14x10 dots, radius an eighth of the spacing: ~7 px across at the centre of the image,
// 2-4 px at the periphery (below 3 px across the locators refuse a dot).
const GridSpec kGrid{GridKind::symmetric, 14, 10, 0.02, 0.0025};

// Of 300 poses sampled with the whole board in frame, sorted by how far the board's centre
// lies from the principal point: the first 12 are boards toward the periphery (in every
// direction), the last ones boards near the centre.
std::vector<Pose> poses_by_distance_from_centre(const CameraIntrinsics& cam) {
  PoseSamplingOptions po;
  po.count = 300;
  po.max_tilt_deg = 40;
  po.min_fill = 0.30;
  po.max_fill = 0.45;
  po.border_margin_px = 4;
  po.seed = 11;
  std::vector<Pose> poses = sample_board_poses(cam, kGrid, po);
  const auto obj = grid_object_points(kGrid);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : obj) centre += p / static_cast<double>(obj.size());
  auto off_axis = [&](const Pose& pose) {
    const auto c = project(cam, transform(pose, centre));
    return c ? (*c - Eigen::Vector2d(cam.params[2], cam.params[3])).norm() : 0.0;
  };
  std::stable_sort(poses.begin(), poses.end(), [&](const Pose& a, const Pose& b) { return off_axis(a) > off_axis(b); });
  return poses;
}


}  // namespace

TEST(PartialRendered, PeripheryViewsOfAStrongBarrelLensAreUsedWithEveryDotAtItsIndex) {
  const CameraIntrinsics cam = barrel_camera();
  const std::vector<Pose> sorted = poses_by_distance_from_centre(cam);
  ASSERT_GE(sorted.size(), 200u);
  const std::vector<Pose> poses(sorted.begin(), sorted.begin() + 12);
  const auto syms = test::grid_symmetries(kGrid);
  ASSERT_EQ(syms.size(), 2u);
  constexpr double kMaxCentreErrorPx = 0.25;  // far below the 20+ px between neighbours
  int used = 0, complete = 0, partial = 0, strict_used = 0, misordered = 0, found_dots = 0;
  double worst = 0.0;
  GridDetectOptions strict;
  strict.order.allow_partial = false;
  const GridLocators locators = make_grid_locators("");
  for (std::size_t v = 0; v < poses.size(); ++v) {
    ViewRenderOptions ro;
    ro.blur_sigma_px = 0.6;
    ro.noise.snr_db = 40;
    ro.noise.seed = 100 + v;
    const RenderedView view = render_grid_view(cam, poses[v], kGrid, ro);
    ASSERT_EQ(view.dots.size(), static_cast<std::size_t>(kGrid.num_points()));
    const GridObservation obs = detect_grid(view.image, kGrid, GridDetectOptions{}, *locators.locator,
                                            locators.fallback.get());
    strict_used += detect_grid(view.image, kGrid, strict, *locators.locator, locators.fallback.get()).found();
    std::cout << "view " << v << ": " << to_string(obs.status) << ": " << obs.message << "\n";
    if (!obs.usable()) continue;
    ++used;
    (obs.found() ? complete : partial) += 1;
    ASSERT_EQ(obs.points_px.size(), static_cast<std::size_t>(kGrid.num_points()));
    ASSERT_EQ(obs.present.size(), obs.points_px.size());
    EXPECT_EQ(obs.status == GridStatus::partial, obs.num_present() < kGrid.num_points());
    // Every found point at its true index, up to the board's 180-degree symmetry (the same
    // symmetry for all of them), and near its true centre.
    bool any_symmetry = false;
    for (const auto& sym : syms) {
      double view_worst = 0.0;
      for (int k = 0; k < kGrid.num_points(); ++k) {
        if (!obs.present[static_cast<std::size_t>(k)]) continue;
        const Eigen::Vector2d truth = view.dots[static_cast<std::size_t>(sym[static_cast<std::size_t>(k)])].region_centroid_px;
        view_worst = std::max(view_worst, (obs.points_px[static_cast<std::size_t>(k)] - truth).norm());
      }
      if (view_worst < kMaxCentreErrorPx) {
        any_symmetry = true;
        worst = std::max(worst, view_worst);
      }
    }
    if (!any_symmetry) ++misordered;
    found_dots += obs.num_present();
  }
  std::cout << "periphery views: " << used << " of " << poses.size() << " used (" << complete << " complete, "
            << partial << " partial, " << found_dots << " dots; strict mode: " << strict_used
            << "), worst centre error " << worst << " px\n";
  EXPECT_GE(used, 11);
  EXPECT_GT(partial, 0) << "the set should hold views that only the partial path can use";
  EXPECT_EQ(misordered, 0);
  EXPECT_LT(worst, kMaxCentreErrorPx);
}

// calibrate() on views with points missing: the missing ones are ignored whatever they hold,
// never become residuals or outliers, and the parameters match the truth as with whole views.
TEST(PartialCalibration, ViewsWithMissingPointsCalibrateToTheTruth) {
  const CameraIntrinsics truth{CameraModel::opencv5, 1280, 1024, {1000.0, 1002.0, 641.0, 509.0, -0.2, 0.05, 0.0, 0.0, 0.0}};
  const GridSpec grid{GridKind::symmetric, 10, 8, 0.025, 0.0075};
  PoseSamplingOptions po;
  po.count = 10;
  po.max_tilt_deg = 45;
  po.seed = 3;
  const std::vector<Pose> poses = sample_board_poses(truth, grid, po);
  ASSERT_EQ(poses.size(), 10u);
  const auto obj = grid_object_points(grid);
  std::mt19937_64 rng(17);
  std::normal_distribution<double> noise(0.0, 0.02);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<ViewObservation> views;
  int missing = 0;
  for (std::size_t v = 0; v < poses.size(); ++v) {
    ViewObservation view;
    const bool partial = v % 2 == 1;
    for (std::size_t i = 0; i < obj.size(); ++i) {
      const auto p = project(truth, transform(poses[v], obj[i]));
      ASSERT_TRUE(p.has_value());
      const double nx = noise(rng);
      const double ny = noise(rng);
      const int row = static_cast<int>(i) / grid.cols, col = static_cast<int>(i) % grid.cols;
      // Partial views lose a corner of the board and a fifth of the other points.
      const double u = unit(rng);
      const bool gone = partial && (row + col < 4 || u < 0.2);
      view.present.push_back(!gone);
      // A missing point holds garbage: it must be ignored.
      view.points_px.push_back(gone ? Eigen::Vector2d(1e9, -1e9) : Eigen::Vector2d(*p + Eigen::Vector2d(nx, ny)));
      missing += gone ? 1 : 0;
    }
    if (!partial) view.present.clear();
    views.push_back(view);
  }
  ASSERT_GT(missing, 60);
  CalibrationOptions co;
  co.bias = BiasCorrection::none;  // the points are projected centres
  co.outlier_k_sigma = 3.0;
  const CalibrationResult r = calibrate(views, grid, truth.width, truth.height, co);
  ASSERT_TRUE(r.ok()) << r.message;
  // 0.02 px noise on ~600 points: the focal length to a few hundredths of a pixel.
  for (std::size_t i = 0; i < 4; ++i) EXPECT_NEAR(r.intrinsics.params[i], truth.params[i], 0.2) << i;
  EXPECT_NEAR(r.intrinsics.params[4], truth.params[4], 1e-3);
  EXPECT_LT(r.rms_reprojection_error_px, 0.03);
  for (std::size_t v = 0; v < views.size(); ++v)
    for (std::size_t i = 0; i < obj.size(); ++i)
      EXPECT_EQ(std::isfinite(r.residuals_px[v][i].x()), views[v].observed(i)) << v << " " << i;
  for (const PointIndex& o : r.outliers) EXPECT_TRUE(views[o.view].observed(o.point)) << o.view << " " << o.point;

  // A presence mask of the wrong size is bad input.
  std::vector<ViewObservation> bad = views;
  bad[1].present.pop_back();
  EXPECT_EQ(calibrate(bad, grid, truth.width, truth.height, co).status, CalibrationStatus::invalid_input);
}

// The writers list a partial grid's found points only (circlecal), or every point with the
// missing ones at level '-' (mrcal's corners cache).
TEST(PartialOutputs, DetectionsListTheFoundPointsOnly) {
  const GridSpec grid{GridKind::symmetric, 3, 2, 0.02, 0.005};
  ImageDetection d;
  d.path = "a.png";
  d.read_ok = true;
  d.observation.status = GridStatus::partial;
  for (int k = 0; k < grid.num_points(); ++k) {
    const bool found = k != 1 && k != 5;
    d.observation.points_px.emplace_back(found ? 10.0 * k : std::nan(""), found ? 1.0 + k : std::nan(""));
    d.observation.present.push_back(found);
  }
  const std::string ours = format_detections({d}, grid, DetectionsFormat::circlecal);
  EXPECT_EQ(ours, "# image row col x y\na.png 0 0 0.000000 1.000000\na.png 0 2 20.000000 3.000000\n"
                  "a.png 1 0 30.000000 4.000000\na.png 1 1 40.000000 5.000000\n");
  const std::string mrcal = format_detections({d}, grid, DetectionsFormat::mrcal);
  EXPECT_EQ(mrcal, "# filename x y level\na.png 0.000000 1.000000 0\na.png -1 -1 -\na.png 20.000000 3.000000 0\n"
                   "a.png 30.000000 4.000000 0\na.png 40.000000 5.000000 0\na.png -1 -1 -\n");
  EXPECT_EQ(mrcal.find("nan"), std::string::npos);
}

TEST(PartialConfig, DetectionPartialKey) {
  const std::string base =
      "images: [a.png]\ngrid: {kind: symmetric, cols: 4, rows: 3, spacing_m: 0.02, radius_m: 0.005}\n"
      "camera: {model: opencv5}\noutput: out\n";
  EXPECT_TRUE(parse_config(base, "c.yaml").partial);  // the default
  EXPECT_FALSE(parse_config(base + "detection: {partial: false}\n", "c.yaml").partial);
  EXPECT_TRUE(parse_config(base + "detection: {partial: true}\n", "c.yaml").partial);
  try {
    parse_config(base + "detection: {partial: maybe}\n", "c.yaml");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("c.yaml:5"), std::string::npos) << m;
    EXPECT_NE(m.find("detection.partial"), std::string::npos) << m;
  }
  EXPECT_THROW(parse_config(base + "detection: {partal: true}\n", "c.yaml"), Error);
}

// calib_circles detect: a grid with one dot painted out is printed without it ("partial" on
// stderr); --partial off refuses it.
TEST(PartialCli, DetectPrintsTheFoundPointsOrRefusesWithPartialOff) {
  const GridSpec grid{GridKind::symmetric, 5, 4, 0.03, 0.009};
  const CameraIntrinsics cam{CameraModel::pinhole, 800, 600, {700.0, 700.0, 399.5, 299.5}};
  Pose pose;
  pose.rotation_rad = {0.15, -0.1, 0.05};
  pose.translation_m = {-0.06, -0.045, 0.5};
  RenderedView view = render_grid_view(cam, pose, grid, ViewRenderOptions{});
  ASSERT_EQ(view.dots.size(), 20u);
  const int gone = 1 * grid.cols + 2;  // row 1, dot 2: inside the grid
  const Eigen::Vector2d c = view.dots[gone].region_centroid_px;
  for (int y = 0; y < view.image.height; ++y)
    for (int x = 0; x < view.image.width; ++x)
      if ((Eigen::Vector2d(x, y) - c).norm() < 20.0) view.image.at(x, y) = 210.0f;  // the board's grey
  TempDir dir;
  const std::string png = dir.file("view.png");
  write_png(png, view.image, SampleDepth::u8);
  auto data_rows = [](const std::string& out) {
    std::vector<std::string> rows;
    std::istringstream in(out);
    for (std::string line; std::getline(in, line);)
      if (!line.empty() && line[0] != '#') rows.push_back(line);
    return rows;
  };
  const auto on = run_app("detect --grid symmetric:5x4 '" + png + "'");
  ASSERT_EQ(on.exit_code, 0) << on.err;
  const auto rows = data_rows(on.out);
  ASSERT_EQ(rows.size(), 19u) << on.out;
  EXPECT_NE(on.err.find("partial: 19 of 20 dots"), std::string::npos) << on.err;
  // Every printed point is the truth's at its (row, col), up to the board's 180-degree turn.
  int direct = 0, turned = 0;
  for (const std::string& line : rows) {
    std::istringstream in(line);
    std::string name;
    int row = -1, col = -1;
    double x = 0, y = 0;
    in >> name >> row >> col >> x >> y;
    const int k = row * grid.cols + col;
    direct += (Eigen::Vector2d(x, y) - view.dots[k].region_centroid_px).norm() < 0.1 ? 1 : 0;
    turned += (Eigen::Vector2d(x, y) - view.dots[grid.num_points() - 1 - k].region_centroid_px).norm() < 0.1 ? 1 : 0;
  }
  EXPECT_EQ(std::max(direct, turned), 19);
  const auto off = run_app("detect --grid symmetric:5x4 --partial off '" + png + "'");
  ASSERT_EQ(off.exit_code, 0) << off.err;
  EXPECT_EQ(data_rows(off.out), std::vector<std::string>{png + " - - - -"});
  EXPECT_NE(off.err.find("found 19 of 20 dots"), std::string::npos) << off.err;
}
