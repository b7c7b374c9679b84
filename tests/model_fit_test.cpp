// The "model_fit" locator (lib/src/locate/model_fit.cpp): exact area-sampled, blurred
// ellipse model fitted by Levenberg-Marquardt. Noise-free accuracy on images rendered with
// the same exact coverage and, independently, by supersampling; sharp and blurred
// (render_disk's blur_sigma_px, gaussian_blur); noisy accuracy against Cramér-Rao bounds
// computed here by finite differences of the exact model and of the renderer; robustness of
// the start to rough hints, small elongated dots, neighbours and a board edge; bad input.

#include "locate/locators.hpp"
#include "locate/model_fit_mask.hpp"
#include "locate/model_fit_model.hpp"
#include "locate/model_fit_start.hpp"
#include "geometry/coverage.hpp"

#include <circlecal/locate.hpp>
#include <circlecal/synth.hpp>

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace {

using circlecal::DotHint;
using circlecal::GrayImage;
using circlecal::LocateResult;
using circlecal::LocateStatus;
using circlecal::Polarity;
using circlecal::coverage::ellipse_pixel_coverage;
using Eigen::Matrix2d;
using Eigen::Vector2d;

constexpr double kPi = 3.14159265358979323846;

Matrix2d ellipse_matrix(double a, double b, double theta) {
  Matrix2d R;
  R << std::cos(theta), -std::sin(theta), std::sin(theta), std::cos(theta);
  return R * Eigen::Vector2d(a, b).asDiagonal() * R.transpose();
}

GrayImage render_exact(int w, int h, const Vector2d& c, const Matrix2d& A, double dot, double bg) {
  GrayImage img(w, h, static_cast<float>(bg));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      img.at(x, y) = static_cast<float>(bg + (dot - bg) * ellipse_pixel_coverage(c, A, x, y));
    }
  }
  return img;
}

// Independent renderer: n x n point samples per pixel near the boundary (pixels whose
// corners are all inside are 1, pixels farther than r + sqrt(2)/2 from c are 0).
GrayImage render_supersampled_disk(int w, int h, const Vector2d& c, double r, double dot, double bg, int n) {
  GrayImage img(w, h, static_cast<float>(bg));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double dx = x - c.x(), dy = y - c.y();
      double cov;
      if (std::hypot(dx, dy) >= r + 0.7072) {
        cov = 0.0;
      } else if (std::hypot(std::abs(dx) + 0.5, std::abs(dy) + 0.5) <= r) {
        cov = 1.0;
      } else {
        int inside = 0;
        for (int i = 0; i < n; ++i) {
          const double sy = dy - 0.5 + (i + 0.5) / n;
          for (int j = 0; j < n; ++j) {
            const double sx = dx - 0.5 + (j + 0.5) / n;
            inside += sx * sx + sy * sy <= r * r;
          }
        }
        cov = static_cast<double>(inside) / (static_cast<double>(n) * n);
      }
      img.at(x, y) = static_cast<float>(bg + (dot - bg) * cov);
    }
  }
  return img;
}

std::unique_ptr<circlecal::Locator> locator() {
  return circlecal::make_model_fit_locator(circlecal::LocatorOptions{});
}

// A hint as a detector would give it: ~0.5 px off, radius 5% off.
DotHint rough_hint(const Vector2d& c, double r, Polarity polarity = Polarity::automatic) {
  DotHint hint;
  hint.center_px = Vector2d(std::round(c.x()) + 0.3, std::round(c.y()) - 0.4);
  hint.radius_px = 1.05 * r;
  hint.polarity = polarity;
  return hint;
}

// Cramér-Rao bound (px²) for (cx, cy) of the 7-parameter model
// I = h + k coverage(c, A), A = [[s11, s12], [s12, s22]], white noise sigma, all pixels of
// the image. Fisher information by central differences of the exact coverage.
Eigen::Vector2d cramer_rao_center(int w, int hgt, const Vector2d& c, const Matrix2d& A, double dot, double bg,
                                  double sigma) {
  const double k = dot - bg;
  Eigen::Matrix<double, 7, 7> J = Eigen::Matrix<double, 7, 7>::Zero();
  const double step = 1e-5;
  for (int y = 0; y < hgt; ++y) {
    for (int x = 0; x < w; ++x) {
      const double cov = ellipse_pixel_coverage(c, A, x, y);
      Eigen::Matrix<double, 7, 1> g;
      for (int p = 0; p < 5; ++p) {
        Vector2d cp = c, cm = c;
        Matrix2d Ap = A, Am = A;
        if (p < 2) {
          cp[p] += step;
          cm[p] -= step;
        } else if (p == 2) {
          Ap(0, 0) += step;
          Am(0, 0) -= step;
        } else if (p == 3) {
          Ap(0, 1) += step;
          Ap(1, 0) += step;
          Am(0, 1) -= step;
          Am(1, 0) -= step;
        } else {
          Ap(1, 1) += step;
          Am(1, 1) -= step;
        }
        g[p] = k * (ellipse_pixel_coverage(cp, Ap, x, y) - ellipse_pixel_coverage(cm, Am, x, y)) / (2 * step);
      }
      g[5] = 1.0;  // dI/dh
      g[6] = cov;  // dI/dk
      J += g * g.transpose() / (sigma * sigma);
    }
  }
  const Eigen::Matrix<double, 7, 7> C = J.inverse();
  return Eigen::Vector2d(C(0, 0), C(1, 1));
}

TEST(ModelFit, Name) { EXPECT_EQ(locator()->name(), "model_fit"); }

TEST(ModelFit, NoiseFreeCircleBothPolaritiesSubpixelGrid) {
  const auto loc = locator();
  const double r = 20.0;
  struct Greys {
    double dot, bg;
    Polarity hint, expect;
  };
  const Greys cases[] = {{50.0, 150.0, Polarity::automatic, Polarity::dark},
                         {150.0, 50.0, Polarity::automatic, Polarity::light},
                         {50.0, 150.0, Polarity::dark, Polarity::dark},
                         {150.0, 50.0, Polarity::light, Polarity::light}};
  double total_ms = 0.0;
  int fits = 0;
  for (const Greys& g : cases) {
    double max_err = 0.0, max_radius_err = 0.0, max_contrast_err = 0.0;
    for (int i = 0; i < 10; ++i) {
      for (int j = 0; j < 10; ++j) {
        const Vector2d c(40.0 + 0.1 * i + 0.03, 41.0 + 0.1 * j + 0.07);
        const GrayImage img = render_exact(82, 84, c, r * Matrix2d::Identity(), g.dot, g.bg);
        const auto t0 = std::chrono::steady_clock::now();
        const LocateResult res = loc->locate(img, rough_hint(c, r, g.hint));
        total_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        ++fits;
        ASSERT_TRUE(res.ok()) << static_cast<int>(res.status) << " " << res.message;
        EXPECT_EQ(res.polarity, g.expect);
        max_err = std::max(max_err, (res.center_px - c).norm());
        max_radius_err = std::max(max_radius_err, std::abs(res.radius_px - r));
        max_contrast_err = std::max(max_contrast_err, std::abs(res.contrast - 100.0));
      }
    }
    // The model is exact; what remains is float32 pixel storage (~1e-5 grey) and the
    // convergence tolerance (1e-9 px). 1e-4 px is the brief's bar, far above both.
    EXPECT_LT(max_err, 1e-4);
    EXPECT_LT(max_radius_err, 1e-4);
    EXPECT_LT(max_contrast_err, 1e-3);  // grey levels; same reasoning
    std::printf("[model_fit] circle r=20 dot=%g bg=%g: max centre error %.3g px, radius %.3g px\n", g.dot, g.bg,
                max_err, max_radius_err);
  }
  std::printf("[model_fit] mean time per dot (r=20): %.3f ms\n", total_ms / fits);
}

