// Candidate dots in a whole image.
//
// Method:
//  1. The image as 8-bit grey (non-finite pixels read as 0) and a pyramid of 2x2 means.
//  2. Level l looks for dots of radius kBandLow..kBandHigh level pixels (2^l times that in
//     the image; level 0 from min_radius_px): a pixel is a dot pixel when it differs from
//     the mean of a kWindow-wide box around it by more than min_contrast, darker or lighter.
//     The window is ~3.5 of the band's largest radii: large against the dots it looks for,
//     small against shadows and vignetting. Every dot fits the window on some level, so one
//     window size serves radii from 3 px to a quarter of the image at ~1.33 image passes.
//  3. Connected regions (4-connected, so that dots a pixel apart stay apart) as runs of
//     pixels joined by union-find, with exact pixel moments summed per run. Cheap tests
//     (area, extent, image border) come first, then the moment ellipse (axis ratio, fill =
//     area / ellipse area, radius band), and only then the ones that walk the region's runs:
//     digital convexity (pixels / pixels inside the hull of their centres) and the mismatch
//     between region and ellipse (1 - IoU).
//  4. The same dot found on two levels: keep the best-shaped (fill, convexity).
//  5. Each survivor measured again at full resolution with a threshold halfway between its
//     own grey and its background's, so that radius, ellipse and area do not depend on the
//     level or on the blur.
//  6. A region holding several much smaller candidates (a dense grid seen whole on a coarse
//     level) is dropped.
//  7. Automatic polarity: both are run; the polarity whose candidates form the largest
//     lattice (dots halfway between two similar neighbours in two directions, linked) wins,
//     so scattered clutter, however much, does not.
// Everything runs on one thread; OpenCV's own parallel filters give identical results
// whatever its thread count.
#include <circlecal/dots.hpp>

#include "grid/dot_search.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numeric>

namespace circlecal {

bool DotCandidateOptions::IsValid(std::string* error) const {
  auto bad = [&](const char* m) {
    if (error) *error = m;
    return false;
  };
  if (!(min_radius_px >= 1.0) || !std::isfinite(min_radius_px)) return bad("min radius must be >= 1 px");
  if (!(max_radius_px >= 0.0) || !std::isfinite(max_radius_px)) return bad("max radius must be >= 0 px");
  if (max_radius_px > 0.0 && max_radius_px < min_radius_px) return bad("max radius is below min radius");
  if (!(min_fill > 0.0 && min_fill < max_fill) || !std::isfinite(max_fill))
    return bad("fill bounds must satisfy 0 < min < max");
  if (!(min_convexity > 0.0 && min_convexity <= 1.0)) return bad("min convexity must be in (0, 1]");
  if (!(max_axis_ratio >= 1.0) || !std::isfinite(max_axis_ratio)) return bad("max axis ratio must be >= 1");
  if (!(min_contrast > 0.0 && min_contrast < 255.0)) return bad("min contrast must be in (0, 255)");
  if (!(max_ellipse_mismatch >= 0.0 && max_ellipse_mismatch <= 1.0)) return bad("max ellipse mismatch must be in [0, 1]");
  return true;
}

namespace {

constexpr double kPi = 3.14159265358979323846;
// Radius band of one pyramid level, in that level's pixels. Consecutive levels overlap
// (3..12 then 6..24 image pixels, ...), so a dot is always inside one band with margin.
constexpr double kBandLow = 3.0;
constexpr double kBandHigh = 12.0;
constexpr int kWindow = 41;  // local-mean box, about 3.5 x kBandHigh
// Upper bound on the work of the neighbourhood searches (merging, clusters, polarity), in
// candidate pairs looked at: keeps pathological images bounded.
constexpr std::int64_t kMaxPairChecks = 20'000'000;

struct Run {
  int y, x0, x1;  // pixels x0 .. x1-1 of row y
};

struct Blob {
  std::int64_t n = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  int xmin = INT_MAX, xmax = -1, ymin = INT_MAX, ymax = -1;
};

// Runs of a 0/255 mask and their 4-connected components, with per-component moments.
struct Components {
  std::vector<Run> runs;
  std::vector<int> row_begin;  // runs of row y: [row_begin[y], row_begin[y+1])
  std::vector<int> comp;       // component of each run
  std::vector<int> parent;
  std::vector<Blob> blobs;

  void build(const cv::Mat& mask) {
    extract_runs(mask);
    label(mask.rows);
    blobs.assign(num_, Blob{});
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const Run& r = runs[i];
      Blob& b = blobs[comp[i]];
      const std::int64_t c = r.x1 - r.x0, y = r.y;
      const std::int64_t sx = c * (r.x0 + r.x1 - 1) / 2;
      b.n += c;
      b.sx += sx;
      b.sy += c * y;
      b.sxx += s2(r.x1 - 1) - s2(r.x0 - 1);
      b.syy += c * y * y;
      b.sxy += sx * y;
      b.xmin = std::min(b.xmin, r.x0);
      b.xmax = std::max(b.xmax, r.x1 - 1);
      b.ymin = std::min(b.ymin, r.y);
      b.ymax = std::max(b.ymax, r.y);
    }
  }

