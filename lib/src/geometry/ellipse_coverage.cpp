// Exact coverage of pixels by disks / ellipses through disk ∩ convex polygon areas.
//
// disk ∩ polygon = Σ over polygon edges (a, b) of the signed area of disk ∩ triangle(centre,
// a, b). Each edge is split at its intersections with the circle: the pieces inside the
// circle contribute their triangle (cross / 2), the pieces outside contribute the circular
// sector they subtend (r² Δφ / 2). The signed sum of the sector angles over all edges is
// exactly the set of circle arcs that lie inside the polygon (the winding number of a
// point of the circle is the signed count of the edges crossed by the outward ray through
// it), which is what the boundary-integral derivatives of the coverage need.
//
// Numerically, each sector is split into the triangle (centre, p̂, q̂) of the radially
// projected end points and the circular segment beyond the chord (x - sin x, by series for
// small angles). All triangles together are the fan of one closed chain, whose shoelace area
// does not depend on the fan's apex, so it is summed about a local origin near the polygon:
// the error stays ~1e-16 relative to the pixel instead of growing like r².
//
// The ellipse {p : |A^{-1}(p - c)| <= 1} is A times the unit disk shifted by c, so
// coverage(pixel) = |det A| * area(unit disk ∩ A^{-1}(pixel square - c)).
//
// Derivatives (used by the model-fitting locator, see detail::ellipse_coverage_unit_frame):
// with the outline p(φ) = c + A u(φ), u = (cos φ, sin φ), a change (δc, δA) changes the
// covered area by ∫_{arcs in pixel} cross(δc + δA u, A u') dφ, a trigonometric polynomial
// integrated in closed form over the arcs found above.

#include "geometry/coverage.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace circlecal::coverage {

namespace detail {

// Exact evaluation in the unit-disk frame: q = A^{-1}(pixel centre - c), M = A^{-1}.
// Returns the coverage fraction; when d_center / d_matrix are non-null also stores its
// derivatives with respect to the ellipse centre c and every entry A(i, j) of the (general)
// matrix A. Not declared in coverage.hpp (the model-fitting locator declares it locally).
double ellipse_coverage_unit_frame(const Eigen::Vector2d& q, const Eigen::Matrix2d& M, const Eigen::Matrix2d& A,
                                   Eigen::Vector2d* d_center, Eigen::Matrix2d* d_matrix);

}  // namespace detail

namespace {

using Eigen::Vector2d;

inline double cross2(const Vector2d& a, const Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// x - sin x without cancellation (twice the area of a unit circle's segment of angle x).
inline double x_minus_sin(double x) {
  const double x2 = x * x;
  if (x2 < 0.25) {
    // Taylor series through x^13; the first omitted term is < 1.2e-15 relative for |x| < 0.5.
    return x * x2 / 6.0 *
           (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0 * (1.0 - x2 / 110.0 * (1.0 - x2 / 156.0)))));
  }
  return x - std::sin(x);
}

// Unit-circle frame with a local origin o near the polygon. Points are carried both as
// absolute coordinates (for the predicates) and relative to o (for the areas), so that the
// area terms are small and accurate: the fan about the circle's centre would cancel terms
// of size |p| / r into a result of size 1 / r², losing ~log10(r²) digits.
struct Frame {
  Vector2d o;
  double oo1 = 0.0;  // |o|^2 - 1
};

// Sums over the pieces; `area2` is twice the signed area of disk ∩ polygon. The rest are
// the signed sums over the outside (sector) pieces that the derivatives need.
struct ArcSums {
  double area2 = 0.0;
  double phi = 0.0;  // Σ Δφ
  double ux = 0.0;   // Σ Δcos φ
  double uy = 0.0;   // Σ Δsin φ
  double s2 = 0.0;   // Σ Δ(sin² φ)
  double cs = 0.0;   // Σ Δ(sin φ cos φ)
};

// Radial projection onto the unit circle of the point p = o + e, relative to o.
inline Vector2d project_local(const Frame& f, const Vector2d& p, const Vector2d& e, Vector2d* unit) {
  const double n2m1 = f.oo1 + 2.0 * f.o.dot(e) + e.squaredNorm();  // |p|^2 - 1
  const double n = std::sqrt(n2m1 + 1.0);
  const double nm1 = n2m1 / (n + 1.0);  // |p| - 1
  *unit = p / n;
  return e - p * (nm1 / n);
}