TEST(ModelFit, NoiseFreeEllipseSubpixelGrid) {
  const auto loc = locator();
  const double a = 25.0, b = 12.0, theta = kPi / 6;
  const Matrix2d A = ellipse_matrix(a, b, theta);
  double max_err = 0.0, max_axis_err = 0.0, max_angle_err = 0.0;
  double total_ms = 0.0;
  for (int i = 0; i < 10; ++i) {
    for (int j = 0; j < 10; ++j) {
      const Vector2d c(45.0 + 0.1 * i + 0.05, 44.0 + 0.1 * j + 0.02);
      const GrayImage img = render_exact(90, 90, c, A, 50.0, 150.0);
      DotHint hint = rough_hint(c, 0.5 * (a + b));  // mean semi-axis, as locate.hpp says
      const auto t0 = std::chrono::steady_clock::now();
      const LocateResult res = loc->locate(img, hint);
      total_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      ASSERT_TRUE(res.ok()) << static_cast<int>(res.status) << " " << res.message;
      max_err = std::max(max_err, (res.center_px - c).norm());
      max_axis_err = std::max({max_axis_err, std::abs(res.ellipse.semi_axis_a_px - a),
                               std::abs(res.ellipse.semi_axis_b_px - b)});
      max_angle_err = std::max(max_angle_err, std::abs(res.ellipse.angle_rad - theta));
      EXPECT_NEAR(res.radius_px, std::sqrt(a * b), 1e-4);
    }
  }
  // As for circles: exact model, float32 pixels.
  EXPECT_LT(max_err, 1e-4);
  EXPECT_LT(max_axis_err, 1e-4);
  EXPECT_LT(max_angle_err, 1e-5);  // rad; 1e-4 px at the 12-25 px axes
  std::printf("[model_fit] ellipse 25x12 @30deg: max centre error %.3g px, axes %.3g px, angle %.3g rad; %.3f ms/dot\n",
              max_err, max_axis_err, max_angle_err, total_ms / 100);
}

TEST(ModelFit, IndependentSupersampledDisk) {
  // Not circular: the image comes from point sampling, 256 x 256 per boundary pixel.
  const auto loc = locator();
  const double r = 20.0;
  double max_err = 0.0;
  for (int t = 0; t < 5; ++t) {
    const Vector2d c(40.0 + 0.19 * t + 0.02, 40.5 - 0.17 * t);
    const GrayImage img = render_supersampled_disk(82, 82, c, r, 50.0, 150.0, 256);
    const LocateResult res = loc->locate(img, rough_hint(c, r));
    ASSERT_TRUE(res.ok()) << static_cast<int>(res.status) << " " << res.message;
    max_err = std::max(max_err, (res.center_px - c).norm());
    EXPECT_NEAR(res.radius_px, r, 1e-3);
  }
  // Per-pixel supersampling error ~1e-4 of coverage, mostly averaging out over ~200 edge
  // pixels: 1e-3 px is the brief's tolerance for this resolution.
  EXPECT_LT(max_err, 1e-3);
  std::printf("[model_fit] supersampled disk: max centre error %.3g px\n", max_err);
}

TEST(ModelFit, NoisyCircleReachesCramerRaoBound) {
  const auto loc = locator();
  const double r = 20.0, dot = 50.0, bg = 150.0, sigma = 1.0;
  const int w = 82, h = 82;
  std::mt19937_64 rng(20240601);
  std::uniform_real_distribution<double> offset(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, sigma);
  double sum_err2 = 0.0, sum_crb = 0.0;
  double crb_x_first = 0.0;
  const int trials = 30;
  for (int t = 0; t < trials; ++t) {
    const double cx = 40.0 + offset(rng);
    const double cy = 40.0 + offset(rng);
    const Vector2d c(cx, cy);
    const Matrix2d A = r * Matrix2d::Identity();
    GrayImage img = render_exact(w, h, c, A, dot, bg);
    for (float& v : img.pixels) v = static_cast<float>(v + noise(rng));
    const LocateResult res = loc->locate(img, rough_hint(c, r));
    ASSERT_TRUE(res.ok()) << static_cast<int>(res.status) << " " << res.message;
    const Vector2d crb = cramer_rao_center(w, h, c, A, dot, bg, sigma);
    if (t == 0) crb_x_first = std::sqrt(crb.x());
    sum_err2 += (res.center_px - c).squaredNorm();
    sum_crb += crb.sum();
  }
  // NOTES.md: about 0.0013 px per axis for r = 20, k = 100, sigma = 1.
  EXPECT_NEAR(crb_x_first, 0.0013, 0.0002);
  const double ratio = std::sqrt(sum_err2 / sum_crb);
  std::printf("[model_fit] noisy r=20 sigma=1: RMS error / CRB = %.3f (CRB %.5f px per axis)\n", ratio,
              crb_x_first);
  // 60 squared errors (x and y of 30 trials): the RMS ratio of an efficient estimator has a
  // relative spread of ~1/sqrt(120) = 9%, so [0.7, 1.3] is > 3 sigma on each side.
  EXPECT_LT(ratio, 1.3);
  EXPECT_GT(ratio, 0.7);
}

// Uneven light: background and contrast both affine across the dot (an additive and a
// multiplicative gradient) is inside the affine model, so the fit is exact again; with the
// light held even (the model of earlier versions) the same image is biased. The tied model
// (one gain on both) does not hold the additive part: it lands between the two.
TEST(ModelFit, AffineLightIsInsideTheModel) {
  circlecal::LocatorOptions even, free, tied;
  even.light = circlecal::LightModel::even;
  free.light = circlecal::LightModel::affine;
  tied.light = circlecal::LightModel::tied;
  const auto affine = circlecal::make_model_fit_locator(free);
  const auto constant = circlecal::make_model_fit_locator(even);
  const auto one_gain = circlecal::make_model_fit_locator(tied);
  double worst_tied = 0.0;
  double worst_affine = 0.0, worst_constant = 0.0;
  for (int t = 0; t < 6; ++t) {
    const Vector2d c(40.0 + 0.17 * t, 41.0 - 0.13 * t);
    const Matrix2d A = ellipse_matrix(22.0, 14.0, 0.3 + 0.5 * t);
    // 20% of the contrast per dot diameter, in a direction that turns with t.
    const double angle = 0.9 * t, gx = std::cos(angle), gy = std::sin(angle);
    GrayImage img(84, 84, 0.0f);
    for (int y = 0; y < img.height; ++y) {
      for (int x = 0; x < img.width; ++x) {
        const double s = (gx * (x - c.x()) + gy * (y - c.y())) / 44.0;
        const double bg = 150.0 * (1.0 + 0.2 * s) + 5.0 * s;  // light x reflectance + an offset
        const double k = -100.0 * (1.0 + 0.2 * s);
        img.at(x, y) = static_cast<float>(bg + k * ellipse_pixel_coverage(c, A, x, y));
      }
    }
    const LocateResult a = affine->locate(img, rough_hint(c, 18.0));
    const LocateResult b = constant->locate(img, rough_hint(c, 18.0));
    const LocateResult g = one_gain->locate(img, rough_hint(c, 18.0));
    ASSERT_TRUE(a.ok()) << a.message;
    ASSERT_TRUE(b.ok()) << b.message;
    ASSERT_TRUE(g.ok()) << g.message;
    worst_affine = std::max(worst_affine, (a.center_px - c).norm());
    worst_constant = std::max(worst_constant, (b.center_px - c).norm());
    worst_tied = std::max(worst_tied, (g.center_px - c).norm());
  }
  std::printf("[model_fit] 20%%-per-diameter light gradient + offset: worst centre error %.2g px (tied %.3g, even-light "
              "model %.3g px)\n", worst_affine, worst_tied, worst_constant);
  EXPECT_LT(worst_affine, 1e-5);
  EXPECT_GT(worst_constant, 100.0 * worst_affine);
  EXPECT_LT(worst_tied, 0.5 * worst_constant);
}

