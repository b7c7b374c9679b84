// Reproduces the seed paper's Tables 1 and 2 (../shared/seed/NOTES.md) for every registered
// locator, beside the seed's published rows and the Cramer-Rao bound computed numerically
// from the exact renderer, and goes past them: 16-bit images, other radii, lens blur, and
// an RMS-versus-SNR sweep plotted against the bound.
//
//   locator_bench [--trials N] [--md FILE] [--plot FILE.png] [--quick] [--speed]
//
// Protocol: disk of radius 20 px, grey 50 on 150, exact area sampling; centres on a 10x10
// grid of sub-pixel offsets; ideal, 50 dB and 40 dB with N noise trials per offset. Error is
// the Euclidean distance from the true centre. Each locator gets the same images and the
// same hint (true centre + (0.31, -0.23) px, radius x 1.05, polarity automatic), as a
// candidate detector would give it. Times are this thread's CPU time per locate() call (on a
// shared machine wall time counts other processes), printed as a ratio to OpenCV's
// SimpleBlobDetector (the "blob" locator) in the same run.
//
// Speed per dot against the radius (--speed: that table only): 1 thread, 10 dots per
// radius (40 dB, 8-bit), each locator's mean CPU time per dot (the thread's CPU clock: the
// machine may be shared), the best of 5 repeats, beside two OpenCV peers timed on the same images in the same
// run: cv::fitEllipse on the dot's contour (Otsu threshold, findContours) and
// SimpleBlobDetector ("blob"), and the ratio to the same locator at r = 20.
#include "bench_util.hpp"
#include "plot.hpp"

#include <circlecal/locate.hpp>
#include <circlecal/synth.hpp>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace {

using namespace circlecal;
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Condition {
  double radius_px = 20.0;
  double snr_db = kInf;
  SampleDepth depth = SampleDepth::u8;
  double blur_sigma_px = 0.0;
  int trials = 30;
};

struct Stats {
  double rms = 0.0, max = 0.0, us_per_dot = 0.0;
  int failures = 0, count = 0;
};

struct Method {
  std::string name;
  std::unique_ptr<Locator> locator;
};

int image_size(double r) { return 2 * static_cast<int>(std::ceil(1.8 * r + 14.0)) + 1; }

Eigen::Vector2d offset_centre(double r, int i, int j) {
  const double c = 0.5 * (image_size(r) - 1);
  return {c + i / 10.0, c + j / 10.0};
}

DiskRenderOptions disk_options(const Condition& cond, const Eigen::Vector2d& centre) {
  DiskRenderOptions o;
  o.width = o.height = image_size(cond.radius_px);
  o.center_px = centre;
  o.radius_px = cond.radius_px;
  o.dot_grey = 50.0;
  o.background_grey = 150.0;
  o.blur_sigma_px = cond.blur_sigma_px;
  o.depth = SampleDepth::float32;
  return o;
}

// This thread's CPU time in seconds: on a shared machine, wall time counts other processes.
double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Runs every method on the same images: offsets x trials.
std::vector<Stats> run_condition(const std::vector<Method>& methods, const Condition& cond, int grid_n) {
  std::vector<Stats> stats(methods.size());
  std::vector<double> sum_sq(methods.size(), 0.0), seconds(methods.size(), 0.0);
  const double sigma = noise_sigma(cond.snr_db, 100.0);
  const int trials = std::isfinite(cond.snr_db) ? cond.trials : 1;
  for (int i = 0; i < grid_n; ++i) {
    for (int j = 0; j < grid_n; ++j) {
      const Eigen::Vector2d truth = offset_centre(cond.radius_px, i * 10 / grid_n, j * 10 / grid_n);
      const GrayImage clean = render_disk(disk_options(cond, truth));
      for (int t = 0; t < trials; ++t) {
        GrayImage img = clean;
        if (sigma > 0.0) add_gaussian_noise(&img, sigma, 1000003ULL * (i * 10 + j) + t + 17);
        quantize(&img, cond.depth);
        DotHint hint;
        hint.center_px = truth + Eigen::Vector2d(0.31, -0.23);
        hint.radius_px = 1.05 * cond.radius_px;
        for (std::size_t m = 0; m < methods.size(); ++m) {
          const double t0 = thread_cpu_seconds();
          const LocateResult r = methods[m].locator->locate(img, hint);
          seconds[m] += thread_cpu_seconds() - t0;
          if (!r.ok()) {
            ++stats[m].failures;
            continue;
          }
          const double e = (r.center_px - truth).norm();
          sum_sq[m] += e * e;
          stats[m].max = std::max(stats[m].max, e);
          ++stats[m].count;
        }
      }
    }
  }
  for (std::size_t m = 0; m < methods.size(); ++m) {
    const int n = stats[m].count + stats[m].failures;
    stats[m].rms = stats[m].count ? std::sqrt(sum_sq[m] / stats[m].count) : kInf;
    stats[m].us_per_dot = n ? 1e6 * seconds[m] / n : 0.0;
  }
  return stats;
}