  // Runs of each component in `wanted` (a component index or -1 per component), grouped:
  // runs of group g are members[group_begin[g] .. group_begin[g+1]), in raster order.
  void group(const std::vector<int>& wanted, int groups, std::vector<int>* group_begin,
             std::vector<int>* members) const {
    group_begin->assign(groups + 1, 0);
    for (std::size_t i = 0; i < runs.size(); ++i)
      if (wanted[comp[i]] >= 0) ++(*group_begin)[wanted[comp[i]] + 1];
    for (int g = 0; g < groups; ++g) (*group_begin)[g + 1] += (*group_begin)[g];
    members->resize((*group_begin)[groups]);
    std::vector<int> fill(group_begin->begin(), group_begin->end() - 1);
    for (std::size_t i = 0; i < runs.size(); ++i)
      if (wanted[comp[i]] >= 0) (*members)[fill[wanted[comp[i]]]++] = static_cast<int>(i);
  }

 private:
  int num_ = 0;

  static std::int64_t s2(std::int64_t k) { return k < 0 ? 0 : k * (k + 1) * (2 * k + 1) / 6; }

  void extract_runs(const cv::Mat& mask) {
    runs.clear();
    row_begin.assign(mask.rows + 1, 0);
    const int w = mask.cols;
    for (int y = 0; y < mask.rows; ++y) {
      row_begin[y] = static_cast<int>(runs.size());
      const uchar* p = mask.ptr<uchar>(y);
      int x = 0;
      while (x < w) {
        for (std::uint64_t v; x + 8 <= w; x += 8) {
          std::memcpy(&v, p + x, 8);
          if (v) break;
        }
        while (x < w && !p[x]) ++x;
        if (x >= w) break;
        const int x0 = x;
        for (std::uint64_t v; x + 8 <= w; x += 8) {
          std::memcpy(&v, p + x, 8);
          if (v != ~std::uint64_t{0}) break;
        }
        while (x < w && p[x]) ++x;
        runs.push_back({y, x0, x});
      }
    }
    row_begin[mask.rows] = static_cast<int>(runs.size());
  }

  int find(int i) {
    while (parent[i] != i) {
      parent[i] = parent[parent[i]];
      i = parent[i];
    }
    return i;
  }

  void label(int rows) {
    parent.resize(runs.size());
    std::iota(parent.begin(), parent.end(), 0);
    for (int y = 1; y < rows; ++y) {
      int p = row_begin[y - 1];
      const int pe = row_begin[y];
      for (int r = row_begin[y]; r < row_begin[y + 1]; ++r) {
        while (p < pe && runs[p].x1 <= runs[r].x0) ++p;
        for (int q = p; q < pe && runs[q].x0 < runs[r].x1; ++q) {
          const int a = find(r), b = find(q);
          if (a < b) parent[b] = a;
          else if (b < a) parent[a] = b;
        }
      }
    }
    // Roots are the smallest run index of their component, so they come first.
    comp.resize(runs.size());
    num_ = 0;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const int root = find(static_cast<int>(i));
      comp[i] = root == static_cast<int>(i) ? num_++ : comp[root];
    }
  }
};

// Moment ellipse of a region (its pixels as unit squares).
struct Shape {
  double cx = 0, cy = 0, a = 0, b = 0, angle = 0, area = 0, fill = 0, convexity = 0, mismatch = 0;
  double mu20 = 0, mu02 = 0, mu11 = 0;  // central second moments
  double radius() const { return std::sqrt(a * b); }
};

bool moment_ellipse(const Blob& bl, Shape* s) {
  const double n = static_cast<double>(bl.n);
  s->area = n;
  s->cx = bl.sx / n;
  s->cy = bl.sy / n;
  const double mu20 = bl.sxx / n - s->cx * s->cx + 1.0 / 12.0;
  const double mu02 = bl.syy / n - s->cy * s->cy + 1.0 / 12.0;
  const double mu11 = bl.sxy / n - s->cx * s->cy;
  const double common = std::sqrt(std::max(0.0, 0.25 * (mu20 - mu02) * (mu20 - mu02) + mu11 * mu11));
  const double l1 = 0.5 * (mu20 + mu02) + common, l2 = 0.5 * (mu20 + mu02) - common;
  if (!(l2 > 0.0)) return false;
  s->a = 2.0 * std::sqrt(l1);
  s->b = 2.0 * std::sqrt(l2);
  s->angle = 0.5 * std::atan2(2.0 * mu11, mu20 - mu02);
  s->mu20 = mu20;
  s->mu02 = mu02;
  s->mu11 = mu11;
  s->fill = n / (kPi * s->a * s->b);
  return true;
}