// Illumination alone (one gain on background and dot, a 20%-per-diameter ramp) is inside the
// tied model, for dark and light dots alike.
TEST(ModelFit, TiedLightIsInsideTheModel) {
  circlecal::LocatorOptions tied;
  tied.light = circlecal::LightModel::tied;
  const auto one_gain = circlecal::make_model_fit_locator(tied);
  double worst = 0.0;
  for (int t = 0; t < 6; ++t) {
    const Vector2d c(40.0 + 0.17 * t, 41.0 - 0.13 * t);
    const Matrix2d A = ellipse_matrix(22.0, 14.0, 0.3 + 0.5 * t);
    const double angle = 0.9 * t, gx = std::cos(angle), gy = std::sin(angle);
    const bool dark = t % 2 == 0;
    GrayImage img(84, 84, 0.0f);
    for (int y = 0; y < img.height; ++y) {
      for (int x = 0; x < img.width; ++x) {
        const double gain = 1.0 + 0.2 * (gx * (x - c.x()) + gy * (y - c.y())) / 44.0;
        const double board = dark ? 150.0 : 30.0, dot = dark ? 50.0 : 180.0;
        img.at(x, y) = static_cast<float>(gain * (board + (dot - board) * ellipse_pixel_coverage(c, A, x, y)));
      }
    }
    const LocateResult r = one_gain->locate(img, rough_hint(c, 18.0));
    ASSERT_TRUE(r.ok()) << r.message;
    worst = std::max(worst, (r.center_px - c).norm());
  }
  std::printf("[model_fit] 20%%-per-diameter illumination ramp: worst centre error %.2g px\n", worst);
  EXPECT_LT(worst, 1e-5);
}

// The four light slopes cost the centre little precision on evenly lit dots: the RMS error
// with them free is within 10% of the RMS error with them held at 0, on the same images.
TEST(ModelFit, AffineLightCostsLittlePrecisionOnEvenLight) {
  circlecal::LocatorOptions even;
  even.light = circlecal::LightModel::even;
  const auto affine = locator();
  const auto constant = circlecal::make_model_fit_locator(even);
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> offset(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 1.0);
  double e_affine = 0.0, e_constant = 0.0;
  const int trials = 150;
  for (int t = 0; t < trials; ++t) {
    const double ox = offset(rng), oy = offset(rng);
    const Vector2d c(40.0 + ox, 40.0 + oy);
    GrayImage img = render_exact(82, 82, c, 20.0 * Matrix2d::Identity(), 50.0, 150.0);
    for (float& v : img.pixels) v = static_cast<float>(v + noise(rng));
    const LocateResult a = affine->locate(img, rough_hint(c, 20.0));
    const LocateResult b = constant->locate(img, rough_hint(c, 20.0));
    ASSERT_TRUE(a.ok() && b.ok());
    e_affine += (a.center_px - c).squaredNorm();
    e_constant += (b.center_px - c).squaredNorm();
  }
  const double ratio = std::sqrt(e_affine / e_constant);
  std::printf("[model_fit] even light, r=20, 40 dB: RMS error with affine light / with even light = %.3f\n", ratio);
  EXPECT_LT(ratio, 1.1);
}

TEST(ModelFit, NoisyEllipseNearCramerRaoBound) {
  const auto loc = locator();
  const double dot = 150.0, bg = 50.0, sigma = 1.0;
  const Matrix2d A = ellipse_matrix(25.0, 12.0, kPi / 6);
  const int w = 90, h = 90;
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> offset(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, sigma);
  double sum_err2 = 0.0, sum_crb = 0.0;
  for (int t = 0; t < 30; ++t) {
    const double cx = 44.0 + offset(rng);
    const double cy = 45.0 + offset(rng);
    const Vector2d c(cx, cy);
    GrayImage img = render_exact(w, h, c, A, dot, bg);
    for (float& v : img.pixels) v = static_cast<float>(v + noise(rng));
    const LocateResult res = loc->locate(img, rough_hint(c, 18.5, Polarity::light));
    ASSERT_TRUE(res.ok()) << static_cast<int>(res.status) << " " << res.message;
    sum_err2 += (res.center_px - c).squaredNorm();
    sum_crb += cramer_rao_center(w, h, c, A, dot, bg, sigma).sum();
  }
  const double ratio = std::sqrt(sum_err2 / sum_crb);
  std::printf("[model_fit] noisy ellipse sigma=1: RMS error / CRB = %.3f\n", ratio);
  EXPECT_LT(ratio, 1.3);  // same statistics as the circle case
  EXPECT_GT(ratio, 0.7);
}

TEST(ModelFit, NeighbouringDotsOfADenseGridAreMaskedOut) {
  // Spacing 2.5 r: the neighbours' edges are 1.5 r from the centre, inside the fit disc
  // (radius 1.6 r + 2). Without masking them the centre moves by ~5e-3 px.
  const auto loc = locator();
  const double r = 20.0, spacing = 2.5 * r;
  const Vector2d c(100.37, 99.71);
  GrayImage img(200, 200, 150.0f);
  for (int y = 0; y < 200; ++y) {
    for (int x = 0; x < 200; ++x) {
      double cov = 0.0;
      for (int i = -1; i <= 1; ++i) {
        for (int j = -1; j <= 1; ++j) {
          cov += ellipse_pixel_coverage(c + spacing * Vector2d(i, j), r * Matrix2d::Identity(), x, y);
        }
      }
      img.at(x, y) = static_cast<float>(150.0 - 100.0 * cov);
    }
  }
  const LocateResult res = loc->locate(img, rough_hint(c, r));
  ASSERT_TRUE(res.ok()) << static_cast<int>(res.status) << " " << res.message;
  EXPECT_LT((res.center_px - c).norm(), 1e-4);  // as noise-free: exact once masked
  EXPECT_NEAR(res.radius_px, r, 1e-4);
}

// ---------------------------------------------------------------------------------------
// Blur and start: named tolerances.

// The brief's bar for blurred dots, noise-free. 8-bit rounding alone acts like noise of
// 0.29 grey: ~0.0009 px RMS at blur 2 px (r = 20), ~0.0027 px for the worst of 100 phases.
constexpr double kBlurredMaxErrorPx = 0.003;
// Noise-free float32 images of the exact model: float storage (~1e-5 grey), the renderer's
// kernel tail beyond 4 sigma (~1e-5 of the weight) and the 1e-8 px convergence tolerance
// remain; the worst measured is 5e-7 px.
constexpr double kExactModelTolPx = 1e-5;
// The fitted blur sigma on the same images: measured <= 9e-5 px (sigma is ~30x less well
// determined than the centre).
constexpr double kExactSigmaTolPx = 1e-3;
// Sharp images: fitted t <= 0.004, i.e. sigma < 0.3 px (neighbour taps below 0.4%).
constexpr double kSharpSigmaMaxPx = 0.3;
// RMS error / CRB over 30 trials (60 squared errors): an efficient estimator's ratio has a
// ~9% spread, so [0.7, 1.3] is > 3 sigma on each side.
constexpr double kCrbRatioMin = 0.7, kCrbRatioMax = 1.3;

// The definition of the chessboard dilation by r: a flag within r along both axes.
std::vector<std::uint8_t> chessboard_dilation(const std::vector<std::uint8_t>& in, int side, int height, int r) {
  std::vector<std::uint8_t> out(in.size(), 0);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < side; ++x) {
      bool want = false;
      for (int yy = std::max(0, y - r); yy <= std::min(height - 1, y + r) && !want; ++yy)
        for (int xx = std::max(0, x - r); xx <= std::min(side - 1, x + r) && !want; ++xx)
          want = in[static_cast<std::size_t>(yy) * side + xx] != 0;
      out[static_cast<std::size_t>(y) * side + x] = want;
    }
  return out;
}

