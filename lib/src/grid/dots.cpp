// Candidate dots: threshold against the local mean, connected regions, shape filters.
#include <circlecal/dots.hpp>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace circlecal {

bool DotCandidateOptions::IsValid(std::string* error) const {
  auto bad = [&](const char* m) {
    if (error) *error = m;
    return false;
  };
  if (!(min_radius_px >= 1.0) || !std::isfinite(min_radius_px)) return bad("min radius must be >= 1 px");
  if (!(max_radius_px >= 0.0) || !std::isfinite(max_radius_px)) return bad("max radius must be >= 0 px");
  if (max_radius_px > 0.0 && max_radius_px < min_radius_px) return bad("max radius is below min radius");
  if (!(min_fill > 0.0 && min_fill < max_fill)) return bad("fill bounds must satisfy 0 < min < max");
  if (!(min_convexity > 0.0 && min_convexity <= 1.0)) return bad("min convexity must be in (0, 1]");
  if (!(max_axis_ratio >= 1.0)) return bad("max axis ratio must be >= 1");
  return true;
}

namespace {

cv::Mat to_u8(const GrayImage& image) {
  cv::Mat m(image.height, image.width, CV_8UC1);
  for (int y = 0; y < image.height; ++y) {
    auto* row = m.ptr<uchar>(y);
    for (int x = 0; x < image.width; ++x) {
      const float v = image.at(x, y);
      row[x] = std::isfinite(v) ? cv::saturate_cast<uchar>(v) : 0;
    }
  }
  return m;
}

// Dark regions (value below the local mean by `offset`) of a u8 image, as candidates.
std::vector<DotCandidate> dark_regions(const cv::Mat& u8, const DotCandidateOptions& options, double max_radius,
                                       Polarity polarity) {
  // The local mean window must be large against the largest dot, or a big dot's inside
  // reads as background.
  int block = static_cast<int>(std::ceil(4.0 * max_radius)) | 1;
  block = std::max(block, 15);
  cv::Mat mean;
  cv::blur(u8, mean, cv::Size(block, block), cv::Point(-1, -1), cv::BORDER_REPLICATE);
  cv::Mat binary = (u8 + 8) < mean;  // 8 grey levels below the local mean
  // Two-level hierarchy: outer boundaries of every component at the top level (including
  // dots nested in holes of a surrounding region), holes below them. Holes are skipped: a
  // hole in a light region is the outline of a dark dot, not a light one.
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  cv::findContours(binary, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE);
  std::vector<DotCandidate> out;
  const double min_area = M_PI * options.min_radius_px * options.min_radius_px * 0.5;
  const double max_area = M_PI * max_radius * max_radius * 1.5;
  for (std::size_t ci = 0; ci < contours.size(); ++ci) {
    const auto& contour = contours[ci];
    if (hierarchy[ci][3] >= 0) continue;  // a hole
    if (contour.size() < 6) continue;
    const cv::Moments mo = cv::moments(contour);
    const double area = std::abs(mo.m00);
    if (area < min_area || area > max_area) continue;
    const double cx = mo.m10 / mo.m00, cy = mo.m01 / mo.m00;
    // Moment ellipse from the normalised central second moments.
    const double mu20 = mo.mu20 / mo.m00, mu02 = mo.mu02 / mo.m00, mu11 = mo.mu11 / mo.m00;
    const double common = std::sqrt(std::max(0.0, 0.25 * (mu20 - mu02) * (mu20 - mu02) + mu11 * mu11));
    const double l1 = 0.5 * (mu20 + mu02) + common, l2 = 0.5 * (mu20 + mu02) - common;
    if (!(l2 > 0.0)) continue;
    const double a = 2.0 * std::sqrt(l1), b = 2.0 * std::sqrt(l2);
    if (a / b > options.max_axis_ratio) continue;
    const double fill = area / (M_PI * a * b);
    if (fill < options.min_fill || fill > options.max_fill) continue;
    std::vector<cv::Point> hull;
    cv::convexHull(contour, hull);
    const double hull_area = cv::contourArea(hull);
    if (!(hull_area > 0.0) || area / hull_area < options.min_convexity) continue;
    const double radius = std::sqrt(a * b);
    if (radius < options.min_radius_px || radius > max_radius) continue;
    DotCandidate c;
    c.hint.center_px = {cx, cy};
    c.hint.radius_px = radius;
    c.hint.polarity = polarity;
    c.ellipse = {c.hint.center_px, a, b, 0.5 * std::atan2(2.0 * mu11, mu20 - mu02)};
    c.area_px = area;
    out.push_back(c);
  }
  return out;
}

}  // namespace

DotCandidateResult find_dot_candidates(const GrayImage& image, const DotCandidateOptions& options) {
  DotCandidateResult result;
  std::string why;
  if (!options.IsValid(&why)) {
    result.message = why;
    return result;
  }
  if (image.empty()) {
    result.message = "empty image";
    return result;
  }
  const double max_radius =
      options.max_radius_px > 0.0 ? options.max_radius_px : 0.25 * std::min(image.width, image.height);
  if (max_radius < options.min_radius_px) {
    result.message = "image too small for the minimum dot radius";
    return result;
  }
  const cv::Mat u8 = to_u8(image);
  std::vector<DotCandidate> dark, light;
  if (options.polarity != Polarity::light) dark = dark_regions(u8, options, max_radius, Polarity::dark);
  if (options.polarity != Polarity::dark) light = dark_regions(255 - u8, options, max_radius, Polarity::light);
  // Automatic: the polarity that yields more dot-like regions wins (ties: dark).
  result.dots = light.size() > dark.size() ? std::move(light) : std::move(dark);
  std::sort(result.dots.begin(), result.dots.end(), [](const DotCandidate& a, const DotCandidate& b) {
    if (a.hint.center_px.y() != b.hint.center_px.y()) return a.hint.center_px.y() < b.hint.center_px.y();
    return a.hint.center_px.x() < b.hint.center_px.x();
  });
  return result;
}

}  // namespace circlecal
