// Every registered locator on exactly rendered dots, both polarities, and on bad input.
#include <circlecal/locate.hpp>
#include <circlecal/synth.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>

using namespace circlecal;

namespace {

// Largest centre error on clean 8-bit disks (r = 20 px, 10x10 sub-pixel offsets), per
// method. Each bound is about 2.5x the maximum measured by bench/locator_bench and well
// below the seed paper's published maximum for the same method (NOTES.md), so a regression
// to the seed's level, or a sign error (errors ~ 0.1 px and more), fails. circle_fit is the
// exception: pixel-level edge points carry +-0.5 px quantisation and its measured maximum
// is 0.099 px (seed: 0.071 px), so its bound only catches gross failures.
const std::map<std::string, double> kMaxErrorIdeal8bit = {
    {"model_fit", 0.002},  {"model_centroid", 0.002}, {"spatial_moment", 0.006}, {"ellipse_moment", 0.006}, {"edge_centroid", 0.006}, {"lyvers", 0.008},
    {"centroid", 0.002},   {"circle_fit", 0.15},      {"blob", 0.03},
};

DotHint hint_near(const Eigen::Vector2d& c, double r) {
  DotHint h;
  h.center_px = c + Eigen::Vector2d(0.31, -0.23);  // a candidate detector is this far off
  h.radius_px = 1.05 * r;
  return h;
}

double max_error_over_offsets(const Locator& loc, double dot, double bg, Polarity polarity, int* failures) {
  double worst = 0.0;
  for (int i = 0; i < 10; ++i) {
    for (int j = 0; j < 10; ++j) {
      DiskRenderOptions o;
      o.width = o.height = 101;
      o.center_px = {50.0 + i / 10.0, 50.0 + j / 10.0};
      o.radius_px = 20.0;
      o.dot_grey = dot;
      o.background_grey = bg;
      o.depth = SampleDepth::u8;
      const GrayImage img = render_disk(o);
      DotHint h = hint_near(o.center_px, o.radius_px);
      h.polarity = polarity;
      const LocateResult r = loc.locate(img, h);
      if (!r.ok()) {
        ++*failures;
        continue;
      }
      worst = std::max(worst, (r.center_px - o.center_px).norm());
    }
  }
  return worst;
}

}  // namespace

TEST(Locators, RegistryHasEveryRequiredMethodAndTheDefault) {
  const auto names = locator_names();
  for (const auto& [name, bound] : kMaxErrorIdeal8bit) {
    (void)bound;
    EXPECT_NE(std::find(names.begin(), names.end(), name), names.end()) << name;
    ASSERT_NE(make_locator(name), nullptr) << name;
    EXPECT_EQ(make_locator(name)->name(), name);
  }
  EXPECT_EQ(names.size(), kMaxErrorIdeal8bit.size()) << "a new locator needs a bound in this test";
  EXPECT_EQ(default_locator_name(), "model_centroid");
  EXPECT_EQ(make_locator("nosuch"), nullptr);
}

TEST(Locators, DarkDotsOnLightBackground) {
  for (const auto& [name, bound] : kMaxErrorIdeal8bit) {
    int failures = 0;
    const double worst = max_error_over_offsets(*make_locator(name), 50, 150, Polarity::dark, &failures);
    EXPECT_EQ(failures, 0) << name;
    EXPECT_LT(worst, bound) << name;
  }
}

TEST(Locators, LightDotsOnDarkBackgroundWithAutomaticPolarity) {
  for (const auto& [name, bound] : kMaxErrorIdeal8bit) {
    int failures = 0;
    const double worst = max_error_over_offsets(*make_locator(name), 150, 50, Polarity::automatic, &failures);
    EXPECT_EQ(failures, 0) << name;
    EXPECT_LT(worst, bound) << name;
  }
}

TEST(Locators, ResolvesPolarity) {
  DiskRenderOptions o;
  o.width = o.height = 61;
  o.center_px = {30.2, 29.9};
  o.radius_px = 12;
  o.dot_grey = 200;
  o.background_grey = 60;
  const GrayImage img = render_disk(o);
  for (const auto& name : locator_names()) {
    const LocateResult r = make_locator(name)->locate(img, hint_near(o.center_px, o.radius_px));
    ASSERT_TRUE(r.ok()) << name << ": " << r.message;
    EXPECT_EQ(r.polarity, Polarity::light) << name;
    EXPECT_NEAR(r.contrast, 140.0, 5.0) << name;
  }
}

TEST(Locators, EllipseLocatorsFindTheCentreOfTiltedDots) {
  // A pinhole view of a 60-degree tilted board: each dot's image is an exact ellipse, whose
  // centre is the region centroid. Big dots (semi-axes ~ 35 and ~ 17 px).
  CameraIntrinsics cam;
  cam.model = CameraModel::pinhole;
  cam.width = 640;
  cam.height = 480;
  cam.params = {800, 800, 319.5, 239.5};
  GridSpec grid{GridKind::symmetric, 3, 2, 0.06, 0.02};
  Pose pose;
  pose.rotation_rad = {60.0 * M_PI / 180.0, 0.0, 0.0};
  pose.translation_m = {-0.06, -0.02, 0.45};
  ViewRenderOptions ro;
  ro.depth = SampleDepth::u8;
  const RenderedView view = render_grid_view(cam, pose, grid, ro);
  ASSERT_EQ(view.dots.size(), 6u);
  for (const char* name : {"model_fit", "ellipse_moment"}) {
    const auto loc = make_locator(name);
    for (const RenderedDot& d : view.dots) {
      ASSERT_TRUE(d.in_frame);
      DotHint h;
      h.center_px = d.region_centroid_px + Eigen::Vector2d(0.4, 0.3);
      h.radius_px = 25.0;
      const LocateResult r = loc->locate(view.image, h);
      ASSERT_TRUE(r.ok()) << name << ": " << r.message;
      // Ellipse-model locators: within 0.01 px of the true ellipse centre on 8-bit images.
      EXPECT_LT((r.center_px - d.region_centroid_px).norm(), 0.01) << name;
      EXPECT_GT(r.ellipse.semi_axis_a_px / r.ellipse.semi_axis_b_px, 1.6) << name;
    }
  }
}