// Convexity of a digital region from its runs (raster order): its pixel count over the
// number of pixel centres inside the convex hull of its pixel centres (Pick's theorem:
// area + boundary lattice points / 2 + 1). A digitised convex shape scores exactly 1 at
// every size, where area over the hull of the pixel squares would give small dots
// (r/(r+0.4))^2 and reject them.
double convexity(const std::vector<Run>& runs, const int* members, int count, double n, int ymin, int ymax,
                 std::vector<int>* xl, std::vector<int>* xr, std::vector<std::array<std::int64_t, 2>>* pts,
                 std::vector<std::array<std::int64_t, 2>>* hull) {
  const int h = ymax - ymin + 1;
  xl->assign(h, INT_MAX);
  xr->assign(h, INT_MIN);
  for (int i = 0; i < count; ++i) {
    const Run& r = runs[members[i]];
    (*xl)[r.y - ymin] = std::min((*xl)[r.y - ymin], r.x0);
    (*xr)[r.y - ymin] = std::max((*xr)[r.y - ymin], r.x1 - 1);
  }
  // Extreme pixel centres of every row, as (y, x), in (y, x) order.
  pts->clear();
  for (int k = 0; k < h; ++k) {
    pts->push_back({ymin + k, (*xl)[k]});
    if ((*xr)[k] != (*xl)[k]) pts->push_back({ymin + k, (*xr)[k]});
  }
  // Andrew's monotone chain.
  auto cross = [](const std::array<std::int64_t, 2>& o, const std::array<std::int64_t, 2>& a,
                  const std::array<std::int64_t, 2>& b) {
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
  };
  const int m = static_cast<int>(pts->size());
  hull->assign(2 * m + 1, {0, 0});
  int k = 0;
  for (int i = 0; i < m; ++i) {
    while (k >= 2 && cross((*hull)[k - 2], (*hull)[k - 1], (*pts)[i]) <= 0) --k;
    (*hull)[k++] = (*pts)[i];
  }
  for (int i = m - 2, t = k + 1; i >= 0; --i) {
    while (k >= t && cross((*hull)[k - 2], (*hull)[k - 1], (*pts)[i]) <= 0) --k;
    (*hull)[k++] = (*pts)[i];
  }
  // The hull is closed: hull[k-1] == hull[0] (for m >= 2).
  std::int64_t twice = 0, boundary = 0;
  for (int i = 0; i + 1 < k; ++i) {
    twice += (*hull)[i][0] * (*hull)[i + 1][1] - (*hull)[i + 1][0] * (*hull)[i][1];
    boundary += std::gcd(std::abs((*hull)[i + 1][0] - (*hull)[i][0]), std::abs((*hull)[i + 1][1] - (*hull)[i][1]));
  }
  // Lattice points in the closed hull: interior (Pick) + boundary = A + B/2 + 1.
  const double convex_pixels = 0.5 * (std::abs(static_cast<double>(twice)) + static_cast<double>(boundary)) + 1.0;
  return std::min(1.0, n / convex_pixels);
}

// 1 - IoU of a region and its moment ellipse, in pixel centres: 0 for a digitised ellipse up
// to pixelation (about 1/r), large for half-moons, lenses and other shapes whose moment
// ellipse fits their area but not their outline.
double ellipse_mismatch(const std::vector<Run>& runs, const int* members, int count, const Shape& s) {
  // The moment ellipse: (p - c)^T (4 M)^-1 (p - c) <= 1 with M the moment matrix.
  const double det = s.mu20 * s.mu02 - s.mu11 * s.mu11;
  if (!(det > 0.0)) return 1.0;
  const double qa = s.mu02 / (4.0 * det), qb = -s.mu11 / (4.0 * det), qc = s.mu20 / (4.0 * det);
  // Pixel-centre interval of the ellipse on row y (empty: lo > hi).
  auto chord = [&](int y, int* lo, int* hi) {
    const double dy = y - s.cy;
    const double disc = qb * qb * dy * dy - qa * (qc * dy * dy - 1.0);
    if (disc < 0.0) {
      *lo = 1;
      *hi = 0;
      return;
    }
    const double root = std::sqrt(disc);
    *lo = static_cast<int>(std::ceil(s.cx + (-qb * dy - root) / qa));
    *hi = static_cast<int>(std::floor(s.cx + (-qb * dy + root) / qa));
  };
  const double half_height = 2.0 * std::sqrt(s.mu02);
  std::int64_t ellipse = 0, both = 0;
  for (int y = static_cast<int>(std::ceil(s.cy - half_height)); y <= static_cast<int>(std::floor(s.cy + half_height));
       ++y) {
    int lo, hi;
    chord(y, &lo, &hi);
    if (hi >= lo) ellipse += hi - lo + 1;
  }
  for (int i = 0; i < count; ++i) {
    const Run& r = runs[members[i]];
    int lo, hi;
    chord(r.y, &lo, &hi);
    const int a = std::max(lo, r.x0), b = std::min(hi, r.x1 - 1);
    if (b >= a) both += b - a + 1;
  }
  const double uni = s.area + static_cast<double>(ellipse) - static_cast<double>(both);
  return uni > 0.0 ? 1.0 - static_cast<double>(both) / uni : 1.0;
}

using grid_detail::DotSearch;
using Band = grid_detail::RadiusBand;

struct Filter {
  const DotCandidateOptions& options;
  // Scratch.
  std::vector<int> wanted, group_begin, members, xl, xr;
  std::vector<std::array<std::int64_t, 2>> pts, hull;

  explicit Filter(const DotCandidateOptions& o) : options(o) {}