// Piece p -> q outside the circle (or ending on it): its sector, written as the chord of the
// projected points (a chain edge, origin-free) plus the circular segment beyond the chord.
template <bool kArcs>
inline void add_sector(const Frame& f, const Vector2d& p, const Vector2d& ep, const Vector2d& q, const Vector2d& eq,
                       ArcSums* s) {
  Vector2d pu, qu;
  const Vector2d lp = project_local(f, p, ep, &pu);
  const Vector2d lq = project_local(f, q, eq, &qu);
  const Vector2d delta = lq - lp;  // qu - pu, accurately
  const double dphi = std::atan2(cross2(pu, delta), 1.0 - 0.5 * delta.squaredNorm());
  s->area2 += cross2(lp, lq) + x_minus_sin(dphi);
  if constexpr (kArcs) {
    s->phi += dphi;
    s->ux += delta.x();
    s->uy += delta.y();
    s->s2 += delta.y() * (qu.y() + pu.y());
    s->cs += delta.x() * qu.y() + pu.x() * delta.y();
  }
}

// Splits the edge a -> b (absolute a, b; local ea, eb) at the unit circle, in order: each
// piece outside it to outside(p, ep, q, eq), the piece inside to inside(la, lb) (local).
template <typename Outside, typename Inside>
inline void split_edge(const Frame& f, const Vector2d& a, const Vector2d& ea, const Vector2d& b, const Vector2d& eb,
                       const Outside& outside, const Inside& inside) {
  const Vector2d d = eb - ea;
  const double dd = d.squaredNorm();
  if (!(dd > 0.0)) return;
  // |a + t d|^2 = 1  <=>  dd t^2 + 2 (a.d) t + (|a|^2 - 1) = 0.
  const double ad = a.dot(d);
  const double aa1 = f.oo1 + 2.0 * f.o.dot(ea) + ea.squaredNorm();  // |a|^2 - 1
  const double disc = ad * ad / dd - aa1;
  if (!(disc > 0.0)) {
    outside(a, ea, b, eb);
    return;
  }
  const double t0 = -ad / dd;
  const double w = std::sqrt(disc / dd);
  const double t1 = t0 - w;
  const double t2 = t0 + w;
  if (t2 <= 0.0 || t1 >= 1.0) {
    outside(a, ea, b, eb);
    return;
  }
  Vector2d pa = a, la = ea;
  Vector2d pb = b, lb = eb;
  if (t1 > 0.0) {
    pa = a + t1 * d;
    la = ea + t1 * d;
    outside(a, ea, pa, la);
  }
  if (t2 < 1.0) {
    pb = a + t2 * d;
    lb = ea + t2 * d;
  }
  inside(la, lb);
  if (t2 < 1.0) outside(pb, lb, b, eb);
}

// Each outside piece as its own sector.
template <bool kArcs>
inline void add_edge(const Frame& f, const Vector2d& a, const Vector2d& ea, const Vector2d& b, const Vector2d& eb,
                     ArcSums* s) {
  split_edge(
      f, a, ea, b, eb,
      [&](const Vector2d& p, const Vector2d& ep, const Vector2d& q, const Vector2d& eq) {
        add_sector<kArcs>(f, p, ep, q, eq, s);
      },
      [&](const Vector2d& la, const Vector2d& lb) { s->area2 += cross2(la, lb); });
}