TEST(Locators, BadInputGetsAStatusNeverACrashOrGarbage) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  DiskRenderOptions o;
  o.width = o.height = 61;
  o.center_px = {30.0, 30.0};
  o.radius_px = 12;
  const GrayImage good = render_disk(o);
  GrayImage with_nan = good;
  with_nan.at(30, 20) = static_cast<float>(nan);
  const GrayImage constant(61, 61, 128.0f), saturated(61, 61, 255.0f), one(1, 1, 7.0f), empty;

  struct Case {
    const char* what;
    const GrayImage* image;
    DotHint hint;
  };
  DotHint centred = hint_near(o.center_px, o.radius_px);
  DotHint at_border = centred;
  at_border.center_px = {3.0, 30.0};
  DotHint nan_hint = centred;
  nan_hint.center_px.x() = nan;
  DotHint huge = centred;
  huge.radius_px = 1e7;
  DotHint tiny = centred;
  tiny.radius_px = 0.2;
  const Case cases[] = {
      {"empty image", &empty, centred},       {"1x1 image", &one, centred},
      {"constant image", &constant, centred}, {"saturated image", &saturated, centred},
      {"NaN pixel", &with_nan, centred},      {"dot at the border", &good, at_border},
      {"NaN hint", &good, nan_hint},          {"huge hint radius", &good, huge},
      {"tiny hint radius", &good, tiny},
  };
  for (const auto& name : locator_names()) {
    const auto loc = make_locator(name);
    for (const Case& c : cases) {
      const LocateResult r = loc->locate(*c.image, c.hint);
      EXPECT_FALSE(r.ok()) << name << " on " << c.what;
      EXPECT_FALSE(r.message.empty()) << name << " on " << c.what;
    }
    const LocateResult ok = loc->locate(good, centred);
    ASSERT_TRUE(ok.ok()) << name << ": " << ok.message;
    EXPECT_TRUE(ok.center_px.allFinite() && std::isfinite(ok.radius_px)) << name;
  }
}

TEST(Locators, OptionsAreValidated) {
  std::string why;
  LocatorOptions o;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.mask_size = 6;
  EXPECT_FALSE(o.IsValid(&why));
  o = LocatorOptions{};
  o.min_contrast = -1;
  EXPECT_FALSE(o.IsValid(&why));
  o = LocatorOptions{};
  o.window_scale = 0.5;
  EXPECT_FALSE(o.IsValid(&why));
  // A locator built with invalid options reports it instead of running.
  LocatorOptions bad;
  bad.mask_size = 4;
  DiskRenderOptions d;
  const LocateResult r = make_locator("spatial_moment", bad)->locate(render_disk(d), hint_near(d.center_px, 20));
  EXPECT_EQ(r.status, LocateStatus::invalid_input);
}

// Every locator locates every dot that is whole in the image with a little background
// around it: a single-dot crop (r = 20 in 64x64, 12 px of background), dots 4 px from each
// border of a larger image, and a dot beside a neighbour close to the border. Only a dot
// whose own outline is cut by the border is refused, as touches_border.
TEST(Locators, DotsNearTheBorderAreLocatedAndCutDotsRefused) {
  struct Scene {
    const char* what;
    int width, height;
    Eigen::Vector2d center;
    double radius;
    bool whole;
  };
  const Scene scenes[] = {
      {"r=20 crop 64x64", 64, 64, {31.6, 31.3}, 20.0, true},
      {"4 px from the left", 160, 120, {24.3, 60.2}, 20.0, true},
      {"4 px from the top", 160, 120, {80.2, 24.4}, 20.0, true},
      {"4 px from the right", 160, 120, {135.6, 60.3}, 20.0, true},
      {"4 px from the bottom", 160, 120, {80.4, 95.7}, 20.0, true},
      {"r=8, 3.5 px from a corner", 60, 60, {11.6, 11.4}, 8.0, true},
      {"cut by the left border", 160, 120, {12.3, 60.2}, 20.0, false},
      {"cut by the bottom border", 160, 120, {80.4, 110.0}, 20.0, false},
  };
  for (const auto& name : locator_names()) {
    const auto loc = make_locator(name);
    for (const Scene& s : scenes) {
      DiskRenderOptions o;
      o.width = s.width;
      o.height = s.height;
      o.center_px = s.center;
      o.radius_px = s.radius;
      o.blur_sigma_px = 0.7;
      o.depth = SampleDepth::u8;
      const LocateResult r = loc->locate(render_disk(o), hint_near(s.center, s.radius));
      if (s.whole) {
        ASSERT_TRUE(r.ok()) << name << " on " << s.what << ": " << r.message;
        // Within each method's clean-image bound (kMaxErrorIdeal8bit), with room for blur.
        EXPECT_LT((r.center_px - s.center).norm(), 2.0 * kMaxErrorIdeal8bit.at(name) + 0.01) << name << " on " << s.what;
      } else {
        EXPECT_FALSE(r.ok()) << name << " on " << s.what;
        EXPECT_EQ(r.status, LocateStatus::touches_border) << name << " on " << s.what << ": " << r.message;
      }
    }
  }
}