TEST(ModelFit, ClutterMaskDilationIsTheChessboardDilation) {
  // The clutter mask grows its seeds' runs by a chessboard dilation (dilate_runs,
  // model_fit_start.cpp): checked against the definition on sparse and dense random flags,
  // flags on the borders, an empty image, and dilations wider than the image.
  namespace mf = circlecal::model_fit_detail;
  std::mt19937 rng(17);
  for (int trial = 0; trial < 40; ++trial) {
    const int side = 1 + static_cast<int>(rng() % 60), height = 1 + static_cast<int>(rng() % 60);
    const int r = trial % 10 == 9 ? 55 + static_cast<int>(rng() % 20) : static_cast<int>(rng() % 7);  // some r > the image
    const double density = trial % 4 == 0 ? 0.0 : (trial % 4 == 1 ? 0.002 : (trial % 4 == 2 ? 0.03 : 0.3));
    std::vector<std::uint8_t> in(static_cast<std::size_t>(side) * height, 0);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (auto& f : in) f = u(rng) < density;
    if (trial % 5 == 3) in.front() = in.back() = 1;
    // The flags as runs (one per flag: dilate_runs must merge them), dilated, as flags.
    mf::RowRuns runs, grown;
    runs.reset(height);
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < side; ++x)
        if (in[static_cast<std::size_t>(y) * side + x]) runs.add(x, x + 1, 0, side);
      runs.end_row();
    }
    std::vector<std::uint64_t> scratch;
    mf::dilate_runs(runs, side, height, r, &scratch, &grown);
    ASSERT_EQ(static_cast<int>(grown.off.size()), height + 1);
    std::vector<std::uint8_t> out(in.size(), 0);
    bool disjoint = true;
    for (int y = 0; y < height; ++y)
      for (int k = grown.off[y]; k < grown.off[y + 1]; ++k) {
        const mf::Run& g = grown.runs[k];
        disjoint = disjoint && g.a < g.b && g.a >= 0 && g.b <= side && (k == grown.off[y] || grown.runs[k - 1].b < g.a);
        for (int x = std::max(0, g.a); x < std::min(side, g.b); ++x) out[static_cast<std::size_t>(y) * side + x] = 1;
      }
    EXPECT_TRUE(disjoint) << "trial " << trial << ": runs not sorted, disjoint and maximal";
    const std::vector<std::uint8_t> want = chessboard_dilation(in, side, height, r);
    int mismatches = 0, set = 0;
    for (std::size_t k = 0; k < in.size(); ++k) {
      mismatches += out[k] != want[k];
      set += want[k];
    }
    EXPECT_EQ(mismatches, 0) << "trial " << trial << ": " << side << "x" << height << ", r = " << r << ", " << set
                             << " flags after dilation";
  }
}

TEST(ModelFit, ClutterMaskIsItsDefinitionPixelByPixel) {
  // build_mask (model_fit_mask.cpp) skips chords, rows and columns it can prove hold no seed
  // or are wholly inside or outside a zone; checked here against the definition (model_fit_mask.hpp)
  // tested at every pixel: seeds beyond far_u with v > 0.5 and a 3x3 sum of v above 4.5, in
  // the window grown by the dilation and one pixel (within the image), dilated, kept beyond
  // near_u within the window. Dark and light dots, tilted, with neighbours and a board edge
  // in the window and beyond its edges, under even light and under light slopes strong
  // enough that some rows of the window hold no dot-like pixel and others do; some windows
  // at the image's edge (clipped, as the locator clips them).
  namespace mf = circlecal::model_fit_detail;
  std::mt19937 rng(29);
  std::normal_distribution<double> noise(0.0, 2.0);
  int seeded_cases = 0, outside_seeded = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const bool dark = trial % 2 == 0;
    const double slope = trial % 4 < 2 ? 0.0 : 25.0;  // grey per window radius
    const double r = 12.0 + (trial % 16), spacing = (2.3 + 0.03 * (trial % 8)) * r, angle = 0.3 * trial;
    const int half = static_cast<int>(std::ceil(1.6 * r + 2.0));
    // Trials 16..19: the dot near a corner of the image, so its window is clipped there.
    const bool at_edge = trial >= 16;
    const Vector2d c = at_edge ? Vector2d(trial % 2 ? half - 3.4 : 169.0 - half + 3.3, trial < 18 ? half - 2.6 : 169.0 - half + 2.8)
                               : Vector2d(80.3 + 0.11 * trial, 79.6 - 0.07 * trial);
    const double bg = dark ? 160.0 : 60.0, dot = dark ? 50.0 : 190.0;
    GrayImage img(170, 170, 0.0f);
    for (int y = 0; y < 170; ++y)
      for (int x = 0; x < 170; ++x) {
        double cov = 0.0;
        for (int i = -1; i <= 1; ++i)
          for (int j = -1; j <= 1; ++j)
            if ((i != 0 || j != 0) && (trial + i + 2 * j) % 3 != 0)
              cov += ellipse_pixel_coverage(c + spacing * Vector2d(i + 0.1 * j, j), r * Matrix2d::Identity(), x, y);
        if (trial % 5 == 4 && x + 0.4 * y > 175.0) cov = 1.0;  // a board edge
        const double light = 1.0 + slope * ((x - c.x()) - 0.5 * (y - c.y())) / (200.0 * r);
        img.at(x, y) = static_cast<float>(light * (bg + (dot - bg) * std::min(cov, 1.0)) + noise(rng));
      }
    mf::Window w;
    w.x0 = std::max(0, static_cast<int>(c.x()) - half);
    w.y0 = std::max(0, static_cast<int>(c.y()) - half);
    w.x1 = std::min(169, static_cast<int>(c.x()) + half);
    w.y1 = std::min(169, static_cast<int>(c.y()) + half);
    w.cx = c.x();
    w.cy = c.y();
    w.radius = 1.6 * r + 2.0;
    mf::Params x = mf::Params::Zero();
    x[mf::kCx] = c.x();
    x[mf::kCy] = c.y();
    mf::set_axes(r * (1.0 + 0.02 * trial), r, angle, &x);
    x[mf::kT] = mf::t_of_sigma(0.6 + 0.1 * (trial % 16));
    x[mf::kH] = bg;
    x[mf::kK] = dot - bg;
    const double g = slope / 200.0;  // the light's gain per window radius along x and y
    x[mf::kHx] = bg * g * w.radius / r;
    x[mf::kHy] = -0.5 * bg * g * w.radius / r;
    x[mf::kKx] = (dot - bg) * g * w.radius / r;
    x[mf::kKy] = -0.5 * (dot - bg) * g * w.radius / r;
    std::vector<std::uint8_t> mask;
    mf::build_mask(img, w, x, &mask);
    // The definition, on the frame E: the window grown by the dilation + 1, within the image.
    const int side = w.side(), height = w.y1 - w.y0 + 1;
    const Eigen::Matrix2d M = mf::matrix_of(x).inverse();
    const mf::SymEigen e = mf::sym_eigen(x[mf::kS11], x[mf::kS12], x[mf::kS22]);
    const double sigma = mf::sigma_of_t(x[mf::kT]);
    const int grow = 2 + static_cast<int>(std::ceil(2.0 * sigma));
    const double bb = std::max(e.small, 0.5);
    const double far_u = 1.0 + (3.0 + 2.0 * sigma) / bb, near_u = 1.0 + (1.0 + sigma) / bb;
    const mf::Light light(x, w);
    const int ex0 = std::max(0, w.x0 - grow - 1), ey0 = std::max(0, w.y0 - grow - 1);
    const int ex1 = std::min(169, w.x1 + grow + 1), ey1 = std::min(169, w.y1 + grow + 1);
    const int eside = ex1 - ex0 + 1, eheight = ey1 - ey0 + 1;
    const auto unit_d2 = [&](int px, int py) { return (M * (Vector2d(px, py) - c)).squaredNorm(); };
    const auto v = [&](int px, int py) { return (img.at(px, py) - light.background(px, py)) / light.contrast(px, py); };
    std::vector<std::uint8_t> seed(static_cast<std::size_t>(eside) * eheight, 0);
    int seeds = 0;
    for (int er = 1; er + 1 < eheight; ++er)
      for (int eq = 1; eq + 1 < eside; ++eq) {
        const int px = ex0 + eq, py = ey0 + er;
        if (!(unit_d2(px, py) > far_u * far_u) || !(v(px, py) > 0.5)) continue;
        double sum = 0.0;
        for (int dr = -1; dr <= 1; ++dr) sum += v(px - 1, py + dr) + v(px, py + dr) + v(px + 1, py + dr);
        if (sum > 4.5) {
          seed[static_cast<std::size_t>(er) * eside + eq] = 1, ++seeds;
          outside_seeded += px < w.x0 || px > w.x1 || py < w.y0 || py > w.y1;
        }
      }
    seeded_cases += seeds > 0;
    const std::vector<std::uint8_t> grown = chessboard_dilation(seed, eside, eheight, grow);
    // An empty mask leaves nothing out.
    ASSERT_TRUE(mask.empty() || mask.size() == w.size()) << mask.size();
    if (mask.empty()) mask.assign(w.size(), 0);
    int mismatches = 0, masked = 0;
    for (int rr = 0; rr < height; ++rr)
      for (int q = 0; q < side; ++q) {
        const std::size_t k = static_cast<std::size_t>(rr) * side + q;
        const int px = w.x0 + q, py = w.y0 + rr;
        if ((px - w.cx) * (px - w.cx) + (py - w.cy) * (py - w.cy) > w.radius * w.radius) continue;  // off the fit disc
        const bool want =
            grown[static_cast<std::size_t>(py - ey0) * eside + (px - ex0)] && unit_d2(px, py) > near_u * near_u;
        mismatches += (mask[k] != 0) != want;
        masked += want;
      }
    EXPECT_EQ(mismatches, 0) << "trial " << trial << ": " << seeds << " seeds, " << masked << " masked pixels";
  }
  EXPECT_GE(seeded_cases, 15);  // the neighbours do reach into the windows
  EXPECT_GT(outside_seeded, 100);  // and beyond their edges
}