// The polygon's runs of consecutive outside pieces, each summed as one sector from the
// run's first point to its last (the sector areas and the arc sums of the pieces add up
// to exactly that). Valid while a run sweeps less than pi about the origin: for polygons
// small against the circle. A run may wrap from the last edge to the first.
struct SectorRuns {
  bool open = false;          // a run is open: from (s, es) to (e, ee) so far
  bool leading = true;        // no inside piece yet: the open run may continue at the end
  bool has_lead = false;      // the first run ended before the first inside piece, at (l, el)
  Vector2d s{0.0, 0.0}, es{0.0, 0.0}, e{0.0, 0.0}, ee{0.0, 0.0}, l{0.0, 0.0}, el{0.0, 0.0};
  void piece(const Vector2d& p, const Vector2d& ep, const Vector2d& q, const Vector2d& eq) {
    if (!open) {
      open = true;
      s = p;
      es = ep;
    }
    e = q;
    ee = eq;
  }
  // Before an inside piece: closes the open run (the leading one is kept for the end).
  template <bool kArcs>
  void inside(const Frame& f, ArcSums* sums) {
    if (open) {
      if (leading) {
        has_lead = true;
        l = e;
        el = ee;
      } else {
        add_sector<kArcs>(f, s, es, e, ee, sums);
      }
      open = false;
    }
    leading = false;
  }
  // After the last edge: the open run, continued by the leading one. Without an inside
  // piece no edge met the circle, and nothing is added.
  template <bool kArcs>
  void finish(const Frame& f, const Vector2d& first, const Vector2d& efirst, ArcSums* sums) {
    if (leading) return;
    if (open) {
      if (has_lead) add_sector<kArcs>(f, s, es, l, el, sums);
      else add_sector<kArcs>(f, s, es, e, ee, sums);
    } else if (has_lead) {
      add_sector<kArcs>(f, first, efirst, l, el, sums);
    }
  }
};

}  // namespace

double disk_convex_polygon_area(const Eigen::Vector2d& c, double r, const std::vector<Eigen::Vector2d>& polygon) {
  const std::size_t n = polygon.size();
  if (n < 3 || !(r > 0.0) || !std::isfinite(r) || !c.allFinite()) return 0.0;
  Vector2d mean = Vector2d::Zero();
  for (const Vector2d& v : polygon) mean += v;
  mean /= static_cast<double>(n);
  const double inv_r = 1.0 / r;
  Frame f;
  f.o = (mean - c) * inv_r;
  f.oo1 = f.o.squaredNorm() - 1.0;
  ArcSums s;
  for (std::size_t i = 0; i < n; ++i) {
    const Vector2d ea = (polygon[i] - mean) * inv_r;
    const Vector2d eb = (polygon[(i + 1) % n] - mean) * inv_r;
    add_edge<false>(f, f.o + ea, ea, f.o + eb, eb, &s);
  }
  const double area = 0.5 * std::abs(s.area2) * r * r;
  return std::isfinite(area) ? area : 0.0;
}

namespace {

// The sums of the mapped pixel (corners p, and relative to the frame's origin e) against
// the unit circle. A pixel small against the circle (bounding radius below 0.35: where it
// reaches the circle it lies beyond 0.3 of the centre, so a run of outside pieces sweeps
// well under pi) has each run of outside pieces summed as one sector; one that no edge
// meets lies outside the circle (the caller handles the pixel inside it) and sums to 0.
// Larger pixels go piece by piece.
template <bool kArcs>
void pixel_arc_sums(const Frame& f, const Vector2d (&p)[4], const Vector2d (&e)[4], ArcSums* s) {
  constexpr double kSmall = 0.35;
  const bool small = std::max((e[2] - e[0]).squaredNorm(), (e[3] - e[1]).squaredNorm()) < 4.0 * kSmall * kSmall;
  if (!small) {
    for (int i = 0; i < 4; ++i) add_edge<kArcs>(f, p[i], e[i], p[(i + 1) & 3], e[(i + 1) & 3], s);
    return;
  }
  SectorRuns runs;
  for (int i = 0; i < 4; ++i) {
    split_edge(
        f, p[i], e[i], p[(i + 1) & 3], e[(i + 1) & 3],
        [&](const Vector2d& a, const Vector2d& ea, const Vector2d& b, const Vector2d& eb) { runs.piece(a, ea, b, eb); },
        [&](const Vector2d& la, const Vector2d& lb) {
          runs.inside<kArcs>(f, s);
          s->area2 += cross2(la, lb);
        });
  }
  runs.finish<kArcs>(f, p[0], e[0], s);
}

}  // namespace