  bool cheap_reject(const Blob& b, const Band& band, int w, int h) const {
    const double n = static_cast<double>(b.n);
    if (n < kPi * band.min_r * band.min_r * options.min_fill) return true;
    if (n > kPi * band.max_r * band.max_r * options.max_fill) return true;
    const double max_extent = 2.0 * band.max_r * std::sqrt(options.max_axis_ratio) + 2.0;
    if (b.xmax - b.xmin + 1 > max_extent || b.ymax - b.ymin + 1 > max_extent) return true;
    if (b.xmin <= 0 || b.ymin <= 0 || b.xmax >= w - 1 || b.ymax >= h - 1) return true;  // cut by the border
    return false;
  }

  bool shape_ok(const Shape& s, const Band& band) const {
    if (s.a > options.max_axis_ratio * s.b) return false;
    if (s.fill < options.min_fill || s.fill > options.max_fill) return false;
    const double r = s.radius();
    return r >= band.min_r && r <= band.max_r;
  }

  // Dot-like regions of `comps` (built on a w x h mask) within `band`.
  std::vector<Shape> dots(const Components& comps, const Band& band, int w, int h) {
    std::vector<Shape> shapes;
    wanted.assign(comps.blobs.size(), -1);
    int groups = 0;
    for (std::size_t i = 0; i < comps.blobs.size(); ++i) {
      const Blob& b = comps.blobs[i];
      if (cheap_reject(b, band, w, h)) continue;
      Shape s;
      if (!moment_ellipse(b, &s) || !shape_ok(s, band)) continue;
      wanted[i] = groups++;
      shapes.push_back(s);
    }
    if (groups == 0) return shapes;
    comps.group(wanted, groups, &group_begin, &members);
    std::vector<Shape> out;
    for (std::size_t i = 0; i < comps.blobs.size(); ++i) {
      if (wanted[i] < 0) continue;
      const int g = wanted[i];
      const Blob& b = comps.blobs[i];
      Shape s = shapes[g];
      s.convexity = convexity(comps.runs, members.data() + group_begin[g], group_begin[g + 1] - group_begin[g],
                              s.area, b.ymin, b.ymax, &xl, &xr, &pts, &hull);
      if (s.convexity < options.min_convexity) continue;
      s.mismatch = ellipse_mismatch(comps.runs, members.data() + group_begin[g], group_begin[g + 1] - group_begin[g], s);
      if (s.mismatch > options.max_ellipse_mismatch + 0.6 / s.radius()) continue;
      out.push_back(s);
    }
    return out;
  }
};

cv::Mat to_u8(const GrayImage& image) {
  const int w = image.width, h = image.height;
  cv::Mat m(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y) {
    uchar* __restrict row = m.ptr<uchar>(y);
    const float* __restrict src = image.pixels.data() + static_cast<std::size_t>(y) * w;
    for (int x = 0; x < w; ++x) {
      // On the float's bits, so that it vectorises (float comparisons may trap, which
      // keeps the compiler from it): negatives, NaN and infinities read as 0, values of
      // 255 and more as 255.
      std::int32_t bits;
      std::memcpy(&bits, &src[x], sizeof bits);
      const std::int32_t in_range = (bits > 0) & (bits < 0x437f0000);          // 0 < v < 255
      const std::int32_t high = (bits >= 0x437f0000) & (bits < 0x7f800000);   // 255 <= v < inf
      const std::int32_t safe_bits = bits & -in_range;
      float v;
      std::memcpy(&v, &safe_bits, sizeof v);
      const std::int32_t rounded = static_cast<std::int32_t>(v + 0.5f);
      row[x] = static_cast<uchar>(rounded | (-high & 255));
    }
  }
  return m;
}

struct Candidate {
  Shape s;
  Polarity polarity = Polarity::dark;
  double score = 0.0;  // shape badness: 0 for a perfect digital ellipse
};

double badness(const Shape& s) { return std::abs(1.0 - s.fill) + (1.0 - s.convexity); }

// Mask of pixels that differ from the local mean by more than `contrast`.
void threshold(const cv::Mat& img, const cv::Mat& mean, Polarity polarity, double contrast, cv::Mat* diff,
               cv::Mat* mask) {
  if (polarity == Polarity::dark) cv::subtract(mean, img, *diff);
  else cv::subtract(img, mean, *diff);
  cv::threshold(*diff, *mask, contrast, 255, cv::THRESH_BINARY);
}