TEST(ModelFit, WindowUnionIsTheUnionOverRows) {
  // The model's run lists are dilated down the columns by window_union (model_fit_model.hpp):
  // checked against a per-cell union over rows [y - R, y + R], clipped to [0, width), as
  // maximal runs, on random runs (overlapping, touching, past either end, across words).
  using circlecal::model_fit_detail::Run;
  using circlecal::model_fit_detail::RowRuns;
  std::mt19937 rng(23);
  std::vector<std::uint64_t> scratch;
  for (int trial = 0; trial < 60; ++trial) {
    const int rows = 1 + static_cast<int>(rng() % 40), width = 1 + static_cast<int>(rng() % 200);
    const int R = static_cast<int>(rng() % 6);
    RowRuns in;
    in.reset(rows);
    for (int y = 0; y < rows; ++y) {
      const int n = static_cast<int>(rng() % 4);
      for (int k = 0; k < n; ++k) {
        const int a = static_cast<int>(rng() % (width + 20)) - 10;
        in.runs.push_back({a, a + 1 + static_cast<int>(rng() % 70)});
      }
      in.end_row();
    }
    const int y_begin = static_cast<int>(rng() % rows), y_end = y_begin + static_cast<int>(rng() % (rows - y_begin + 1));
    RowRuns out;
    circlecal::model_fit_detail::window_union(in, R, y_begin, y_end, width, &scratch, &out);
    ASSERT_EQ(out.off.size(), static_cast<std::size_t>(y_end - y_begin) + 1) << "trial " << trial;
    int wrong_rows = 0;
    for (int y = y_begin; y < y_end; ++y) {
      std::vector<char> cell(static_cast<std::size_t>(width), 0);
      for (int r = std::max(0, y - R); r <= std::min(rows - 1, y + R); ++r)
        for (int k = in.off[r]; k < in.off[r + 1]; ++k)
          for (int x = std::max(0, in.runs[k].a); x < std::min(width, in.runs[k].b); ++x) cell[x] = 1;
      std::vector<Run> want;
      for (int x = 0; x < width; ++x) {
        if (!cell[x]) continue;
        if (!want.empty() && want.back().b == x) ++want.back().b;
        else want.push_back({x, x + 1});
      }
      const int o = y - y_begin;
      const std::vector<Run> got(out.runs.begin() + out.off[o], out.runs.begin() + out.off[o + 1]);
      bool same = got.size() == want.size();
      for (std::size_t i = 0; same && i < got.size(); ++i) same = got[i].a == want[i].a && got[i].b == want[i].b;
      wrong_rows += !same;
    }
    EXPECT_EQ(wrong_rows, 0) << "trial " << trial << ": " << rows << " rows, width " << width << ", R = " << R;
  }
}