// Cramer-Rao bound on the radial centre error: Fisher information over (cx, cy, r, dot grey,
// background grey) from central differences of the exact noise-free render, averaged (as a
// mean square) over the sub-pixel offsets.
double crb_radial(const Condition& cond, double sigma) {
  if (!(sigma > 0.0)) return 0.0;
  double mean_sq = 0.0;
  int n = 0;
  for (int i = 0; i < 10; i += 3) {
    for (int j = 0; j < 10; j += 3) {
      const Eigen::Vector2d c = offset_centre(cond.radius_px, i, j);
      const DiskRenderOptions base = disk_options(cond, c);
      auto render_with = [&](double dx, double dy, double dr) {
        DiskRenderOptions o = base;
        o.center_px += Eigen::Vector2d(dx, dy);
        o.radius_px += dr;
        return render_disk(o);
      };
      const double h = 1e-4;
      const GrayImage xp = render_with(h, 0, 0), xm = render_with(-h, 0, 0);
      const GrayImage yp = render_with(0, h, 0), ym = render_with(0, -h, 0);
      const GrayImage rp = render_with(0, 0, h), rm = render_with(0, 0, -h);
      DiskRenderOptions cov_o = base;  // coverage image: dot 1, background 0
      cov_o.dot_grey = 1.0;
      cov_o.background_grey = 0.0;
      const GrayImage cov = render_disk(cov_o);
      Eigen::Matrix<double, 5, 5> J = Eigen::Matrix<double, 5, 5>::Zero();
      for (std::size_t p = 0; p < cov.pixels.size(); ++p) {
        Eigen::Matrix<double, 5, 1> g;
        g << (xp.pixels[p] - xm.pixels[p]) / (2 * h), (yp.pixels[p] - ym.pixels[p]) / (2 * h),
            (rp.pixels[p] - rm.pixels[p]) / (2 * h), cov.pixels[p], 1.0 - cov.pixels[p];
        J += g * g.transpose();
      }
      J /= sigma * sigma;
      const Eigen::Matrix<double, 5, 5> inv = J.inverse();
      mean_sq += inv(0, 0) + inv(1, 1);
      ++n;
    }
  }
  return std::sqrt(mean_sq / n);
}

struct Published {
  double ideal_rms, ideal_max, db50_rms, db50_max, db40_rms, db40_max, ms;
};
const std::map<std::string, Published> kSeed = {
    {"centroid", {.0728, .1478, .0759, .1577, .0783, .1640, 7}},
    {"circle_fit", {.0362, .0712, .0395, .0769, .0441, .0813, 10}},
    {"lyvers", {.0272, .0717, .0296, .0797, .0312, .0844, 17}},
    {"spatial_moment", {.0237, .0518, .0251, .0577, .0266, .0621, 20}},
};