namespace detail {

double ellipse_coverage_unit_frame(const Eigen::Vector2d& q, const Eigen::Matrix2d& M, const Eigen::Matrix2d& A,
                                   Eigen::Vector2d* d_center, Eigen::Matrix2d* d_matrix) {
  const bool want_gradient = d_center != nullptr || d_matrix != nullptr;
  if (d_center) d_center->setZero();
  if (d_matrix) d_matrix->setZero();
  const Eigen::Vector2d hx = 0.5 * M.col(0);
  const Eigen::Vector2d hy = 0.5 * M.col(1);
  // Pixel corners in counter-clockwise order (positive shoelace area in (x, y)).
  const Eigen::Vector2d p[4] = {q - hx - hy, q + hx - hy, q + hx + hy, q - hx + hy};
  if (p[0].squaredNorm() <= 1.0 && p[1].squaredNorm() <= 1.0 && p[2].squaredNorm() <= 1.0 &&
      p[3].squaredNorm() <= 1.0) {
    return 1.0;
  }
  // Local origin: the mapped pixel centre q; corners relative to it are exactly ±hx ± hy.
  Frame f;
  f.o = q;
  f.oo1 = q.squaredNorm() - 1.0;
  const Vector2d e[4] = {-hx - hy, hx - hy, hx + hy, hy - hx};
  ArcSums s;
  if (want_gradient) {
    pixel_arc_sums<true>(f, p, e, &s);
  } else {
    pixel_arc_sums<false>(f, p, e, &s);
  }
  // The raw signed area has the sign of det M = sign of det A, so detA * raw = |detA| * area.
  const double value = std::clamp(0.5 * A.determinant() * s.area2, 0.0, 1.0);
  if (!want_gradient) return value;
  // Raw arc integrals carry the orientation of the mapped pixel. For det A < 0 both that and
  // the outline's orientation flip, so the same formula holds without a sign.
  const double Ssc = 0.5 * s.s2;
  const double Scc = 0.5 * s.phi + 0.5 * s.cs;
  const double Sss = 0.5 * s.phi - 0.5 * s.cs;
  if (d_center) {
    // d/dc: cross(δc, A Su).
    const Eigen::Vector2d w = A * Eigen::Vector2d(s.ux, s.uy);
    *d_center = Eigen::Vector2d(w.y(), -w.x());
  }
  if (d_matrix) {
    // d/dA(i, j): ∫ u^T B u' dφ with B = δA^T J A, J = [[0, 1], [-1, 0]].
    const double a11 = A(0, 0), a12 = A(0, 1), a21 = A(1, 0), a22 = A(1, 1);
    (*d_matrix)(0, 0) = -a21 * Ssc + a22 * Scc;
    (*d_matrix)(1, 1) = -a12 * Ssc + a11 * Sss;
    (*d_matrix)(0, 1) = a22 * Ssc - a21 * Sss;
    (*d_matrix)(1, 0) = a11 * Ssc - a12 * Scc;
  }
  return value;
}

}  // namespace detail

double ellipse_pixel_coverage(const Eigen::Vector2d& c, const Eigen::Matrix2d& A, int x, int y) {
  const double detA = A.determinant();
  if (!(std::abs(detA) > 0.0) || !std::isfinite(detA) || !c.allFinite()) return 0.0;
  const Eigen::Matrix2d M = A.inverse();
  const Eigen::Vector2d q = M * (Eigen::Vector2d(static_cast<double>(x), static_cast<double>(y)) - c);
  return detail::mapped_pixel_coverage(q, M, A, detail::mapped_pixel_radius(M));
}

namespace detail {

// The bounding circle's radius of a mapped pixel (a parallelogram centred at q).
double mapped_pixel_radius(const Eigen::Matrix2d& M) {
  return 0.5 * std::sqrt(std::max((M.col(0) + M.col(1)).squaredNorm(), (M.col(0) - M.col(1)).squaredNorm()));
}

double mapped_pixel_coverage(const Eigen::Vector2d& q, const Eigen::Matrix2d& M, const Eigen::Matrix2d& A, double rho) {
  const double qn = q.norm();
  if (qn - rho >= 1.0) return 0.0;
  if (qn + rho <= 1.0) return 1.0;
  return ellipse_coverage_unit_frame(q, M, A, nullptr, nullptr);
}

}  // namespace detail

}  // namespace circlecal::coverage