// The pixels lo..hi (empty: lo > hi) of x0 <= x < x1 on one row where q(x) < T (or
// q(x) <= T with `or_equal`), q convex in x with its minimum at xv: q = qa (x - xv)^2 + m,
// (x - xv)^2 = (T - m) / qa at the ends, T - m = (disc + qa T) / qa. The ends come from
// these roots and are then confirmed on q itself, so that the interval holds exactly the
// pixels a per-pixel test would pass.
template <typename Q>
void convex_row_interval(const Q& q, double T, bool or_equal, double xv, double disc, double qa, int x0, int x1,
                         int* lo, int* hi) {
  auto in = [&](int x) { return or_equal ? q(x) <= T : q(x) < T; };
  const int last = x1 - 1;
  const int f = static_cast<int>(std::clamp(std::floor(xv), static_cast<double>(x0), static_cast<double>(last)));
  const int c = std::min(f + 1, last);
  const int xm = q(c) < q(f) ? c : f;  // the row's smallest q
  if (!in(xm)) {
    *lo = 1;
    *hi = 0;
    return;
  }
  const double r2 = (disc + qa * T) / (qa * qa);
  const double half = r2 > 0.0 ? std::sqrt(r2) : 0.0;
  int l = static_cast<int>(std::clamp(std::ceil(xv - half), static_cast<double>(x0), static_cast<double>(xm)));
  while (l > x0 && in(l - 1)) --l;
  while (l < xm && !in(l)) ++l;
  int h = static_cast<int>(std::clamp(std::floor(xv + half), static_cast<double>(xm), static_cast<double>(last)));
  while (h < last && in(h + 1)) ++h;
  while (h > xm && !in(h)) --h;
  *lo = l;
  *hi = h;
}

// A region found on any level, measured again at full resolution with a threshold halfway
// between the dot's grey (median inside 0.8 x its ellipse) and the background's (the bright
// quartile for dark dots, outside 1.25 x the ellipse, so that close neighbours do not pull
// it): the local-mean threshold sits near the background for isolated dots and makes them
// look up to a blur width too large; the halfway threshold finds their edge. False when the
// dot does not survive it (then the first measure stands).
bool refine(const cv::Mat& full, Polarity polarity, double contrast, const Shape& first, const Band& band,
            Filter* filter, Components* comps, cv::Mat* mask, Shape* out) {
  const double reach = 1.6 * first.a + 3.0;
  const int x0 = std::max(0, static_cast<int>(std::floor(first.cx - reach)));
  const int y0 = std::max(0, static_cast<int>(std::floor(first.cy - reach)));
  const int x1 = std::min(full.cols, static_cast<int>(std::ceil(first.cx + reach)) + 1);
  const int y1 = std::min(full.rows, static_cast<int>(std::ceil(first.cy + reach)) + 1);
  if (x1 - x0 < 5 || y1 - y0 < 5) return false;
  // The ellipse as q(dx, dy) = qa dx^2 + 2 qb dx dy + qc dy^2 = 1.
  const double ca = std::cos(first.angle), sa = std::sin(first.angle);
  const double ia = 1.0 / (first.a * first.a), ib = 1.0 / (first.b * first.b);
  const double qa = ca * ca * ia + sa * sa * ib, qb = ca * sa * (ia - ib), qc = sa * sa * ia + ca * ca * ib;
  int inside[256] = {0}, outside[256] = {0};
  int n_in = 0, n_out = 0;
  // Per row, the pixels with q < 0.64 and those with q <= 1.5625 are intervals about the
  // ellipse's vertical tangent point (q is convex in x): histogram them span by span.
  const double disc_a = qb * qb - qa * qc;  // the roots' discriminant is dy^2 disc_a + qa T
  for (int y = y0; y < y1; ++y) {
    const uchar* src = full.ptr<uchar>(y);
    const double dy = y - first.cy;
    auto q = [&](int x) {
      const double dx = x - first.cx;
      return (qa * dx + 2.0 * qb * dy) * dx + qc * dy * dy;
    };
    const double xv = first.cx - qb * dy / qa;
    int lo, hi;
    convex_row_interval(q, 0.64, false, xv, disc_a * dy * dy, qa, x0, x1, &lo, &hi);
    for (int x = lo; x <= hi; ++x) ++inside[src[x]];
    n_in += std::max(0, hi - lo + 1);
    convex_row_interval(q, 1.5625, true, xv, disc_a * dy * dy, qa, x0, x1, &lo, &hi);
    if (lo > hi) lo = x1, hi = x1 - 1;  // the whole row is outside
    for (int x = x0; x < lo; ++x) ++outside[src[x]];
    for (int x = hi + 1; x < x1; ++x) ++outside[src[x]];
    n_out += (lo - x0) + (x1 - 1 - hi);
  }
  if (n_in < 3 || n_out < 8) return false;
  auto quantile = [](const int* h, int n, double f) {
    const int target = static_cast<int>(f * (n - 1));
    int acc = 0;
    for (int g = 0; g < 256; ++g)
      if ((acc += h[g]) > target) return g;
    return 255;
  };
  const int dot = quantile(inside, n_in, 0.5);
  const int back = quantile(outside, n_out, polarity == Polarity::dark ? 0.75 : 0.25);
  if ((polarity == Polarity::dark ? back - dot : dot - back) < contrast) return false;
  // Threshold t = (dot + back) / 2: for integer grey v, v < t is v < ceil(t) and v > t is
  // v > floor(t) (integer comparisons, which vectorise).
  const int dark_below = (dot + back + 1) / 2, light_above = (dot + back) / 2;
  mask->create(y1 - y0, x1 - x0, CV_8UC1);
  for (int y = y0; y < y1; ++y) {
    const uchar* src = full.ptr<uchar>(y) + x0;
    uchar* dst = mask->ptr<uchar>(y - y0);
    const int w = x1 - x0;
    if (polarity == Polarity::dark)
      for (int x = 0; x < w; ++x) dst[x] = src[x] < dark_below ? 255 : 0;
    else
      for (int x = 0; x < w; ++x) dst[x] = src[x] > light_above ? 255 : 0;
  }
  comps->build(*mask);
  // The region nearest the first centre that passes the shape tests.
  std::vector<Shape> found = filter->dots(*comps, band, mask->cols, mask->rows);
  bool ok = false;
  double best = 0.0;
  for (Shape& f : found) {
    f.cx += x0;
    f.cy += y0;
    const double d = std::hypot(f.cx - first.cx, f.cy - first.cy);
    if (d > 0.3 * first.radius() + 1.0) continue;
    if (!ok || d < best) {
      ok = true;
      best = d;
      *out = f;
    }
  }
  return ok;
}

