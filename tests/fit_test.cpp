// Circle and ellipse fits on exact synthetic edge points.
#include "locate/fit.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using circlecal::locate_detail::fit_circle_kasa;
using circlecal::locate_detail::fit_ellipse_direct;

namespace {
std::vector<Eigen::Vector2d> ellipse_points(Eigen::Vector2d c, double a, double b, double angle, int n,
                                            double noise, unsigned seed, double arc = 2 * M_PI) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, noise);
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < n; ++i) {
    const double t = arc * i / n;
    const Eigen::Vector2d local(a * std::cos(t), b * std::sin(t));
    const Eigen::Vector2d rot(std::cos(angle) * local.x() - std::sin(angle) * local.y(),
                              std::sin(angle) * local.x() + std::cos(angle) * local.y());
    const double nx = g(rng);
    const double ny = g(rng);
    pts.push_back(c + rot + Eigen::Vector2d(nx, ny));
  }
  return pts;
}
}  // namespace

TEST(KasaFit, RecoversExactCircle) {
  const auto pts = ellipse_points({103.25, -7.5}, 20.0, 20.0, 0.0, 50, 0.0, 1);
  const auto fit = fit_circle_kasa(pts);
  ASSERT_TRUE(fit.has_value());
  EXPECT_NEAR(fit->center.x(), 103.25, 1e-9);  // exact points: rounding only
  EXPECT_NEAR(fit->center.y(), -7.5, 1e-9);
  EXPECT_NEAR(fit->radius, 20.0, 1e-9);
}

TEST(KasaFit, PartialArcWithNoiseIsUnbiasedToNoiseLevel) {
  // A half circle with 0.01 px noise: the centre error stays within a few noise sigmas.
  const auto pts = ellipse_points({50, 60}, 30.0, 30.0, 0.0, 400, 0.01, 7, M_PI);
  const auto fit = fit_circle_kasa(pts);
  ASSERT_TRUE(fit.has_value());
  EXPECT_LT((fit->center - Eigen::Vector2d(50, 60)).norm(), 0.01);
}

TEST(KasaFit, RejectsDegenerateInput) {
  EXPECT_FALSE(fit_circle_kasa({{0, 0}, {1, 1}}).has_value());
  EXPECT_FALSE(fit_circle_kasa({{0, 0}, {1, 1}, {2, 2}, {3, 3}}).has_value());  // collinear
}

TEST(EllipseFit, RecoversExactEllipse) {
  const double angle = 0.6;
  const auto pts = ellipse_points({640.3, 511.7}, 25.0, 12.0, angle, 80, 0.0, 1);
  const auto fit = fit_ellipse_direct(pts);
  ASSERT_TRUE(fit.has_value());
  EXPECT_NEAR(fit->center_px.x(), 640.3, 1e-7);  // rounding only, on centred/scaled data
  EXPECT_NEAR(fit->center_px.y(), 511.7, 1e-7);
  EXPECT_NEAR(fit->semi_axis_a_px, 25.0, 1e-7);
  EXPECT_NEAR(fit->semi_axis_b_px, 12.0, 1e-7);
  // The axis angle is defined modulo pi.
  EXPECT_NEAR(std::remainder(fit->angle_rad - angle, M_PI), 0.0, 1e-7);
}

TEST(EllipseFit, FirstAxisIsTheMajorOneWhateverTheOrientation) {
  for (double angle : {0.0, 0.4, 1.2, 1.9, 2.8}) {
    const auto fit = fit_ellipse_direct(ellipse_points({0, 0}, 30.0, 10.0, angle, 60, 0.0, 1));
    ASSERT_TRUE(fit.has_value());
    EXPECT_NEAR(fit->semi_axis_a_px, 30.0, 1e-7);
    EXPECT_NEAR(std::remainder(fit->angle_rad - angle, M_PI), 0.0, 1e-7);
  }
}

TEST(EllipseFit, CircleIsAnEllipseWithEqualAxes) {
  const auto pts = ellipse_points({10, 20}, 15.0, 15.0, 0.0, 60, 0.0, 1);
  const auto fit = fit_ellipse_direct(pts);
  ASSERT_TRUE(fit.has_value());
  EXPECT_NEAR(fit->semi_axis_a_px, 15.0, 1e-7);
  EXPECT_NEAR(fit->semi_axis_b_px, 15.0, 1e-7);
}

TEST(EllipseFit, RejectsTooFewOrCollinearPoints) {
  EXPECT_FALSE(fit_ellipse_direct({{0, 0}, {1, 0}, {0, 1}, {1, 1}, {2, 3}}).has_value());
  std::vector<Eigen::Vector2d> line;
  for (int i = 0; i < 20; ++i) line.emplace_back(i, 2 * i);
  EXPECT_FALSE(fit_ellipse_direct(line).has_value());
}
