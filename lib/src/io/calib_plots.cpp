#include <circlecal/calib_plots.hpp>

#include <circlecal/atomic_file.hpp>
#include <circlecal/error.hpp>

#include "io/codecs.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <utility>

namespace circlecal {

namespace {

const cv::Scalar kWhite(255, 255, 255), kBlack(0, 0, 0), kGrey(150, 150, 150);
const cv::Scalar kPointColour(140, 60, 0);   // BGR: dark blue
const cv::Scalar kArrowColour(30, 30, 220);  // red
const cv::Scalar kBarColour(160, 110, 40);

void write_png_atomically(const std::string& path, const cv::Mat& canvas) {
  std::vector<unsigned char> bytes;
  bool ok = false;
  try {
    ok = io_detail::imencode(".png", canvas, &bytes);
  } catch (const cv::Exception& e) {
    throw Error("cannot write '" + path + "': PNG encoding failed: " + e.what());
  }
  if (!ok) throw Error("cannot write '" + path + "': PNG encoding failed");
  write_file_atomically(path, std::string(bytes.begin(), bytes.end()));
}

void check_frame(const std::string& path, int w, int h, const PlotOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw Error("cannot write '" + path + "': " + why);
  if (w <= 0 || h <= 0)
    throw Error("cannot write '" + path + "': invalid image size " + std::to_string(w) + "x" + std::to_string(h));
}

double frame_scale(int w, int h, const PlotOptions& options) {
  return std::min(1.0, static_cast<double>(options.max_side_px) / std::max(w, h));
}

double font_scale_for(const cv::Mat& canvas) { return std::clamp(std::max(canvas.cols, canvas.rows) / 1600.0, 0.35, 1.0); }

// Lines of text in the top left corner, on a white box so that they stay readable.
void draw_text_block(cv::Mat& canvas, const std::vector<std::string>& lines) {
  const double fs = font_scale_for(canvas);
  const int thickness = 1;
  int y = 8, width = 0, height = 0;
  std::vector<int> baselines;
  for (const std::string& l : lines) {
    int base = 0;
    const cv::Size s = cv::getTextSize(l, cv::FONT_HERSHEY_SIMPLEX, fs, thickness, &base);
    width = std::max(width, s.width);
    height += s.height + base + 4;
  }
  cv::rectangle(canvas, cv::Rect(4, 4, width + 10, height + 8), kWhite, cv::FILLED);
  for (const std::string& l : lines) {
    int base = 0;
    const cv::Size s = cv::getTextSize(l, cv::FONT_HERSHEY_SIMPLEX, fs, thickness, &base);
    y += s.height;
    cv::putText(canvas, l, cv::Point(9, y), cv::FONT_HERSHEY_SIMPLEX, fs, kBlack, thickness, cv::LINE_AA);
    y += base + 4;
  }
}

cv::Mat frame_canvas(int w, int h, const PlotOptions& options) {
  const PlotSize size = plot_frame_size(w, h, options);
  cv::Mat canvas(size.height, size.width, CV_8UC3, kWhite);
  cv::rectangle(canvas, cv::Rect(0, 0, size.width, size.height), kGrey, 1);
  return canvas;
}

// Pixel (x, y) of the image -> canvas point. OpenCV draws with integer coordinates; a
// shift of 4 fractional bits keeps sub-pixel positions of the ends.
constexpr int kShift = 4;
cv::Point to_canvas(const Eigen::Vector2d& p, double s) {
  return cv::Point(static_cast<int>(std::lround(p.x() * s * (1 << kShift))),
                   static_cast<int>(std::lround(p.y() * s * (1 << kShift))));
}

// 1, 2 or 5 times a power of ten, at most `v`.
double round_down_125(double v) {
  const double e = std::pow(10.0, std::floor(std::log10(v)));
  for (double m : {5.0, 2.0, 1.0})
    if (m * e <= v) return m * e;
  return e;
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::set<std::pair<int, int>> outlier_set(const CalibrationResult& r) {
  std::set<std::pair<int, int>> s;
  for (const PointIndex& o : r.outliers) s.insert({o.view, o.point});
  return s;
}

}  // namespace

bool PlotOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (max_side_px < 16 || max_side_px > 20000) return fail("max_side_px must be in [16, 20000]");
  if (!(arrow_scale >= 0.0) || !std::isfinite(arrow_scale)) return fail("arrow_scale must be >= 0");
  if (coverage_cell_px < 0) return fail("coverage_cell_px must be >= 0");
  return true;
}

PlotSize plot_frame_size(int image_width, int image_height, const PlotOptions& options) {
  const double s = frame_scale(image_width, image_height, options);
  return {std::max(1, static_cast<int>(std::lround(image_width * s))),
          std::max(1, static_cast<int>(std::lround(image_height * s)))};
}

void plot_vectors(const std::string& path, int image_width, int image_height,
                  const std::vector<Eigen::Vector2d>& points_px, const std::vector<Eigen::Vector2d>& vectors_px,
                  const std::string& title, const PlotOptions& options) {
  check_frame(path, image_width, image_height, options);
  if (points_px.size() != vectors_px.size())
    throw Error("cannot write '" + path + "': " + std::to_string(points_px.size()) + " points but " +
                std::to_string(vectors_px.size()) + " vectors");
  cv::Mat canvas = frame_canvas(image_width, image_height, options);
  const double s = frame_scale(image_width, image_height, options);
  std::vector<double> lengths;
  double sum2 = 0.0;
  for (const Eigen::Vector2d& v : vectors_px) {
    if (!v.allFinite()) continue;
    lengths.push_back(v.norm());
    sum2 += v.squaredNorm();
  }
  std::sort(lengths.begin(), lengths.end());
  const double longest = lengths.empty() ? 0.0 : lengths.back();
  const double p95 = lengths.empty() ? 0.0 : lengths[static_cast<std::size_t>(0.95 * (lengths.size() - 1))];
  const double side = std::max(canvas.cols, canvas.rows);
  // Arrow length on the canvas per px of vector.
  double scale = options.arrow_scale > 0.0 ? options.arrow_scale * s : 0.0;
  if (scale == 0.0) scale = p95 > 0.0 ? 0.04 * side / p95 : (longest > 0.0 ? 0.04 * side / longest : 1.0);
  const int dot = std::max(1, static_cast<int>(std::lround(side / 500.0)));
  for (std::size_t i = 0; i < points_px.size(); ++i) {
    if (!points_px[i].allFinite()) continue;
    cv::circle(canvas, to_canvas(points_px[i], s), dot << kShift, kPointColour, cv::FILLED, cv::LINE_AA, kShift);
  }
  for (std::size_t i = 0; i < points_px.size(); ++i) {
    const Eigen::Vector2d& p = points_px[i];
    const Eigen::Vector2d& v = vectors_px[i];
    if (!p.allFinite() || !v.allFinite() || v.norm() == 0.0) continue;
    const Eigen::Vector2d end = p + v * (scale / s);
    cv::arrowedLine(canvas, to_canvas(p, s), to_canvas(end, s), kArrowColour, 1, cv::LINE_AA, kShift, 0.25);
  }
  std::vector<std::string> text = {title};
  if (!lengths.empty()) {
    text.push_back("RMS " + fmt("%.4f", std::sqrt(sum2 / lengths.size())) + " px, max " + fmt("%.4f", longest) +
                   " px, " + std::to_string(lengths.size()) + " points");
    // Scale bar: a round vector length about 8% of the canvas.
    const double bar_px = round_down_125(0.08 * side / scale);
    const int bar = static_cast<int>(std::lround(bar_px * scale));
    text.push_back("arrows x" + fmt("%.4g", scale / s) + "; bar below = " + fmt("%.4g", bar_px) + " px");
    draw_text_block(canvas, text);
    const int y = canvas.rows - 12;
    cv::line(canvas, cv::Point(12, y), cv::Point(12 + bar, y), kArrowColour, 2);
    cv::line(canvas, cv::Point(12, y - 4), cv::Point(12, y + 4), kArrowColour, 2);
    cv::line(canvas, cv::Point(12 + bar, y - 4), cv::Point(12 + bar, y + 4), kArrowColour, 2);
    cv::putText(canvas, fmt("%.4g px", bar_px), cv::Point(18 + bar, y + 4), cv::FONT_HERSHEY_SIMPLEX,
                font_scale_for(canvas), kBlack, 1, cv::LINE_AA);
  } else {
    text.push_back("no vectors");
    draw_text_block(canvas, text);
  }
  write_png_atomically(path, canvas);
}

void plot_residuals(const std::string& path, const std::vector<ViewObservation>& views,
                    const CalibrationResult& result, const PlotOptions& options) {
  const auto outliers = outlier_set(result);
  std::vector<Eigen::Vector2d> points, vectors;
  for (std::size_t v = 0; v < views.size() && v < result.residuals_px.size(); ++v) {
    const auto& res = result.residuals_px[v];
    for (std::size_t i = 0; i < views[v].points_px.size() && i < res.size(); ++i) {
      if (outliers.count({static_cast<int>(v), static_cast<int>(i)})) continue;
      points.push_back(views[v].points_px[i]);
      vectors.push_back(res[i]);
    }
  }
  plot_vectors(path, result.intrinsics.width, result.intrinsics.height, points, vectors,
               "residuals (projected - observed), inliers of " + std::to_string(views.size()) + " views", options);
}

bool has_bias(const CalibrationResult& result) {
  for (const auto& view : result.bias_px)
    for (const Eigen::Vector2d& b : view)
      if (b.allFinite() && b.squaredNorm() > 0.0) return true;
  return false;
}

void plot_bias(const std::string& path, const std::vector<ViewObservation>& views, const CalibrationResult& result,
               const PlotOptions& options) {
  std::vector<Eigen::Vector2d> points, vectors;
  const bool any = has_bias(result);
  for (std::size_t v = 0; v < views.size(); ++v) {
    const bool used = result.used(v);
    if (!used) continue;
    const std::vector<Eigen::Vector2d>* bias = v < result.bias_px.size() ? &result.bias_px[v] : nullptr;
    for (std::size_t i = 0; i < views[v].points_px.size(); ++i) {
      points.push_back(views[v].points_px[i]);
      vectors.push_back(any && bias && i < bias->size() ? (*bias)[i] : Eigen::Vector2d::Zero());
    }
  }
  const std::string title = any ? "centre bias (predicted measured centre - projected 3-D centre)"
                                : "centre bias: not computed (no bias model output)";
  plot_vectors(path, result.intrinsics.width, result.intrinsics.height, points, vectors, title, options);
}

void plot_view_rms(const std::string& path, const std::vector<double>& view_rms_px,
                   const std::vector<std::string>& labels, double overall_rms_px, int width, int height) {
  if (width < 100 || height < 100 || width > 20000 || height > 20000)
    throw Error("cannot write '" + path + "': plot size " + std::to_string(width) + "x" + std::to_string(height) +
                " outside [100, 20000]");
  cv::Mat canvas(height, width, CV_8UC3, kWhite);
  const double fs = font_scale_for(canvas) * 1.2;
  const int left = 70, right = 20, top = 40, bottom = 50;
  const int plot_w = width - left - right, plot_h = height - top - bottom;
  double top_value = overall_rms_px;
  for (double v : view_rms_px)
    if (std::isfinite(v)) top_value = std::max(top_value, v);
  if (!(top_value > 0.0)) top_value = 1.0;
  top_value *= 1.1;
  const auto y_of = [&](double v) { return top + plot_h - static_cast<int>(std::lround(v / top_value * plot_h)); };
  // Axis with ticks at round values.
  cv::line(canvas, cv::Point(left, top), cv::Point(left, top + plot_h), kBlack, 1);
  cv::line(canvas, cv::Point(left, top + plot_h), cv::Point(left + plot_w, top + plot_h), kBlack, 1);
  const double tick = round_down_125(top_value / 4.0);
  for (double t = 0.0; t <= top_value; t += tick) {
    const int y = y_of(t);
    cv::line(canvas, cv::Point(left - 4, y), cv::Point(left, y), kBlack, 1);
    cv::line(canvas, cv::Point(left + 1, y), cv::Point(left + plot_w, y), cv::Scalar(230, 230, 230), 1);
    cv::putText(canvas, fmt("%.3g", t), cv::Point(6, y + 4), cv::FONT_HERSHEY_SIMPLEX, fs * 0.8, kBlack, 1,
                cv::LINE_AA);
  }
  const std::size_t n = view_rms_px.size();
  const double slot = n > 0 ? static_cast<double>(plot_w) / n : plot_w;
  const int label_every = std::max<int>(1, static_cast<int>(std::ceil(28.0 / slot)));
  for (std::size_t i = 0; i < n; ++i) {
    const int x0 = left + static_cast<int>(std::lround(i * slot + 0.15 * slot));
    const int x1 = left + static_cast<int>(std::lround((i + 1) * slot - 0.15 * slot));
    const double v = std::isfinite(view_rms_px[i]) ? view_rms_px[i] : 0.0;
    cv::rectangle(canvas, cv::Point(x0, y_of(v)), cv::Point(std::max(x0, x1), top + plot_h), kBarColour,
                  cv::FILLED);
    if (static_cast<int>(i) % label_every == 0) {
      const std::string label = i < labels.size() ? labels[i] : std::to_string(i);
      int base = 0;
      const cv::Size ts = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, fs * 0.8, 1, &base);
      cv::putText(canvas, label, cv::Point((x0 + x1) / 2 - ts.width / 2, top + plot_h + 8 + ts.height),
                  cv::FONT_HERSHEY_SIMPLEX, fs * 0.8, kBlack, 1, cv::LINE_AA);
    }
  }
  if (overall_rms_px > 0.0) {
    const int y = y_of(overall_rms_px);
    for (int x = left; x < left + plot_w; x += 12)
      cv::line(canvas, cv::Point(x, y), cv::Point(std::min(x + 6, left + plot_w), y), kArrowColour, 1);
  }
  cv::putText(canvas, "RMS reprojection error per view, px" +
                          (overall_rms_px > 0.0 ? " (dashed: overall " + fmt("%.4f", overall_rms_px) + ")" : std::string()),
              cv::Point(left, 26), cv::FONT_HERSHEY_SIMPLEX, fs, kBlack, 1, cv::LINE_AA);
  cv::putText(canvas, "view", cv::Point(left + plot_w / 2 - 15, height - 8), cv::FONT_HERSHEY_SIMPLEX, fs * 0.8,
              kBlack, 1, cv::LINE_AA);
  write_png_atomically(path, canvas);
}