// First measures of the dot-like regions of one polarity on every pyramid level, in image
// pixels, finest level first.
std::vector<Candidate> level_candidates(const std::vector<cv::Mat>& pyramid, const std::vector<cv::Mat>& means,
                                        const std::vector<Band>& bands, Polarity polarity,
                                        const DotCandidateOptions& options) {
  std::vector<Candidate> out;
  Filter filter(options);
  Components comps;
  cv::Mat diff, mask;
  for (std::size_t l = 0; l < pyramid.size(); ++l) {
    if (means[l].empty()) continue;
    threshold(pyramid[l], means[l], polarity, options.min_contrast, &diff, &mask);
    comps.build(mask);
    const double s = static_cast<double>(1 << l);
    for (const Shape& sh : filter.dots(comps, bands[l], mask.cols, mask.rows)) {
      Candidate c;
      c.polarity = polarity;
      c.s = sh;
      c.s.cx = s * sh.cx + 0.5 * (s - 1);  // level pixel i covers image pixels s*i .. s*i+s-1
      c.s.cy = s * sh.cy + 0.5 * (s - 1);
      c.s.a *= s;
      c.s.b *= s;
      c.s.area *= s * s;
      c.s.mu20 *= s * s;
      c.s.mu02 *= s * s;
      c.s.mu11 *= s * s;
      c.score = badness(c.s);
      out.push_back(c);
    }
  }
  return out;
}

// Each candidate measured again at full resolution (refine), then the radius limits on the
// final measure, with 10% for the spread between measures.
std::vector<Candidate> remeasure(const cv::Mat& full, std::vector<Candidate> c, const DotCandidateOptions& options,
                                 double max_radius) {
  Filter filter(options);
  Components comps;
  cv::Mat mask;
  std::vector<Candidate> out;
  // Work cap: windows of a few times the image area in all (elongated regions have large
  // windows for their area); past it, first measures stand.
  double budget = 8.0 * full.total() + 1e6;
  for (Candidate& k : c) {
    const double r = k.s.radius();
    const Band band{std::max(1.0, 0.6 * r), std::min(1.1 * max_radius, 1.6 * r)};
    const double window = (3.2 * k.s.a + 7.0) * (3.2 * k.s.a + 7.0);
    Shape better;
    if (budget > window && refine(full, k.polarity, options.min_contrast, k.s, band, &filter, &comps, &mask, &better))
      k.s = better;
    budget -= window;
    const double rf = k.s.radius();
    if (rf < 0.9 * options.min_radius_px || rf > 1.1 * max_radius) continue;
    out.push_back(k);
  }
  return out;
}

// Same dot found twice: close centres and similar sizes.
bool duplicates(const Shape& p, const Shape& q) {
  const double rp = p.radius(), rq = q.radius();
  if (std::max(rp, rq) > 2.5 * std::min(rp, rq)) return false;
  return std::hypot(p.cx - q.cx, p.cy - q.cy) < std::max(rp, rq);
}

// Indices of `c` sorted by x.
std::vector<int> by_x(const std::vector<Candidate>& c) {
  std::vector<int> idx(c.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](int a, int b) {
    if (c[a].s.cx != c[b].s.cx) return c[a].s.cx < c[b].s.cx;
    if (c[a].s.cy != c[b].s.cy) return c[a].s.cy < c[b].s.cy;
    return a < b;
  });
  return idx;
}

// Calls f(j) for candidates j (other than i) with |x_j - x_i| <= reach; stops when f
// returns false or the work budget is spent.
template <typename F>
void for_near(const std::vector<Candidate>& c, const std::vector<int>& order, const std::vector<int>& rank, int i,
              double reach, std::int64_t* budget, F&& f) {
  const double x = c[i].s.cx;
  for (int k = rank[i] - 1; k >= 0 && x - c[order[k]].s.cx <= reach; --k) {
    if (--*budget < 0 || !f(order[k])) return;
  }
  for (int k = rank[i] + 1; k < static_cast<int>(order.size()) && c[order[k]].s.cx - x <= reach; ++k) {
    if (--*budget < 0 || !f(order[k])) return;
  }
}

std::vector<int> rank_of(const std::vector<int>& order) {
  std::vector<int> rank(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) rank[order[k]] = static_cast<int>(k);
  return rank;
}