TEST(ModelFit, BlurKernelIsEvenBitForBit) {
  // The model's blur passes fold the taps +m and -m into one product (model_fit_model.cpp),
  // which is only the same sum if the kernel and its t-derivative are even to the bit; and
  // the kernel sums to 1 (its derivative to 0) over the blur range the fit uses.
  int checked = 0;
  for (double sigma = 0.3; sigma <= 6.0; sigma *= 1.07) {
    for (double t : {circlecal::model_fit_detail::t_of_sigma(sigma), -0.1}) {
      const circlecal::model_fit_detail::Kernel K = circlecal::model_fit_detail::make_kernel(t);
      const int R = K.radius;
      double sum = 0.0, dsum = 0.0;
      for (int m = -R; m <= R; ++m) {
        sum += K.w[m + R];
        dsum += K.dw[m + R];
      }
      EXPECT_NEAR(sum, 1.0, 1e-12) << "sigma " << sigma << ", t " << t;
      EXPECT_NEAR(dsum, 0.0, 1e-9) << "sigma " << sigma << ", t " << t;
      for (int m = 1; m <= R; ++m) {
        EXPECT_EQ(K.w[R + m], K.w[R - m]) << "t " << t << ", m " << m;
        EXPECT_EQ(K.dw[R + m], K.dw[R - m]) << "t " << t << ", m " << m;
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 80);
}

TEST(ModelFit, BlurredDotWithAnIndependentBlur) {
  // A separable Gaussian blur written here (not OpenCV's): kernel radius 4 at sigma 1 px,
  // the same taps the model keeps (it drops taps below e^-11.5 of the centre one).
  const auto loc = locator();
  const double r = 20.0, psf = 1.0;
  const int R = 4;
  std::vector<double> kernel(2 * R + 1);
  double ksum = 0.0;
  for (int i = -R; i <= R; ++i) ksum += kernel[i + R] = std::exp(-0.5 * i * i / (psf * psf));
  for (double& v : kernel) v /= ksum;
  double max_err = 0.0, max_sigma_err = 0.0;
  for (int t = 0; t < 6; ++t) {
    const Vector2d c(40.0 + 0.17 * t + 0.01, 40.9 - 0.13 * t);
    const GrayImage sharp = render_exact(82, 82, c, r * Matrix2d::Identity(), 50.0, 150.0);
    GrayImage tmp = sharp, img = sharp;
    for (int y = 0; y < 82; ++y) {
      for (int x = R; x < 82 - R; ++x) {
        double a = 0.0;
        for (int i = -R; i <= R; ++i) a += kernel[i + R] * sharp.at(x + i, y);
        tmp.at(x, y) = static_cast<float>(a);
      }
    }
    for (int y = R; y < 82 - R; ++y) {
      for (int x = 0; x < 82; ++x) {
        double a = 0.0;
        for (int i = -R; i <= R; ++i) a += kernel[i + R] * tmp.at(x, y + i);
        img.at(x, y) = static_cast<float>(a);
      }
    }
    const LocateResult res = loc->locate(img, rough_hint(c, r));
    ASSERT_TRUE(res.ok()) << static_cast<int>(res.status) << " " << res.message;
    max_err = std::max(max_err, (res.center_px - c).norm());
    max_sigma_err = std::max(max_sigma_err, std::abs(res.psf_sigma_px - psf));
  }
  std::printf("[model_fit] independent blur sigma 1 px: max centre error %.3g px, sigma %.3g px\n", max_err,
              max_sigma_err);
  // The blurred model is exact for this image (the sharp model was biased by ~0.05 px).
  EXPECT_LT(max_err, kExactModelTolPx);
  EXPECT_LT(max_sigma_err, kExactSigmaTolPx);
}

// ---------------------------------------------------------------------------------------
// Blur: render_disk(blur_sigma_px) = OpenCV's Gaussian blur of the exact area-sampled image.

circlecal::DiskRenderOptions disk_options(const Vector2d& c, double r, double blur, circlecal::SampleDepth depth) {
  circlecal::DiskRenderOptions o;
  o.width = o.height = 150;
  o.center_px = c;
  o.radius_px = r;
  o.dot_grey = 50.0;
  o.background_grey = 150.0;
  o.blur_sigma_px = blur;
  o.depth = depth;
  return o;
}

TEST(ModelFit, BlurredDisksNoiseFreeSubpixelGrid) {
  const auto loc = locator();
  using circlecal::SampleDepth;
  for (const double r : {20.0, 50.0}) {
    for (const double blur : {0.5, 1.0, 1.5, 2.0}) {
      for (const SampleDepth depth : {SampleDepth::float32, SampleDepth::u8}) {
        double max_err = 0.0, max_sigma_err = 0.0, total_ms = 0.0;
        for (int i = 0; i < 10; ++i) {
          for (int j = 0; j < 10; ++j) {
            const Vector2d c(74.0 + 0.1 * i + 0.03, 75.0 + 0.1 * j + 0.07);
            const GrayImage img = circlecal::render_disk(disk_options(c, r, blur, depth));
            const auto t0 = std::chrono::steady_clock::now();
            const LocateResult res = loc->locate(img, rough_hint(c, r));
            total_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
            ASSERT_TRUE(res.ok()) << r << " " << blur << ": " << res.message;
            max_err = std::max(max_err, (res.center_px - c).norm());
            max_sigma_err = std::max(max_sigma_err, std::abs(res.psf_sigma_px - blur));
          }
        }
        const bool u8 = depth == SampleDepth::u8;
        std::printf("[model_fit] r=%g blur %.1f %s: max centre error %.3g px, sigma %.3g px; %.3f ms/dot\n", r, blur,
                    u8 ? "u8 " : "f32", max_err, max_sigma_err, total_ms / 100);
        EXPECT_LT(max_err, kBlurredMaxErrorPx) << r << " " << blur << (u8 ? " u8" : " f32");
        if (!u8) {
          EXPECT_LT(max_err, kExactModelTolPx) << r << " " << blur;
          EXPECT_LT(max_sigma_err, kExactSigmaTolPx) << r << " " << blur;
        }
      }
    }
  }
}

// Cramér-Rao bound (px²) for (cx, cy) of a render_disk image with blur (float32, no noise):
// Fisher information of (cx, cy, r, blur sigma, dot grey, background grey) by central
// differences of the renderer itself, over all pixels, white noise sigma_noise.
Eigen::Vector2d cramer_rao_blurred(const Vector2d& c, double r, double blur, double sigma_noise) {
  using circlecal::SampleDepth;
  constexpr int kP = 6;
  const double step[kP] = {2e-3, 2e-3, 2e-3, 2e-3, 0.5, 0.5};
  std::vector<std::vector<double>> grad(kP);
  for (int p = 0; p < kP; ++p) {
    circlecal::DiskRenderOptions plus = disk_options(c, r, blur, SampleDepth::float32), minus = plus;
    double* fields_p[kP] = {&plus.center_px.x(), &plus.center_px.y(), &plus.radius_px, &plus.blur_sigma_px,
                            &plus.dot_grey, &plus.background_grey};
    double* fields_m[kP] = {&minus.center_px.x(), &minus.center_px.y(), &minus.radius_px, &minus.blur_sigma_px,
                            &minus.dot_grey, &minus.background_grey};
    *fields_p[p] += step[p];
    *fields_m[p] -= step[p];
    const GrayImage ip = circlecal::render_disk(plus), im = circlecal::render_disk(minus);
    grad[p].resize(ip.pixels.size());
    for (std::size_t i = 0; i < ip.pixels.size(); ++i) {
      grad[p][i] = (static_cast<double>(ip.pixels[i]) - im.pixels[i]) / (2.0 * step[p]);
    }
  }
  Eigen::Matrix<double, kP, kP> F = Eigen::Matrix<double, kP, kP>::Zero();
  for (std::size_t i = 0; i < grad[0].size(); ++i) {
    Eigen::Matrix<double, kP, 1> g;
    for (int p = 0; p < kP; ++p) g[p] = grad[p][i];
    F += g * g.transpose();
  }
  F /= sigma_noise * sigma_noise;
  const Eigen::Matrix<double, kP, kP> C = F.inverse();
  return Eigen::Vector2d(C(0, 0), C(1, 1));
}

TEST(ModelFit, NoisyBlurredDisksReachTheirCramerRaoBound) {
  const auto loc = locator();
  struct Config {
    double r, blur;
  };
  for (const Config& cfg : {Config{20, 0.5}, Config{20, 1.0}, Config{20, 1.5}, Config{20, 2.0}, Config{50, 1.0}}) {
    std::mt19937_64 rng(4242 + static_cast<int>(10 * cfg.blur + cfg.r));
    std::uniform_real_distribution<double> offset(0.0, 1.0);
    double sum_err2 = 0.0, sum_crb = 0.0, crb_x_first = 0.0, sum_sigma = 0.0;
    const int trials = 30;
    for (int t = 0; t < trials; ++t) {
      const double cx = 74.0 + offset(rng);
      const double cy = 74.0 + offset(rng);
      const Vector2d c(cx, cy);
      circlecal::DiskRenderOptions o = disk_options(c, cfg.r, cfg.blur, circlecal::SampleDepth::float32);
      o.noise.snr_db = 40.0;  // sigma = 1 grey for the contrast of 100
      o.noise.seed = 1000 + t;
      const GrayImage img = circlecal::render_disk(o);
      const LocateResult res = loc->locate(img, rough_hint(c, cfg.r));
      ASSERT_TRUE(res.ok()) << res.message;
      const Vector2d crb = cramer_rao_blurred(c, cfg.r, cfg.blur, 1.0);
      if (t == 0) crb_x_first = std::sqrt(crb.x());
      sum_err2 += (res.center_px - c).squaredNorm();
      sum_crb += crb.sum();
      sum_sigma += res.psf_sigma_px;
    }
    const double ratio = std::sqrt(sum_err2 / sum_crb);
    std::printf("[model_fit] noisy r=%g blur %.1f, 40 dB: RMS error / CRB = %.3f (CRB %.5f px per axis), mean sigma %.3f\n",
                cfg.r, cfg.blur, ratio, crb_x_first, sum_sigma / trials);
    EXPECT_LT(ratio, kCrbRatioMax) << cfg.r << " " << cfg.blur;
    EXPECT_GT(ratio, kCrbRatioMin) << cfg.r << " " << cfg.blur;
  }
}

TEST(ModelFit, BlurredEllipseNoiseFreeSubpixelGrid) {
  const auto loc = locator();
  const double a = 25.0, b = 12.0, theta = kPi / 6, blur = 1.0;
  const Matrix2d A = ellipse_matrix(a, b, theta);
  double max_err = 0.0, max_axis_err = 0.0, max_sigma_err = 0.0;
  for (int i = 0; i < 10; ++i) {
    for (int j = 0; j < 10; ++j) {
      const Vector2d c(45.0 + 0.1 * i + 0.05, 44.0 + 0.1 * j + 0.02);
      GrayImage img = render_exact(90, 90, c, A, 50.0, 150.0);
      circlecal::gaussian_blur(&img, blur);
      const LocateResult res = loc->locate(img, rough_hint(c, 0.5 * (a + b)));
      ASSERT_TRUE(res.ok()) << res.message;
      max_err = std::max(max_err, (res.center_px - c).norm());
      max_axis_err = std::max({max_axis_err, std::abs(res.ellipse.semi_axis_a_px - a),
                               std::abs(res.ellipse.semi_axis_b_px - b)});
      max_sigma_err = std::max(max_sigma_err, std::abs(res.psf_sigma_px - blur));
    }
  }
  std::printf("[model_fit] ellipse 25x12 @30deg, blur 1 px: max centre error %.3g px, axes %.3g px, sigma %.3g px\n",
              max_err, max_axis_err, max_sigma_err);
  EXPECT_LT(max_err, kBlurredMaxErrorPx);
  EXPECT_LT(max_err, kExactModelTolPx);
  EXPECT_LT(max_axis_err, kExactModelTolPx);
  EXPECT_LT(max_sigma_err, kExactSigmaTolPx);
}

TEST(ModelFit, SharpImagesFitNoBlur) {
  // On a sharp image the blur parameter must go to zero, and the sharp accuracy stays (the
  // 1e-4 px bar of NoiseFreeCircleBothPolaritiesSubpixelGrid).
  const auto loc = locator();
  double max_sigma = 0.0, max_err = 0.0;
  for (int t = 0; t < 10; ++t) {
    const Vector2d c(40.0 + 0.093 * t + 0.01, 41.0 - 0.077 * t);
    const GrayImage img = render_exact(82, 82, c, 20.0 * Matrix2d::Identity(), 50.0, 150.0);
    const LocateResult res = loc->locate(img, rough_hint(c, 20.0));
    ASSERT_TRUE(res.ok()) << res.message;
    max_sigma = std::max(max_sigma, res.psf_sigma_px);
    max_err = std::max(max_err, (res.center_px - c).norm());
  }
  std::printf("[model_fit] sharp: max fitted sigma %.3g px, max centre error %.3g px\n", max_sigma, max_err);
  EXPECT_LT(max_sigma, kSharpSigmaMaxPx);
  EXPECT_LT(max_err, 1e-4);
}

TEST(ModelFit, ContinuousPsfImagesHaveABoundedModelMismatch) {
  // A physical lens blurs before the pixels integrate: continuous Gaussian ⊛ pixel box ⊛
  // disk, rendered here by 6x6 supersampling (render_disk's blur is a sampled kernel on the
  // area-sampled image, which differs from this by ~1% of the contrast at sigma 1 px and ~7%
  // at 0.5 px). The model is exact for the latter, so this measures how much its kernel
  // family costs on the former; the sharp model was off by 0.010 / 0.045 px here.
  const auto loc = locator();
  constexpr int S = 6, W = 81;
  for (const double blur : {0.5, 1.0, 2.0}) {
    double max_err = 0.0;
    for (int t = 0; t < 4; ++t) {
      const Vector2d c(40.0 + 0.23 * t + 0.02, 40.5 - 0.19 * t);
      circlecal::DiskRenderOptions o;
      o.width = o.height = W * S;
      o.center_px = (c + Vector2d(0.5, 0.5)) * S - Vector2d(0.5, 0.5);
      o.radius_px = 20.0 * S;
      o.dot_grey = 50.0;
      o.background_grey = 150.0;
      o.blur_sigma_px = blur * S;
      const GrayImage fine = circlecal::render_disk(o);
      GrayImage img(W, W, 0.0f);
      for (int y = 0; y < W; ++y) {
        for (int x = 0; x < W; ++x) {
          double sum = 0.0;
          for (int j = 0; j < S; ++j) {
            for (int i = 0; i < S; ++i) sum += fine.at(x * S + i, y * S + j);
          }
          img.at(x, y) = static_cast<float>(sum / (S * S));
        }
      }
      const LocateResult res = loc->locate(img, rough_hint(c, 20.0));
      ASSERT_TRUE(res.ok()) << res.message;
      max_err = std::max(max_err, (res.center_px - c).norm());
    }
    std::printf("[model_fit] continuous PSF sigma %.1f (r=20): max centre error %.3g px\n", blur, max_err);
    // Measured 3.7e-3 px at sigma 0.5, 2.0e-3 at 1, 1.0e-3 at 2 (r = 20) with the affine
    // light (the even-light model had 2.7e-3 / 1.0e-3 / 1.3e-4: the light's slopes take up
    // part of the kernel mismatch's pixel-grid asymmetry). The bounds are ~1.5x that, 10-100x
    // below the sharp model's bias, so a regression towards it fails.
    const double bound = blur < 0.75 ? 5.5e-3 : (blur < 1.5 ? 3e-3 : 1.6e-3);
    EXPECT_LT(max_err, bound) << blur;
  }
}

// ---------------------------------------------------------------------------------------
// Robustness of the start.

// Image of ellipses (all with the same A) on a background, exact coverage, optional blur.
GrayImage render_ellipses(int w, int h, const std::vector<Vector2d>& centres, const Matrix2d& A, double dot, double bg,
                          double blur) {
  GrayImage img(w, h, static_cast<float>(bg));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      double cov = 0.0;
      for (const Vector2d& c : centres) cov += ellipse_pixel_coverage(c, A, x, y);
      img.at(x, y) = static_cast<float>(bg + (dot - bg) * cov);
    }
  }
  circlecal::gaussian_blur(&img, blur);
  return img;
}