void plot_coverage(const std::string& path, int image_width, int image_height,
                   const std::vector<ViewObservation>& views, const PlotOptions& options) {
  check_frame(path, image_width, image_height, options);
  cv::Mat canvas = frame_canvas(image_width, image_height, options);
  const double s = frame_scale(image_width, image_height, options);
  const int cell = options.coverage_cell_px > 0
                       ? options.coverage_cell_px
                       : std::max(1, static_cast<int>(std::ceil(std::max(image_width, image_height) / 16.0)));
  const int nx = (image_width + cell - 1) / cell, ny = (image_height + cell - 1) / cell;
  std::vector<int> count(static_cast<std::size_t>(nx) * ny, 0);
  int points = 0;
  for (const ViewObservation& v : views)
    for (const Eigen::Vector2d& p : v.points_px) {
      if (!p.allFinite()) continue;
      ++points;
      // Pixel (x, y) covers [x - 0.5, x + 0.5): cell c covers pixels c*cell .. (c+1)*cell - 1.
      const int cx = static_cast<int>(std::floor((p.x() + 0.5) / cell));
      const int cy = static_cast<int>(std::floor((p.y() + 0.5) / cell));
      if (cx >= 0 && cx < nx && cy >= 0 && cy < ny) ++count[static_cast<std::size_t>(cy) * nx + cx];
    }
  const int most = count.empty() ? 0 : *std::max_element(count.begin(), count.end());
  int empty = 0;
  for (int cy = 0; cy < ny; ++cy)
    for (int cx = 0; cx < nx; ++cx) {
      const int c = count[static_cast<std::size_t>(cy) * nx + cx];
      const cv::Point a(static_cast<int>(std::lround((cx * cell - 0.5) * s)),
                        static_cast<int>(std::lround((cy * cell - 0.5) * s)));
      const cv::Point b(static_cast<int>(std::lround(((cx + 1) * cell - 0.5) * s)),
                        static_cast<int>(std::lround(((cy + 1) * cell - 0.5) * s)));
      if (c == 0) {
        ++empty;
      } else {
        // Light green for one point up to dark green for the densest cell.
        const double f = most > 1 ? std::log(static_cast<double>(c)) / std::log(static_cast<double>(most)) : 1.0;
        const cv::Scalar shade(220 - 160 * f, 245 - 110 * f, 220 - 160 * f);
        cv::rectangle(canvas, a, b, shade, cv::FILLED);
      }
      cv::rectangle(canvas, a, b, cv::Scalar(225, 225, 225), 1);
    }
  cv::rectangle(canvas, cv::Rect(0, 0, canvas.cols, canvas.rows), kGrey, 1);
  const int dot = std::max(1, static_cast<int>(std::lround(std::max(canvas.cols, canvas.rows) / 500.0)));
  for (const ViewObservation& v : views)
    for (const Eigen::Vector2d& p : v.points_px)
      if (p.allFinite())
        cv::circle(canvas, to_canvas(p, s), dot << kShift, kPointColour, cv::FILLED, cv::LINE_AA, kShift);
  draw_text_block(canvas, {"coverage: " + std::to_string(points) + " points in " + std::to_string(views.size()) +
                               " views",
                           std::to_string(empty) + " of " + std::to_string(nx * ny) + " cells (" +
                               std::to_string(cell) + " px) empty; darkest cell " + std::to_string(most) + " points"});
  write_png_atomically(path, canvas);
}