// Keeps one candidate (the best-shaped; ties: the finest level) per dot.
std::vector<Candidate> drop_duplicates(const std::vector<Candidate>& c) {
  const std::vector<int> order = by_x(c);
  const std::vector<int> rank = rank_of(order);
  std::vector<int> by_score(c.size());
  std::iota(by_score.begin(), by_score.end(), 0);
  std::stable_sort(by_score.begin(), by_score.end(), [&](int a, int b) { return c[a].score < c[b].score; });
  std::vector<char> state(c.size(), 0);  // 0 open, 1 kept, 2 removed
  std::int64_t budget = kMaxPairChecks;
  for (int i : by_score) {
    if (state[i] == 2) continue;
    state[i] = 1;
    for_near(c, order, rank, i, 2.5 * c[i].s.radius(), &budget, [&](int j) {
      if (state[j] == 0 && duplicates(c[i].s, c[j].s)) state[j] = 2;
      return true;
    });
  }
  std::vector<Candidate> kept;
  for (std::size_t i = 0; i < c.size(); ++i)
    if (state[i] == 1) kept.push_back(c[i]);
  return kept;
}

// Drops clusters: a region whose ellipse holds three or more candidates under half its radius
// that cover at least 15% of it (a dense grid seen whole at a coarse level). A few specks
// of texture inside a big dot do not make it a cluster.
std::vector<Candidate> drop_clusters(const std::vector<Candidate>& kept) {
  std::int64_t budget = kMaxPairChecks;
  const std::vector<int> korder = by_x(kept);
  const std::vector<int> krank = rank_of(korder);
  std::vector<char> cluster(kept.size(), 0);
  for (std::size_t i = 0; i < kept.size(); ++i) {
    const Shape& big = kept[i].s;
    const double ca = std::cos(big.angle), sa = std::sin(big.angle);
    int inside = 0;
    double covered = 0.0;
    auto is_cluster = [&] { return inside >= 3 && covered >= 0.15 * big.area; };
    for_near(kept, korder, krank, static_cast<int>(i), big.a, &budget, [&](int j) {
      const Shape& small = kept[j].s;
      if (small.radius() >= 0.5 * big.radius()) return true;
      const double dx = small.cx - big.cx, dy = small.cy - big.cy;
      const double u = (ca * dx + sa * dy) / big.a, v = (-sa * dx + ca * dy) / big.b;
      if (u * u + v * v < 1.0) ++inside, covered += small.area;
      return !is_cluster();
    });
    cluster[i] = is_cluster();
  }
  std::vector<Candidate> out;
  for (std::size_t i = 0; i < kept.size(); ++i)
    if (!cluster[i]) out.push_back(kept[i]);
  return out;
}

// How grid-like a polarity's candidates are. A candidate is a lattice node when it lies
// halfway between two neighbours of similar size (within a factor 1.6, closer than 8 radii)
// in two different directions (rows and columns: every inner dot of a grid, under any
// perspective); a node is linked to the neighbours of its pairs. The score is the size of the
// largest linked set: the whole grid, where scattered clutter, however much of it there is,
// rarely makes even one node by chance.
int grid_score(const std::vector<Candidate>& c) {
  const std::vector<int> order = by_x(c);
  const std::vector<int> rank = rank_of(order);
  std::int64_t budget = kMaxPairChecks;
  std::vector<int> parent(c.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  auto unite = [&](int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  };
  std::vector<int> near;
  std::vector<std::array<int, 2>> pairs;
  const double min_sin = std::sin(20.0 * kPi / 180.0);
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Shape& p = c[i].s;
    const double r = p.radius();
    near.clear();
    for_near(c, order, rank, static_cast<int>(i), 8.0 * 1.6 * r, &budget, [&](int j) {
      const double rj = c[j].s.radius();
      if (std::max(r, rj) > 1.6 * std::min(r, rj)) return true;
      const double d = std::hypot(c[j].s.cx - p.cx, c[j].s.cy - p.cy);
      if (d < 8.0 * std::max(r, rj) && d > r + rj) near.push_back(j);
      return near.size() < 24;
    });
    pairs.clear();
    for (std::size_t u = 0; u < near.size(); ++u) {
      const Shape& a = c[near[u]].s;
      for (std::size_t v = u + 1; v < near.size(); ++v) {
        const Shape& b = c[near[v]].s;
        const double mx = 0.5 * (a.cx + b.cx) - p.cx, my = 0.5 * (a.cy + b.cy) - p.cy;
        if (std::hypot(mx, my) < 0.1 * std::hypot(a.cx - b.cx, a.cy - b.cy)) pairs.push_back({near[u], near[v]});
      }
    }
    bool node = false;
    for (std::size_t u = 0; u < pairs.size() && !node; ++u) {
      const double ux = c[pairs[u][1]].s.cx - c[pairs[u][0]].s.cx, uy = c[pairs[u][1]].s.cy - c[pairs[u][0]].s.cy;
      for (std::size_t v = u + 1; v < pairs.size() && !node; ++v) {
        const double vx = c[pairs[v][1]].s.cx - c[pairs[v][0]].s.cx, vy = c[pairs[v][1]].s.cy - c[pairs[v][0]].s.cy;
        node = std::abs(ux * vy - uy * vx) > min_sin * std::hypot(ux, uy) * std::hypot(vx, vy);
      }
    }
    if (!node) continue;
    for (const auto& pr : pairs) {
      unite(static_cast<int>(i), pr[0]);
      unite(static_cast<int>(i), pr[1]);
    }
  }
  std::vector<int> size(c.size(), 0);
  int best = 0;
  for (std::size_t i = 0; i < c.size(); ++i) best = std::max(best, ++size[find(static_cast<int>(i))]);
  return best > 1 ? best : 0;
}

