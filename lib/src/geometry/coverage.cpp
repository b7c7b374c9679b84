// Exact pixel-coverage geometry: analytic disk/rectangle areas and the signed-area polygon
// rasteriser. disk_convex_polygon_area and ellipse_pixel_coverage live in ellipse_coverage.cpp.
#include "geometry/coverage.hpp"

#include <algorithm>
#include <cmath>

namespace circlecal::coverage {

namespace {

// sqrt(r^2 - u^2) for |u| <= r, written as sqrt((r-u)(r+u)) to keep precision near |u| = r.
double half_chord(double r, double u) {
  const double p = (r - u) * (r + u);
  return p > 0.0 ? std::sqrt(p) : 0.0;
}

// Integral of sqrt(r^2 - u^2) over [a, b], -r <= a <= b <= r. The antiderivative is
// (u s + r^2 asin(u/r)) / 2; the asin difference is taken as one atan2 of the angle
// difference, which avoids the cancellation of two large asin values.
double chord_integral(double r, double a, double b) {
  if (!(b > a)) return 0.0;
  const double sa = half_chord(r, a);
  const double sb = half_chord(r, b);
  // theta(u) = atan2(u, s(u)); sin/cos of theta_b - theta_a, scaled by r^2.
  const double dtheta = std::atan2(b * sa - a * sb, sb * sa + a * b);
  return 0.5 * (b * sb - a * sa) + 0.5 * r * r * dtheta;
}

}  // namespace

double disk_rectangle_area(const Eigen::Vector2d& c, double r, double x0, double x1, double y0, double y1) {
  if (!(r > 0.0) || !(x1 > x0) || !(y1 > y0)) return 0.0;
  // Disk-centred coordinates.
  const double a = std::max(x0 - c.x(), -r);
  const double b = std::min(x1 - c.x(), r);
  if (!(b > a)) return 0.0;
  const double v0 = y0 - c.y();
  const double v1 = y1 - c.y();
  if (v0 >= r || v1 <= -r) return 0.0;

  // Breakpoints where the chord ends cross a horizontal edge: s(u) = |v| at u = +-sqrt(r^2 - v^2).
  double breaks[6];
  int nb = 0;
  breaks[nb++] = a;
  for (double v : {v0, v1}) {
    if (std::abs(v) < r) {
      const double u = half_chord(r, v);
      if (u > a && u < b) breaks[nb++] = u;
      if (-u > a && -u < b) breaks[nb++] = -u;
    }
  }
  breaks[nb++] = b;
  for (int i = 1; i < nb; ++i)  // insertion sort of at most 6 values
    for (int j = i; j > 0 && breaks[j - 1] > breaks[j]; --j) std::swap(breaks[j - 1], breaks[j]);

  double area = 0.0;
  for (int i = 0; i + 1 < nb; ++i) {
    const double ua = breaks[i];
    const double ub = breaks[i + 1];
    if (!(ub > ua)) continue;
    // Between breakpoints each clip picks one branch for the whole piece: decide at the middle.
    const double sm = half_chord(r, 0.5 * (ua + ub));
    const bool top_curve = sm <= v1;     // top = min(v1, s); ties (tangency) take the curve
    const bool bottom_curve = -sm >= v0; // bottom = max(v0, -s)
    const double top_m = top_curve ? sm : v1;
    const double bottom_m = bottom_curve ? -sm : v0;
    if (!(top_m > bottom_m)) continue;  // the clipped chord is empty on the whole piece
    const double width = ub - ua;
    const double s_int = (top_curve || bottom_curve) ? chord_integral(r, ua, ub) : 0.0;
    const double top = top_curve ? s_int : v1 * width;
    const double bottom = bottom_curve ? -s_int : v0 * width;
    area += top - bottom;
  }
  return std::max(area, 0.0);
}

double disk_pixel_coverage(const Eigen::Vector2d& c, double r, int x, int y) {
  const double a = disk_rectangle_area(c, r, x - 0.5, x + 0.5, y - 0.5, y + 0.5);
  return std::clamp(a, 0.0, 1.0);
}

double polygon_signed_area(const std::vector<Eigen::Vector2d>& polygon) {
  const std::size_t n = polygon.size();
  if (n < 3) return 0.0;
  // Shoelace formula relative to the first vertex (less cancellation far from the origin).
  const Eigen::Vector2d o = polygon[0];
  double twice = 0.0;
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const Eigen::Vector2d p = polygon[i] - o;
    const Eigen::Vector2d q = polygon[i + 1] - o;
    twice += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * twice;
}

Eigen::Vector2d polygon_centroid(const std::vector<Eigen::Vector2d>& polygon) {
  const std::size_t n = polygon.size();
  if (n == 0) return Eigen::Vector2d::Zero();
  const Eigen::Vector2d o = polygon[0];
  double twice = 0.0;
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const Eigen::Vector2d p = polygon[i] - o;
    const Eigen::Vector2d q = polygon[i + 1] - o;
    const double cr = p.x() * q.y() - q.x() * p.y();
    twice += cr;
    m += cr * (p + q);
  }
  if (twice == 0.0) {  // degenerate: mean of the vertices
    Eigen::Vector2d s = Eigen::Vector2d::Zero();
    for (const auto& p : polygon) s += p - o;
    return o + s / static_cast<double>(n);
  }
  return o + m / (3.0 * twice);
}