std::string fmt(double v, const char* f = "%.4f") {
  if (!std::isfinite(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// OpenCV's peer of a sub-pixel ellipse centre: Otsu's threshold of the crop, the largest
// external contour, cv::fitEllipse.
Eigen::Vector2d opencv_fit_ellipse_centre(const cv::Mat& crop) {
  cv::Mat binary;
  cv::threshold(crop, binary, 0, 255, cv::THRESH_BINARY_INV | cv::THRESH_OTSU);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(binary, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  std::size_t best = 0;
  for (std::size_t i = 1; i < contours.size(); ++i)
    if (contours[i].size() > contours[best].size()) best = i;
  if (contours.empty() || contours[best].size() < 5) return {kInf, kInf};
  const cv::RotatedRect e = cv::fitEllipse(contours[best]);
  return {e.center.x, e.center.y};
}

// Mean CPU seconds per call of f over the dots, the best of 5 repeats of `reps` rounds.
template <typename F>
double best_seconds_per_dot(std::size_t dots, int reps, const F& f) {
  double best = kInf;
  for (int rep = 0; rep < 5; ++rep) {
    const double t0 = thread_cpu_seconds();
    for (int q = 0; q < reps; ++q)
      for (std::size_t i = 0; i < dots; ++i) f(i);
    best = std::min(best, (thread_cpu_seconds() - t0) / (static_cast<double>(reps) * dots));
  }
  return best;
}

// Speed per dot against the radius (see the file comment).
std::string speed_table(const std::vector<Method>& methods) {
  const std::vector<std::string> timed = {"model_centroid", "model_fit", "spatial_moment", "edge_centroid"};
  const std::vector<double> radii = {5, 10, 20, 40, 60, 100};
  std::map<std::string, std::vector<double>> us;  // per locator (and peer), per radius
  for (double r : radii) {
    std::vector<GrayImage> images;
    std::vector<cv::Mat> crops;
    std::vector<DotHint> hints;
    for (int i = 0; i < 10; ++i) {
      Condition cond;
      cond.radius_px = r;
      const Eigen::Vector2d truth = offset_centre(r, i, (3 * i) % 10);
      GrayImage img = render_disk(disk_options(cond, truth));
      add_gaussian_noise(&img, noise_sigma(40, 100.0), 7919ULL * i + 3);
      quantize(&img, SampleDepth::u8);
      DotHint hint;
      hint.center_px = truth + Eigen::Vector2d(0.31, -0.23);
      hint.radius_px = 1.05 * r;
      crops.push_back(bench::to_cv(img));
      images.push_back(std::move(img));
      hints.push_back(hint);
    }
    const int reps = std::max(1, static_cast<int>(4000.0 / (r * r)));
    for (const Method& m : methods) {
      if (std::find(timed.begin(), timed.end(), m.name) == timed.end() && m.name != "blob") continue;
      us[m.name].push_back(1e6 * best_seconds_per_dot(images.size(), reps, [&](std::size_t i) {
        (void)m.locator->locate(images[i], hints[i]);
      }));
    }
    us["cv::fitEllipse"].push_back(1e6 * best_seconds_per_dot(crops.size(), reps, [&](std::size_t i) {
      (void)opencv_fit_ellipse_centre(crops[i]);
    }));
  }
  const std::size_t r20 = 2;
  std::string out = "## Speed per dot against the radius (1 thread, 40 dB, 8-bit)\n\n";
  out += "CPU us per dot (the thread's clock), the best of 5 repeats; in brackets the ratio to the same method at r = 20. "
         "Peers on the same images in the same run: `cv::fitEllipse` on the dot's contour "
         "(Otsu threshold, `findContours`) and `blob` (SimpleBlobDetector).\n\n| method |";
  for (double r : radii) out += " r=" + fmt(r, "%.0f") + " |";
  out += " r=20 / fitEllipse |\n|---|";
  for (std::size_t k = 0; k <= radii.size(); ++k) out += "---|";
  out += "\n";
  std::vector<std::string> rows = timed;
  rows.push_back("blob");
  rows.push_back("cv::fitEllipse");
  for (const std::string& name : rows) {
    const std::vector<double>& v = us[name];
    out += "| " + name + " |";
    for (std::size_t k = 0; k < v.size(); ++k) {
      out += " " + fmt(v[k], "%.1f");
      if (k != r20) out += " (" + fmt(v[k] / v[r20], "%.2f") + ")";
      out += " |";
    }
    out += " " + fmt(v[r20] / us["cv::fitEllipse"][r20], "%.2f") + " |\n";
  }
  return out + "\n";
}

}  // namespace

int main(int argc, char** argv) {
  int trials = 30;
  int grid_n = 10;
  std::string md_path, plot_path;
  bool speed_only = false;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--trials" && a + 1 < argc) trials = std::max(1, std::atoi(argv[++a]));
    else if (arg == "--md" && a + 1 < argc) md_path = argv[++a];
    else if (arg == "--plot" && a + 1 < argc) plot_path = argv[++a];
    else if (arg == "--quick") { trials = 4; grid_n = 5; }
    else if (arg == "--speed") speed_only = true;
    else {
      std::fprintf(stderr, "usage: locator_bench [--trials N] [--md FILE] [--plot FILE.png] [--quick] [--speed]\n");
      return 2;
    }
  }
  std::vector<Method> methods;
  for (const auto& name : locator_names()) methods.push_back({name, make_locator(name)});
  std::size_t blob_index = 0;
  for (std::size_t m = 0; m < methods.size(); ++m)
    if (methods[m].name == "blob") blob_index = m;

  std::ostringstream md;
  auto both = [&](const std::string& s) {
    std::fputs(s.c_str(), stdout);
    std::fflush(stdout);
    md << s;
  };
  if (speed_only) {
    both(speed_table(methods));
    return bench::write_report(md_path, md.str());
  }
  both("# Locator benchmark: the seed's Tables 1-2 and beyond\n\n");
  both("Generated by `bench/locator_bench` (" + std::to_string(trials) + " noise trials per offset, " +
       std::to_string(grid_n * grid_n) +
       " sub-pixel offsets). Errors are Euclidean distances from the true centre, in px. "
       "CRB: Cramer-Rao bound on the radial error, from the exact renderer (5 unknowns: cx, cy, r, both greys). "
       "Each row is measured; seed rows are the published numbers.\n\n");

  // Table 1+2: the seed protocol on 8-bit images.
  Condition ideal, db50, db40;
  db50.snr_db = 50;
  db40.snr_db = 40;
  for (Condition* c : {&ideal, &db50, &db40}) c->trials = trials;
  const auto s_ideal = run_condition(methods, ideal, grid_n);
  const auto s50 = run_condition(methods, db50, grid_n);
  const auto s40 = run_condition(methods, db40, grid_n);
  const double crb50 = crb_radial(db50, noise_sigma(50, 100)), crb40 = crb_radial(db40, noise_sigma(40, 100));
  both("## Seed protocol, 8-bit (r = 20 px, 50 on 150)\n\n");
  both("| method | ideal RMS / max | 50 dB RMS / max | 40 dB RMS / max | us per dot | time / blob | failures |\n");
  both("|---|---|---|---|---|---|---|\n");
  for (std::size_t m = 0; m < methods.size(); ++m) {
    const int fails = s_ideal[m].failures + s50[m].failures + s40[m].failures;
    both("| " + methods[m].name + " | " + fmt(s_ideal[m].rms) + " / " + fmt(s_ideal[m].max) + " | " +
         fmt(s50[m].rms) + " / " + fmt(s50[m].max) + " | " + fmt(s40[m].rms) + " / " + fmt(s40[m].max) + " | " +
         fmt(s40[m].us_per_dot, "%.1f") + " | " + fmt(s40[m].us_per_dot / s40[blob_index].us_per_dot, "%.2f") +
         " | " + std::to_string(fails) + " |\n");
    const auto it = kSeed.find(methods[m].name);
    if (it != kSeed.end()) {
      const Published& p = it->second;
      both("| *seed: " + methods[m].name + "* | " + fmt(p.ideal_rms) + " / " + fmt(p.ideal_max) + " | " +
           fmt(p.db50_rms) + " / " + fmt(p.db50_max) + " | " + fmt(p.db40_rms) + " / " + fmt(p.db40_max) + " | " +
           fmt(p.ms * 1000, "%.0f") + " | | |\n");
    }
  }
  both("| *CRB (radial)* | 0 | " + fmt(crb50, "%.5f") + " | " + fmt(crb40, "%.5f") + " | | | |\n\n");
  both(speed_table(methods));

  // 16-bit: against the bound.
  Condition h50 = db50, h40 = db40;
  h50.depth = h40.depth = SampleDepth::u16;
  Condition hideal = ideal;
  hideal.depth = SampleDepth::u16;
  const auto s16i = run_condition(methods, hideal, grid_n);
  const auto s1650 = run_condition(methods, h50, grid_n);
  const auto s1640 = run_condition(methods, h40, grid_n);
  both("## 16-bit images, against the Cramer-Rao bound\n\n");
  both("| method | ideal RMS | 50 dB RMS | 50 dB / CRB | 40 dB RMS | 40 dB / CRB |\n|---|---|---|---|---|---|\n");
  for (std::size_t m = 0; m < methods.size(); ++m)
    both("| " + methods[m].name + " | " + fmt(s16i[m].rms, "%.5f") + " | " + fmt(s1650[m].rms, "%.5f") + " | " +
         fmt(s1650[m].rms / crb50, "%.2f") + " | " + fmt(s1640[m].rms, "%.5f") + " | " +
         fmt(s1640[m].rms / crb40, "%.2f") + " |\n");
  both("| *CRB* | 0 | " + fmt(crb50, "%.5f") + " | 1 | " + fmt(crb40, "%.5f") + " | 1 |\n\n");

  // Radii and blur.
  both("## Other radii and lens blur (8-bit, RMS error in px; failures in brackets)\n\n");
  both("| method |");
  struct Col {
    std::string label;
    Condition cond;
  };
  std::vector<Col> cols;
  for (double r : {5.0, 10.0, 40.0}) {
    Condition c;
    c.radius_px = r;
    cols.push_back({"r=" + fmt(r, "%.0f") + " ideal", c});
    c.snr_db = 40;
    c.trials = std::max(1, trials / 3);
    cols.push_back({"r=" + fmt(r, "%.0f") + " 40 dB", c});
  }
  {
    Condition c;
    c.blur_sigma_px = 1.0;
    cols.push_back({"blur 1 px ideal", c});
    c.snr_db = 40;
    c.trials = std::max(1, trials / 3);
    cols.push_back({"blur 1 px 40 dB", c});
  }
  std::vector<std::vector<Stats>> col_stats;
  for (const Col& c : cols) {
    both(" " + c.label + " |");
    col_stats.push_back(run_condition(methods, c.cond, grid_n));
  }
  both("\n|---|");
  for (std::size_t k = 0; k < cols.size(); ++k) both("---|");
  both("\n");
  for (std::size_t m = 0; m < methods.size(); ++m) {
    both("| " + methods[m].name + " |");
    for (std::size_t k = 0; k < cols.size(); ++k) {
      const Stats& s = col_stats[k][m];
      both(" " + fmt(s.rms) + (s.failures ? " [" + std::to_string(s.failures) + "]" : "") + " |");
    }
    both("\n");
  }
  both("| *CRB* |");
  for (const Col& c : cols) both(" " + fmt(crb_radial(c.cond, noise_sigma(c.cond.snr_db, 100)), "%.5f") + " |");
  both("\n\n");

  // SNR sweep on 16-bit images, plotted against the bound.
  std::vector<bench::Series> series(methods.size() + 1);
  for (std::size_t m = 0; m < methods.size(); ++m) series[m].label = methods[m].name;
  series.back().label = "Cramer-Rao bound";
  series.back().dashed = true;
  both("## RMS error against SNR (16-bit, r = 20 px)\n\n| SNR dB |");
  for (const auto& m : methods) both(" " + m.name + " |");
  both(" CRB |\n|---|");
  for (std::size_t m = 0; m <= methods.size(); ++m) both("---|");
  both("\n");
  for (double snr = 30; snr <= 60; snr += 5) {
    Condition c;
    c.snr_db = snr;
    c.depth = SampleDepth::u16;
    c.trials = std::max(2, trials / 3);
    const auto s = run_condition(methods, c, grid_n);
    const double bound = crb_radial(c, noise_sigma(snr, 100));
    both("| " + fmt(snr, "%.0f") + " |");
    for (std::size_t m = 0; m < methods.size(); ++m) {
      both(" " + fmt(s[m].rms, "%.5f") + " |");
      series[m].x.push_back(snr);
      series[m].y.push_back(s[m].rms);
    }
    both(" " + fmt(bound, "%.5f") + " |\n");
    series.back().x.push_back(snr);
    series.back().y.push_back(bound);
  }
  both("\n");
  if (!plot_path.empty()) {
    bench::PlotOptions po;
    po.title = "Centre RMS error vs SNR, r = 20 px, 16-bit, exact area sampling";
    po.x_label = "SNR (dB)";
    po.y_label = "RMS error (px)";
    bench::write_line_plot(plot_path, series, po);
    both("Plot: `" + plot_path + "`.\n");
  }
  return bench::write_report(md_path, md.str());
}