// The candidates of one polarity, in the order they were found.
std::vector<Candidate> polarity_candidates(const DotSearch& search, Polarity polarity) {
  return drop_clusters(remeasure(search.pyramid[0],
                                 drop_duplicates(level_candidates(search.pyramid, search.means, search.bands, polarity,
                                                                  search.options)),
                                 search.options, search.max_radius_px));
}

DotCandidateResult to_result(std::vector<Candidate> chosen) {
  std::sort(chosen.begin(), chosen.end(), [](const Candidate& a, const Candidate& b) {
    if (a.s.cy != b.s.cy) return a.s.cy < b.s.cy;
    if (a.s.cx != b.s.cx) return a.s.cx < b.s.cx;
    return a.s.radius() < b.s.radius();
  });
  DotCandidateResult result;
  result.dots.reserve(chosen.size());
  for (const Candidate& c : chosen) {
    DotCandidate d;
    d.hint.center_px = {c.s.cx, c.s.cy};
    d.hint.radius_px = c.s.radius();
    d.hint.polarity = c.polarity;
    d.ellipse = {d.hint.center_px, c.s.a, c.s.b, c.s.angle};
    d.area_px = c.s.area;
    result.dots.push_back(d);
  }
  return result;
}

}  // namespace

namespace grid_detail {

DotSearch prepare_dot_search(const GrayImage& image, const DotCandidateOptions& options) {
  DotSearch search;
  search.options = options;
  std::string why;
  if (!options.IsValid(&why)) {
    search.message = why;
    return search;
  }
  if (image.empty() || image.pixels.size() != static_cast<std::size_t>(image.width) * image.height) {
    search.message = "empty image";
    return search;
  }
  const double max_radius =
      options.max_radius_px > 0.0 ? options.max_radius_px : 0.25 * std::min(image.width, image.height);
  if (max_radius < options.min_radius_px) {
    search.message = "image too small for the minimum dot radius";
    return search;
  }
  search.max_radius_px = max_radius;
  // Pyramid levels up to the one whose band reaches max_radius; levels whose band misses
  // [min_radius, max_radius] only lead to the next one (empty mean).
  std::vector<cv::Mat>& pyramid = search.pyramid;
  pyramid.push_back(to_u8(image));
  for (int l = 0;; ++l) {
    const double s = std::ldexp(1.0, l);
    const Band band{std::max(l == 0 ? 0.0 : kBandLow, options.min_radius_px / s),
                    std::min(kBandHigh, 1.15 * max_radius / s)};  // first measures run large
    const cv::Mat& img = pyramid[l];
    search.bands.push_back(band);
    search.means.emplace_back();
    if (band.min_r <= band.max_r) {
      const int window = std::min(kWindow, 2 * std::max(img.rows, img.cols) + 1);
      cv::blur(img, search.means.back(), cv::Size(window, window), cv::Point(-1, -1), cv::BORDER_REPLICATE);
    }
    if (kBandLow * 2.0 * s > max_radius) break;
    if (img.cols / 2 < 2 * kBandLow + 3 || img.rows / 2 < 2 * kBandLow + 3) break;
    cv::Mat next;
    cv::resize(img(cv::Rect(0, 0, img.cols & ~1, img.rows & ~1)), next, cv::Size(img.cols / 2, img.rows / 2), 0, 0,
               cv::INTER_AREA);
    pyramid.push_back(next);
  }
  return search;
}

DotCandidateResult search_dots(const DotSearch& search, Polarity polarity) {
  if (!search.message.empty()) {
    DotCandidateResult result;
    result.message = search.message;
    return result;
  }
  return to_result(polarity_candidates(search, polarity));
}

}  // namespace grid_detail

DotCandidateResult find_dot_candidates(const GrayImage& image, const DotCandidateOptions& options) {
  const DotSearch search = grid_detail::prepare_dot_search(image, options);
  if (options.polarity != Polarity::automatic || !search.message.empty())
    return grid_detail::search_dots(search, options.polarity);
  std::vector<Candidate> dark = polarity_candidates(search, Polarity::dark);
  std::vector<Candidate> light = polarity_candidates(search, Polarity::light);
  const int sd = grid_score(dark), sl = grid_score(light);
  // No lattice either way (a single dot, a grid of one or two rows): more candidates win.
  return to_result((sl > sd || (sl == sd && light.size() > dark.size())) ? std::move(light) : std::move(dark));
}

}  // namespace circlecal
