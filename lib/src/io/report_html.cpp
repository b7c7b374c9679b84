#include <circlecal/report_html.hpp>

#include <circlecal/atomic_file.hpp>
#include <circlecal/error.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace circlecal {

namespace {

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string num(double v, const char* f = "%.6g") {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string read_binary(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot write the HTML report: cannot read plot '" + path + "'");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Histogram of the residual norms of the inlier points, as inline SVG.
std::string residual_histogram(const CalibrationResult& r) {
  std::vector<double> norms;
  std::vector<std::vector<bool>> out(r.residuals_px.size());
  for (std::size_t v = 0; v < r.residuals_px.size(); ++v) out[v].assign(r.residuals_px[v].size(), false);
  for (const PointIndex& o : r.outliers)
    if (o.view >= 0 && static_cast<std::size_t>(o.view) < out.size() && o.point >= 0 &&
        static_cast<std::size_t>(o.point) < out[o.view].size())
      out[o.view][o.point] = true;
  for (std::size_t v = 0; v < r.residuals_px.size(); ++v)
    for (std::size_t i = 0; i < r.residuals_px[v].size(); ++i)
      if (!out[v][i] && r.residuals_px[v][i].allFinite()) norms.push_back(r.residuals_px[v][i].norm());
  if (norms.empty()) return "<p>no residuals</p>";
  std::sort(norms.begin(), norms.end());
  const double top = norms[static_cast<std::size_t>(0.99 * (norms.size() - 1))] * 1.05 + 1e-12;
  const int bins = 30;
  std::vector<int> count(bins, 0);
  for (double x : norms) ++count[std::min(bins - 1, static_cast<int>(x / top * bins))];
  const int most = *std::max_element(count.begin(), count.end());
  const int w = 600, h = 200, bw = w / bins;
  std::string svg = "<svg width=\"" + std::to_string(w + 20) + "\" height=\"" +
                    std::to_string(h + 40) + "\" role=\"img\" aria-label=\"residual histogram\">";
  for (int b = 0; b < bins; ++b) {
    const int bh = most > 0 ? static_cast<int>(std::lround(static_cast<double>(count[b]) / most * h)) : 0;
    svg += "<rect x=\"" + std::to_string(10 + b * bw) + "\" y=\"" + std::to_string(10 + h - bh) + "\" width=\"" +
           std::to_string(bw - 1) + "\" height=\"" + std::to_string(bh) + "\" fill=\"#3b6ea5\"><title>" +
           num(b * top / bins, "%.3g") + "-" + num((b + 1) * top / bins, "%.3g") + " px: " + std::to_string(count[b]) +
           "</title></rect>";
  }
  svg += "<text x=\"10\" y=\"" + std::to_string(h + 30) + "\" font-size=\"12\">0 px</text><text x=\"" +
         std::to_string(w - 60) + "\" y=\"" + std::to_string(h + 30) + "\" font-size=\"12\">" + num(top, "%.3g") +
         " px</text></svg>";
  return svg + "<p>|residual| of the " + std::to_string(norms.size()) + " inlier points; median " +
         num(norms[norms.size() / 2], "%.4g") + " px, 99th percentile " +
         num(norms[static_cast<std::size_t>(0.99 * (norms.size() - 1))], "%.4g") + " px.</p>";
}

// Per used view: the residual vectors over the image frame, 320 px wide, one arrow per
// inlier point, scaled so that the largest residual of all views is 8% of the width.
std::string per_view_residuals(const CalibrationResult& r, const std::vector<ViewObservation>& views) {
  const double w = r.intrinsics.width, ht = r.intrinsics.height;
  if (views.empty() || !(w > 0) || !(ht > 0)) return "";
  double most = 0.0;
  for (const auto& v : r.residuals_px)
    for (const Eigen::Vector2d& e : v)
      if (e.allFinite()) most = std::max(most, e.norm());
  const double s = 320.0 / w, arrow = most > 0.0 ? 0.08 * 320.0 / most : 0.0;
  std::string h = "<p>arrows: residual (projected - observed) &times; " + num(arrow / s, "%.3g") +
                  " (the largest, " + num(most, "%.3g") + " px, is 8% of the frame's width)</p>\n<div>";
  for (std::size_t v = 0; v < views.size() && v < r.residuals_px.size(); ++v) {
    if (!r.used(v)) continue;
    h += "<svg width=\"320\" height=\"" + num(ht * s, "%.0f") + "\" style=\"border:1px solid #ccc;margin:2px\">"
         "<text x=\"4\" y=\"14\" font-size=\"12\">view " + std::to_string(v) + ", RMS " +
         (v < r.view_rms_px.size() ? num(r.view_rms_px[v], "%.3f") : std::string("")) + " px</text>";
    for (std::size_t i = 0; i < views[v].points_px.size() && i < r.residuals_px[v].size(); ++i) {
      const Eigen::Vector2d p = views[v].points_px[i] * s, e = r.residuals_px[v][i];
      if (!p.allFinite() || !e.allFinite()) continue;
      h += "<line x1=\"" + num(p.x(), "%.1f") + "\" y1=\"" + num(p.y(), "%.1f") + "\" x2=\"" +
           num(p.x() + e.x() * arrow, "%.1f") + "\" y2=\"" + num(p.y() + e.y() * arrow, "%.1f") +
           "\" stroke=\"#c03030\" stroke-width=\"1\"/>";
    }
    h += "</svg>";
  }
  return h + "</div>\n";
}

}  // namespace

std::string base64_encode(const std::string& bytes) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += table[(v >> 18) & 63];
    out += table[(v >> 12) & 63];
    out += table[(v >> 6) & 63];
    out += table[v & 63];
  }
  if (i < bytes.size()) {
    unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    out += table[(v >> 18) & 63];
    out += table[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? table[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

std::string render_report_html(const HtmlReportInput& in) {
  if (!in.result) throw Error("cannot write the HTML report: no calibration result");
  const CalibrationResult& r = *in.result;
  const ReportExtras& x = in.extras;
  std::string h;
  h += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + escape(in.title) +
       "</title>\n<style>body{font-family:sans-serif;max-width:1100px;margin:1em auto;padding:0 1em}"
       "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;padding:2px 8px;text-align:right}"
       "th{background:#eee}td.l{text-align:left}img{max-width:100%;border:1px solid #ccc}figure{margin:1em 0}"
       ".bad{color:#a00}</style></head>\n<body>\n";
  h += "<h1>" + escape(in.title) + "</h1>\n";
  h += "<p>model <b>" + std::string(to_string(r.intrinsics.model)) + "</b>, image " + std::to_string(r.intrinsics.width) +
       "x" + std::to_string(r.intrinsics.height) + ", locator " + escape(x.locator) + ", bias " + escape(x.bias) +
       ", status " + std::string(to_string(r.status)) + ": " + escape(r.message) + "</p>\n";
  h += "<p id=\"rms\">RMS reprojection error <b>" + num(r.rms_reprojection_error_px, "%.4f") + " px</b>; " +
       std::to_string(r.outliers.size()) + " outlier points; observation sigma " +
       num(r.observation_sigma_px, "%.4f") + " px.</p>\n";
  h += "<h2>Parameters</h2>\n<table id=\"parameters\"><tr><th>name</th><th>value</th><th>&sigma;</th></tr>\n";
  const std::vector<std::string> names = parameter_names(r.intrinsics.model);
  for (std::size_t i = 0; i < r.intrinsics.params.size(); ++i)
    h += "<tr><td class=\"l\">" + (i < names.size() ? names[i] : "p" + std::to_string(i)) + "</td><td>" +
         num(r.intrinsics.params[i], "%.6f") + "</td><td>" +
         (i < r.param_stddev.size() ? num(r.param_stddev[i], "%.6f") : std::string("n/a")) + "</td></tr>\n";
  h += "</table>\n";
  h += "<h2>Projection uncertainty</h2>\n";
  if (x.has_uncertainty) {
    h += "<p>mrcal's rms-stdev (1&sigma;), observation noise propagated through the intrinsics and every board pose, "
         "at " + (x.uncertainty_range_m > 0.0 ? num(x.uncertainty_range_m) + " m" : std::string("infinity")) +
         ": observed region RMS <b>" + num(x.uncertainty_rms_px_observed, "%.4f") + " px</b> (max " +
         num(x.uncertainty_max_px_observed, "%.4f") + " px), whole image RMS " +
         num(x.uncertainty_rms_px_image, "%.4f") + " px.</p>\n";
  } else {
    h += "<p>not computed (no covariance)</p>\n";
  }
  if (in.has_crossval) {
    const double ratio = in.crossval_predicted_rms_px > 0.0 ? in.crossval_diff_rms_px / in.crossval_predicted_rms_px : NAN;
    h += "<h2>Cross-validation</h2>\n<p id=\"crossval\">interleaved halves differ by " +
         num(in.crossval_diff_rms_px, "%.4f") + " px RMS; their combined uncertainty predicts " +
         num(in.crossval_predicted_rms_px, "%.4f") + " px (ratio " + num(ratio, "%.2f") + ": " +
         (ratio <= 2.0 ? "consistent" : "<span class=\"bad\">the model does not fit</span>") +
         "). mrcal's criterion: about 1; more than 2 means the model does not fit the data.</p>\n";
  }
  h += "<h2>Images</h2>\n<table id=\"views\"><tr><th>view</th><th>image</th><th>used</th><th>RMS px</th><th>outliers</th></tr>\n";
  for (std::size_t v = 0; v < x.image_paths.size(); ++v) {
    int outl = 0;
    for (const PointIndex& o : r.outliers) outl += static_cast<std::size_t>(o.view) == v;
    const bool used = r.used(v);
    h += "<tr><td>" + std::to_string(v) + "</td><td class=\"l\">" + escape(x.image_paths[v]) + "</td><td>" +
         (used ? "yes" : "<span class=\"bad\">no</span>") + "</td><td>" +
         (v < r.view_rms_px.size() ? num(r.view_rms_px[v], "%.4f") : std::string("")) + "</td><td>" +
         std::to_string(outl) + "</td></tr>\n";
  }
  h += "</table>\n<h3>Rejected images</h3>\n";
  if (x.rejected_images.empty()) {
    h += "<p>none</p>\n";
  } else {
    h += "<table id=\"rejected\"><tr><th>image</th><th>why</th></tr>\n";
    for (const RejectedImage& rej : x.rejected_images)
      h += "<tr><td class=\"l\">" + escape(rej.path) + "</td><td class=\"l\">" + escape(rej.reason) + "</td></tr>\n";
    h += "</table>\n";
  }
  h += "<h2>Residual distribution</h2>\n" + residual_histogram(r) + "\n";
  h += "<h2>Residual vectors per view</h2>\n" + per_view_residuals(r, in.views);
  double bias_max = 0.0, bias_sum2 = 0.0;
  int bias_n = 0;
  for (const auto& view : r.bias_px)
    for (const Eigen::Vector2d& b : view) {
      bias_max = std::max(bias_max, b.norm());
      bias_sum2 += b.squaredNorm();
      ++bias_n;
    }
  h += "<h2>Bias model</h2>\n<p>predicted measured centre minus projected 3-D centre: RMS " +
       num(bias_n ? std::sqrt(bias_sum2 / bias_n) : 0.0, "%.4f") + " px, max " + num(bias_max, "%.4f") + " px over " +
       std::to_string(bias_n) + " points (bias setting " + escape(x.bias) + ").</p>\n";
  if (r.calobject_warp_m.size() == 2) {
    const bool sd = r.calobject_warp_sigma_m.size() == 2;
    h += "<h2>Board warp</h2>\n<p id=\"warp\">calobject_warp: " + num(1e3 * r.calobject_warp_m[0], "%.3f") + " &plusmn; " +
         (sd ? num(1e3 * r.calobject_warp_sigma_m[0], "%.3f") : std::string("n/a")) + " mm along x, " +
         num(1e3 * r.calobject_warp_m[1], "%.3f") + " &plusmn; " +
         (sd ? num(1e3 * r.calobject_warp_sigma_m[1], "%.3f") : std::string("n/a")) + " mm along y</p>\n";
  }
  h += "<h2>Outliers</h2>\n";
  if (r.outliers.empty()) {
    h += "<p>none</p>\n";
  } else {
    h += "<table id=\"outliers\"><tr><th>view</th><th>point</th><th>residual x</th><th>residual y</th></tr>\n";
    for (const PointIndex& o : r.outliers) {
      Eigen::Vector2d res(NAN, NAN);
      if (o.view >= 0 && static_cast<std::size_t>(o.view) < r.residuals_px.size() && o.point >= 0 &&
          static_cast<std::size_t>(o.point) < r.residuals_px[o.view].size())
        res = r.residuals_px[o.view][o.point];
      h += "<tr><td>" + std::to_string(o.view) + "</td><td>" + std::to_string(o.point) + "</td><td>" +
           num(res.x(), "%.3f") + "</td><td>" + num(res.y(), "%.3f") + "</td></tr>\n";
    }
    h += "</table>\n";
  }
  h += "<h2>Plots</h2>\n";
  for (const auto& [caption, file] : in.plots)
    h += "<figure><img alt=\"" + escape(caption) + "\" src=\"data:image/png;base64," + base64_encode(read_binary(file)) +
         "\"><figcaption>" + escape(caption) + "</figcaption></figure>\n";
  // Marks how many images decoded, once they all have loaded (read back by the tests).
  h += "<script>window.addEventListener('load',function(){var im=document.images,ok=0;"
       "for(var i=0;i<im.length;++i)if(im[i].complete&&im[i].naturalWidth>0)++ok;"
       "document.body.setAttribute('data-images-ok',ok+'/'+im.length);});</script>\n";
  h += "</body></html>\n";
  return h;
}

void write_report_html(const std::string& path, const HtmlReportInput& input) {
  write_file_atomically(path, render_report_html(input));
}

}  // namespace circlecal