// The worst centre error over hints of radius 0.6x, 1x and 1.6x the true sqrt(ab), centred
// on the dot or 0.3 radii off in 8 directions; fails the test on any non-ok result.
double worst_over_rough_hints(const GrayImage& img, const Vector2d& c, double r, const std::string& what) {
  const auto loc = locator();
  double worst = 0.0;
  for (const double scale : {0.6, 1.0, 1.6}) {
    for (int dir = -1; dir < 8; ++dir) {
      DotHint hint;
      hint.radius_px = scale * r;
      hint.center_px = c;
      if (dir >= 0) hint.center_px += 0.3 * r * Vector2d(std::cos(dir * kPi / 4), std::sin(dir * kPi / 4));
      const LocateResult res = loc->locate(img, hint);
      EXPECT_TRUE(res.ok()) << what << ": hint x" << scale << " dir " << dir << ": " << res.message;
      if (res.ok()) worst = std::max(worst, (res.center_px - c).norm());
    }
  }
  return worst;
}

TEST(ModelFit, RoughHintsFindTheDot) {
  struct Case {
    const char* what;
    double a, b, theta, blur;
  };
  const Case cases[] = {{"circle r=20", 20, 20, 0.0, 0.0},       {"circle r=20 blur 1", 20, 20, 0.0, 1.0},
                        {"ellipse 25x12", 25, 12, 0.5, 0.0},     {"ellipse 25x12 blur 1", 25, 12, 0.5, 1.0},
                        {"small 8x3", 8, 3, 0.3, 0.0},           {"small 8x3 blur 1", 8, 3, 1.2, 1.0},
                        {"circle r=5 blur 1", 5, 5, 0.0, 1.0}};
  for (const Case& cs : cases) {
    const Vector2d c(100.37, 99.71);
    const GrayImage img = render_ellipses(200, 200, {c}, ellipse_matrix(cs.a, cs.b, cs.theta), 50.0, 150.0, cs.blur);
    const double worst = worst_over_rough_hints(img, c, std::sqrt(cs.a * cs.b), cs.what);
    std::printf("[model_fit] rough hints, %s: worst centre error %.3g px\n", cs.what, worst);
    // Noise-free, exact model: whatever the start, the fit must reach the exact answer.
    EXPECT_LT(worst, kExactModelTolPx) << cs.what;
  }
}