void plot_heat_map(const std::string& path, int image_width, int image_height,
                   const std::vector<Eigen::Vector2d>& samples_px, const std::vector<double>& values, double step_px,
                   const std::string& title, const std::vector<Eigen::Vector2d>& outline_px, double max_value,
                   const PlotOptions& options) {
  check_frame(path, image_width, image_height, options);
  if (samples_px.size() != values.size())
    throw Error("cannot write '" + path + "': " + std::to_string(samples_px.size()) + " samples but " +
                std::to_string(values.size()) + " values");
  if (!(step_px > 0.0) || !std::isfinite(step_px)) throw Error("cannot write '" + path + "': step must be positive");
  cv::Mat canvas = frame_canvas(image_width, image_height, options);
  const double s = frame_scale(image_width, image_height, options);
  double top = max_value, sum2 = 0.0, most = 0.0;
  int count = 0;
  for (double v : values)
    if (std::isfinite(v)) {
      most = std::max(most, v);
      sum2 += v * v;
      ++count;
    }
  if (!(top > 0.0)) top = most > 0.0 ? most : 1.0;
  // White -> yellow -> red -> dark red (BGR).
  auto colour = [](double f) {
    f = std::clamp(f, 0.0, 1.0);
    if (f < 0.5) return cv::Scalar(255 - 510 * f, 255, 255);
    if (f < 0.8) return cv::Scalar(0, 255 - 850 * (f - 0.5), 255);
    return cv::Scalar(0, 0, 255 - 400 * (f - 0.8));
  };
  for (std::size_t k = 0; k < samples_px.size(); ++k) {
    const Eigen::Vector2d& q = samples_px[k];
    const cv::Point a(static_cast<int>(std::lround((q.x() - 0.5 * step_px) * s)),
                      static_cast<int>(std::lround((q.y() - 0.5 * step_px) * s)));
    const cv::Point b(static_cast<int>(std::lround((q.x() + 0.5 * step_px) * s)),
                      static_cast<int>(std::lround((q.y() + 0.5 * step_px) * s)));
    cv::rectangle(canvas, a, b, std::isfinite(values[k]) ? colour(values[k] / top) : kGrey, cv::FILLED);
  }
  if (outline_px.size() >= 3) {
    std::vector<cv::Point> poly;
    for (const Eigen::Vector2d& p : outline_px) poly.push_back(to_canvas(p, s));
    cv::polylines(canvas, poly, true, kPointColour, 2, cv::LINE_AA, kShift);
  }
  cv::rectangle(canvas, cv::Rect(0, 0, canvas.cols, canvas.rows), kGrey, 1);
  // Colour bar along the bottom.
  const int bar_w = std::max(60, canvas.cols / 3), bar_h = std::max(8, canvas.rows / 60);
  const int x0 = 10, y0 = canvas.rows - bar_h - 10;
  cv::rectangle(canvas, cv::Rect(x0 - 2, y0 - 2, bar_w + 4, bar_h + 4), kWhite, cv::FILLED);
  for (int x = 0; x < bar_w; ++x)
    cv::line(canvas, cv::Point(x0 + x, y0), cv::Point(x0 + x, y0 + bar_h), colour(static_cast<double>(x) / bar_w), 1);
  cv::rectangle(canvas, cv::Rect(x0, y0, bar_w, bar_h), kBlack, 1);
  draw_text_block(canvas, {title, "colour bar: 0 .. " + fmt("%.3g", top) + " px (left to right)",
                           "RMS " + fmt("%.4g", count > 0 ? std::sqrt(sum2 / count) : 0.0) + " px, max " +
                               fmt("%.4g", most) + " px over " + std::to_string(count) + " samples"});
  write_png_atomically(path, canvas);
}

}  // namespace circlecal