void accumulate_polygon_coverage(const std::vector<Eigen::Vector2d>& polygon, int x0, int y0, int w, int h,
                                 std::vector<double>* coverage) {
  const std::size_t n = polygon.size();
  if (n < 3 || w <= 0 || h <= 0 || coverage == nullptr) return;
  const double area = polygon_signed_area(polygon);
  if (area == 0.0 || !std::isfinite(area)) return;
  // Downward edges (dy > 0) add coverage to their right; that makes the interior positive
  // for polygons with a negative shoelace area. Flip the others.
  const double orient = area < 0.0 ? 1.0 : -1.0;

  // Window coordinates: cell (i, j) covers [i, i+1] x [j, j+1].
  const double ox = 0.5 - x0;
  const double oy = 0.5 - y0;
  double minx = polygon[0].x() + ox, maxx = minx, miny = polygon[0].y() + oy, maxy = miny;
  for (const auto& p : polygon) {
    minx = std::min(minx, p.x() + ox);
    maxx = std::max(maxx, p.x() + ox);
    miny = std::min(miny, p.y() + oy);
    maxy = std::max(maxy, p.y() + oy);
  }
  if (maxx <= 0.0 || minx >= w || maxy <= 0.0 || miny >= h) return;
  // Scratch block: columns [L, R), rows [T, B) of the window, plus one spill column.
  const int L = static_cast<int>(std::max(0.0, std::floor(minx)));
  const int R = static_cast<int>(std::min(static_cast<double>(w), std::floor(maxx) + 1.0));
  const int T = static_cast<int>(std::max(0.0, std::floor(miny)));
  const int B = static_cast<int>(std::min(static_cast<double>(h), std::floor(maxy) + 1.0));
  const int sw = R - L;
  const int sh = B - T;
  if (sw <= 0 || sh <= 0) return;
  const std::size_t stride = static_cast<std::size_t>(sw) + 1;
  thread_local std::vector<double> acc;
  acc.assign(stride * static_cast<std::size_t>(sh), 0.0);

  // One straight piece inside one pixel row: local x in [xa, xb] (block columns), signed dy.
  // Parts left of the block (only possible at the window's left edge) are clamped onto it,
  // which leaves the coverage inside the window unchanged; parts right of it are dropped.
  auto add_row_piece = [&](double* row, double xa, double xb, double dy) {
    if (xa > xb) std::swap(xa, xb);
    if (xb <= 0.0) {
      row[0] += dy;
      return;
    }
    if (xa >= sw) return;
    const double len = xb - xa;
    if (len < 1e-12 || std::floor(xa) == std::floor(xb)) {
      const double mid = 0.5 * (xa + xb);
      const int i = std::clamp(static_cast<int>(std::floor(mid)), 0, sw - 1);
      const double right = (i + 1) - mid;
      row[i] += dy * right;
      row[i + 1] += dy * (1.0 - right);
      return;
    }
    const double per_x = dy / len;
    double lo = xa;
    if (lo < 0.0) {
      row[0] += per_x * (0.0 - lo);
      lo = 0.0;
    }
    int i = static_cast<int>(std::floor(lo));
    while (lo < xb && i < sw) {
      const double hi = std::min(xb, static_cast<double>(i + 1));
      if (hi > lo) {
        const double d = per_x * (hi - lo);
        const double right = (i + 1) - 0.5 * (lo + hi);
        row[i] += d * right;
        row[i + 1] += d * (1.0 - right);
      }
      lo = hi;
      ++i;
    }
  };

  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Vector2d& p = polygon[k];
    const Eigen::Vector2d& q = polygon[k + 1 == n ? 0 : k + 1];
    double ax = p.x() + ox - L, ay = p.y() + oy - T;
    double bx = q.x() + ox - L, by = q.y() + oy - T;
    if (ay == by) continue;
    double dir = orient;
    if (ay > by) {
      std::swap(ax, bx);
      std::swap(ay, by);
      dir = -dir;
    }
    const double ys = std::max(ay, 0.0);
    const double ye = std::min(by, static_cast<double>(sh));
    if (!(ye > ys)) continue;
    const double slope = (bx - ax) / (by - ay);
    // x on the edge at height y, interpolated from the nearer end.
    auto x_at = [&](double y) { return (y - ay) <= (by - y) ? ax + (y - ay) * slope : bx - (by - y) * slope; };
    const int j0 = static_cast<int>(std::floor(ys));
    const int j1 = std::min(sh - 1, static_cast<int>(std::ceil(ye)) - 1);
    double ya = ys;
    double xa = ys == ay ? ax : x_at(ys);
    for (int j = j0; j <= j1; ++j) {
      const double yb = std::min(ye, static_cast<double>(j + 1));
      if (!(yb > ya)) continue;
      const double xb = yb == by ? bx : x_at(yb);
      add_row_piece(acc.data() + static_cast<std::size_t>(j) * stride, xa, xb, dir * (yb - ya));
      ya = yb;
      xa = xb;
    }
  }

  for (int j = 0; j < sh; ++j) {
    const double* row = acc.data() + static_cast<std::size_t>(j) * stride;
    double* out = coverage->data() + static_cast<std::size_t>(T + j) * w + L;
    double run = 0.0;
    for (int i = 0; i < sw; ++i) {
      run += row[i];
      out[i] += run;
    }
  }
}

}  // namespace circlecal::coverage