TEST(ModelFit, RoughHintsWithNeighboursAndABoardEdge) {
  // A 3x3 grid of dots (the neighbours' edges 1.5 radii from the dot's) and, separately, a
  // dot 12 px from the board's edge (dark background beyond it): both masked as clutter.
  const Vector2d c(100.37, 99.71);
  {
    std::vector<Vector2d> centres;
    for (int i = -1; i <= 1; ++i) {
      for (int j = -1; j <= 1; ++j) centres.push_back(c + 50.0 * Vector2d(i, j));
    }
    const GrayImage img = render_ellipses(200, 200, centres, 20.0 * Matrix2d::Identity(), 50.0, 150.0, 1.0);
    const double worst = worst_over_rough_hints(img, c, 20.0, "grid");
    std::printf("[model_fit] rough hints, 3x3 grid r=20 spacing 50 blur 1: worst centre error %.3g px\n", worst);
    // The neighbours' blurred tails beyond the masked zone (> 4 sigma from their edges) are
    // below 1e-4 of the contrast: exact to kExactModelTolPx.
    EXPECT_LT(worst, kExactModelTolPx);
  }
  {
    std::vector<Vector2d> centres;
    for (int i = -1; i <= 1; ++i) centres.push_back(c + Vector2d(25.0 * i, 0.0));
    const GrayImage img = render_ellipses(200, 200, centres, ellipse_matrix(8, 3, 0.3), 50.0, 150.0, 0.0);
    const double worst = worst_over_rough_hints(img, c, std::sqrt(24.0), "small grid");
    std::printf("[model_fit] rough hints, 8x3 dots 25 px apart: worst centre error %.3g px\n", worst);
    EXPECT_LT(worst, kExactModelTolPx);  // sharp, neighbours masked: exact
  }
  {
    const double r = 15.0, gap = 12.0;
    GrayImage img(200, 200, 210.0f);
    for (int y = 0; y < 200; ++y) {
      for (int x = 0; x < 200; ++x) {
        const double cov = ellipse_pixel_coverage(c, r * Matrix2d::Identity(), x, y);
        const double outside = std::clamp(x + 0.5 - (c.x() + r + gap), 0.0, 1.0);
        img.at(x, y) = static_cast<float>(210.0 + (40.0 - 210.0) * cov + (90.0 - 210.0) * outside);
      }
    }
    const double worst = worst_over_rough_hints(img, c, r, "board edge");
    std::printf("[model_fit] rough hints, board edge 12 px from the dot: worst centre error %.3g px\n", worst);
    EXPECT_LT(worst, kExactModelTolPx);  // sharp, the outside region masked: exact
  }
}

TEST(ModelFit, BadInputGivesStatus) {
  const auto loc = locator();
  DotHint hint;
  hint.center_px = Vector2d(40.0, 40.0);
  hint.radius_px = 20.0;

  EXPECT_EQ(loc->locate(GrayImage(), hint).status, LocateStatus::invalid_input);
  EXPECT_EQ(loc->locate(GrayImage(1, 1, 100.0f), hint).status, LocateStatus::touches_border);
  DotHint small = hint;
  small.center_px = Vector2d(0.0, 0.0);
  small.radius_px = 2.0;
  EXPECT_EQ(loc->locate(GrayImage(1, 1, 100.0f), small).status, LocateStatus::touches_border);

  const GrayImage flat(82, 82, 120.0f);
  EXPECT_EQ(loc->locate(flat, hint).status, LocateStatus::no_contrast);

  const GrayImage good = render_exact(82, 82, Vector2d(40.3, 40.6), 20.0 * Matrix2d::Identity(), 50.0, 150.0);
  ASSERT_TRUE(loc->locate(good, hint).ok());

  GrayImage nan_img = good;
  nan_img.at(45, 38) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(loc->locate(nan_img, hint).status, LocateStatus::invalid_input);
  GrayImage inf_img = good;
  inf_img.at(10, 10) = std::numeric_limits<float>::infinity();
  EXPECT_EQ(loc->locate(inf_img, hint).status, LocateStatus::invalid_input);

  // A dot cut by the border is refused; one 2 px inside it is located (its fit window is
  // clipped to the image), exactly.
  const GrayImage cut = render_exact(82, 82, Vector2d(15.0, 40.0), 20.0 * Matrix2d::Identity(), 50.0, 150.0);
  DotHint cut_hint = hint;
  cut_hint.center_px = Vector2d(15.0, 40.0);
  EXPECT_EQ(loc->locate(cut, cut_hint).status, LocateStatus::touches_border);
  const GrayImage edge = render_exact(82, 82, Vector2d(22.0, 40.0), 20.0 * Matrix2d::Identity(), 50.0, 150.0);
  DotHint edge_hint = hint;
  edge_hint.center_px = Vector2d(22.0, 40.0);
  const LocateResult near_border = loc->locate(edge, edge_hint);
  ASSERT_TRUE(near_border.ok()) << near_border.message;
  EXPECT_LT((near_border.center_px - Vector2d(22.0, 40.0)).norm(), 1e-4);  // noise-free, exact model

  for (double bad_r : {0.0, 1.0, -5.0, 1e5, std::numeric_limits<double>::quiet_NaN(),
                       std::numeric_limits<double>::infinity()}) {
    DotHint h = hint;
    h.radius_px = bad_r;
    EXPECT_EQ(loc->locate(good, h).status, LocateStatus::invalid_input) << bad_r;
  }
  DotHint nan_centre = hint;
  nan_centre.center_px.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(loc->locate(good, nan_centre).status, LocateStatus::invalid_input);
  DotHint far_centre = hint;
  far_centre.center_px = Vector2d(-1e300, 5.0);
  EXPECT_NE(loc->locate(good, far_centre).status, LocateStatus::ok);

  // Polarity opposite to the image's dot.
  DotHint wrong = hint;
  wrong.polarity = Polarity::light;
  EXPECT_EQ(loc->locate(good, wrong).status, LocateStatus::no_contrast);

  // Low contrast: a 4-grey dot is below the default min_contrast of 8.
  const GrayImage faint = render_exact(82, 82, Vector2d(40.3, 40.6), 20.0 * Matrix2d::Identity(), 100.0, 104.0);
  EXPECT_EQ(loc->locate(faint, hint).status, LocateStatus::no_contrast);

  // Pure noise, no dot: never ok with a NaN; any status but a crash.
  GrayImage noisy(82, 82, 100.0f);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 30.0);
  for (float& v : noisy.pixels) v = static_cast<float>(v + n(rng));
  const LocateResult r = loc->locate(noisy, hint);
  if (r.ok()) {
    EXPECT_TRUE(r.center_px.allFinite() && std::isfinite(r.radius_px));
  }

  // A straight edge through the window instead of a dot: must not return garbage as ok.
  GrayImage step(82, 82, 150.0f);
  for (int y = 0; y < 82; ++y) {
    for (int x = 0; x < 42; ++x) step.at(x, y) = 50.0f;
  }
  const LocateResult rs = loc->locate(step, hint);
  if (rs.ok()) {
    EXPECT_TRUE(rs.center_px.allFinite() && std::isfinite(rs.radius_px));
  }
}

}  // namespace
