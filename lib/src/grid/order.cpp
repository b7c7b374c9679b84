// Ordering candidate dots into a circle grid (grid_detect.hpp: order_grid).
//
// Method:
//  1. Usable candidates (finite centre, positive radius) go into a uniform bucket grid.
//  2. Seeds. Per candidate: u = the nearest candidate of similar radius (ratio at most
//     max_radius_ratio) at least one radius away; v = the nearest one at least 20 deg off u's
//     line, Gauss-reduced against u and turned so that cross(u, v) > 0 in image axes (board
//     and image keep their handedness: a board is seen from the front). Of the lattice sites
//     along the short directions (the two shortest of u, v, u+v, u-v and any other within
//     15% of the second: 4 sites on a square lattice, 6 on a triangular one) count those
//     that hold a candidate within tol (below); strength: first how many of the pairs +-u,
//     +-v are both there, then that count, then how close they are. Strongest seeds first; a
//     seed with a second candidate on its own site, or with fewer than 2 sites, is none.
//  3. Growth, breadth first, gives integer lattice coordinates in the seed's basis. From a
//     labelled site c, each site c+d along a short direction is predicted along the line
//     through c-d (and c-2d: a 1-D projective extrapolation, as perspective shrinks steps)
//     when labelled, else as p(c) + J d with J the affine map fitted to c's labelled
//     neighbours. When that finds nothing clear, a homography of the labelled sites within 2
//     steps of c predicts again. The nearest candidate of similar radius within tol =
//     max_prediction_error * local spacing (the shortest lattice vector of J) is taken when
//     unambiguous: a second candidate within tol blocks the site for good (a duplicate:
//     never a silent pick), and the second nearest must be at least twice as far. A
//     candidate predicted at a second site marks the component inconsistent.
//  4. Leave-one-out check: every site must lie within tol of where its labelled neighbours
//     put it (along a line, between two, completing a parallelogram, or by a homography of
//     its neighbourhood); others are dropped. This removes a seed off the lattice (a seed is
//     never predicted) and candidates taken on a poor prediction. A step with a candidate
//     half-way along it, shaped like the step's dots (moment ellipses alike up to scale),
//     means the labels skip a dot: inconsistent (one such may be clutter when the seed was
//     strong). A half-way candidate of another shape (a stripe of shadow between dots) is
//     clutter.
//  5. Components may overlap (a growth from a poor seed, e.g. clutter beside the grid, must
//     not take dots from the grid's own growth); a candidate in a component of 4 or more is
//     no longer a seed.
//  6. Matching. A component's labels are in its seed's basis, which need not be the grid's
//     axes (under strong foreshortening a diagonal can be the shortest lattice vector), so
//     every integer map A (det +1, entries within +-5) and t with A L + t == the pattern's
//     lattice point set exactly is enumerated. Two such maps differ by a symmetry of the
//     pattern's set; when that is not one of the lattice's rotations (90 or 60 deg steps;
//     only for the 2x2 zigzags hexagonal:2x2, asymmetric:2x2) the image cannot tell the two
//     orders apart: ambiguous. The pattern's lattice coordinates and rotations come from
//     grid_object_points() itself (order_internal.hpp).
//  7. Canonical choice among the orders related by the pattern's own rotational symmetry (a
//     symmetric grid: 180 deg, a square one also 90 deg; asymmetric and hexagonal grids with
//     an even number of rows: 180 deg; with an odd number: none): POINT 0 IS THE CANDIDATE
//     WITH THE SMALLEST IMAGE x + y (on a tie within 1e-9 px, the smaller y). So in every
//     view point 0 is the symmetric alternative nearest the image's top-left corner, and the
//     rest of the order follows from it by the grid's layout.
//  8. Partial grids (GridOrderOptions::allow_partial), when no component is complete: the
//     largest component is accepted with the dots it has when (a) it is consistent (no
//     conflicts, no duplicate sites), and every other self-consistent component of 4 or more
//     dots labels the dots it shares with it the same way and, when it shares none, fits the
//     pattern nowhere itself; (b) the placements of its labels in the pattern's lattice
//     (match_partial_lattice: A L + t inside the pattern, every row and every column of the
//     grid holding a found dot, which fixes t for a given A) all differ by a rotational
//     symmetry of the whole pattern, so that the image fixes every index up to that symmetry
//     exactly as for a complete grid, and a subset that fits two ways the pattern cannot
//     itself tell apart is refused; (c) step 7 picks among those placements: by the found point
//     0 of each, or, where a placement's point 0 is missing, by its position predicted by a
//     homography of the 12 nearest found dots, and then only with a margin of 2 local
//     spacings in x + y over every other placement. Labels are sound for the same reasons as
//     for a complete grid (steps 3-4: no skipped dot, every site checked against its
//     neighbours); what a partial grid lacks is the exact fit of the whole set, and (b) is
//     what replaces it.
//
// Statuses: partial as in step 8. found for exactly one complete, consistent component matching the grid, when no
// other self-consistent component from a seed as strong (or a strong seed and half the grid's
// size) labels some of its dots differently; two complete ones (two boards): ambiguous.
// Otherwise the largest component decides: fewer dots than the grid: incomplete ("found 37 of
// 40 dots"); as many or more but inconsistent: ambiguous; more, or as many in another shape:
// size_mismatch ("found a lattice of 12x9 dots, expected 10x8").
#include <circlecal/grid_detect.hpp>

#include "grid/order_internal.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <numeric>
#include <unordered_map>
#include <unordered_set>

namespace circlecal {

const char* to_string(GridStatus status) {
  switch (status) {
    case GridStatus::found: return "found";
    case GridStatus::partial: return "partial";
    case GridStatus::no_dots: return "no_dots";
    case GridStatus::incomplete: return "incomplete";
    case GridStatus::size_mismatch: return "size_mismatch";
    case GridStatus::ambiguous: return "ambiguous";
    case GridStatus::locate_failed: return "locate_failed";
    case GridStatus::invalid_input: return "invalid_input";
    case GridStatus::too_many_candidates: return "too_many_candidates";
  }
  return "?";
}

bool GridOrderOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error) *error = m;
    return false;
  };
  // Above half the spacing a prediction could match the neighbouring site's dot.
  if (!(max_prediction_error > 0.0 && max_prediction_error <= 0.45))
    return fail("max_prediction_error must be in (0, 0.45] (a fraction of the local spacing)");
  if (!(max_radius_ratio >= 1.0) || !std::isfinite(max_radius_ratio))
    return fail("max_radius_ratio must be a finite factor >= 1");
  if (max_candidates < 1) return fail("max_candidates must be >= 1");
  return true;
}

namespace order_detail {

PatternLattice make_pattern_lattice(GridKind kind, int cols, int rows) {
  PatternLattice P;
  const std::vector<Eigen::Vector3d> obj = grid_object_points(GridSpec{kind, cols, rows, 1.0, 0.1});
  if (obj.size() < 4 || static_cast<int>(obj.size()) != cols * rows) return P;
  // The basis: the shortest differences among the first 3 x 3 points, by angle in [0, pi).
  std::vector<Eigen::Vector2d> sample;
  for (int i = 0; i < std::min(rows, 3); ++i)
    for (int j = 0; j < std::min(cols, 3); ++j) sample.push_back(obj[static_cast<std::size_t>(i * cols + j)].head<2>());
  double dmin = std::numeric_limits<double>::infinity();
  for (std::size_t a = 0; a < sample.size(); ++a)
    for (std::size_t b = a + 1; b < sample.size(); ++b) dmin = std::min(dmin, (sample[b] - sample[a]).norm());
  if (!(dmin > 0.0)) return P;
  std::vector<std::pair<double, Eigen::Vector2d>> dirs;
  for (std::size_t a = 0; a < sample.size(); ++a) {
    for (std::size_t b = a + 1; b < sample.size(); ++b) {
      Eigen::Vector2d d = sample[b] - sample[a];
      if (d.norm() > dmin * (1.0 + 1e-9)) continue;
      double ang = std::atan2(d.y(), d.x());
      if (ang < -1e-12 || ang >= 3.14159265358979323846 - 1e-12) {
        d = -d;
        ang = std::atan2(d.y(), d.x());
      }
      bool seen = false;
      for (const auto& e : dirs) seen = seen || (e.second - d).norm() < 1e-9 * dmin;
      if (!seen) dirs.emplace_back(ang, d);
    }
  }
  std::sort(dirs.begin(), dirs.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  if (dirs.size() < 2) return P;
  Eigen::Vector2d e1 = dirs[0].second, e2 = dirs[1].second;
  double c = e1.dot(e2) / (e1.norm() * e2.norm());
  if (std::abs(c + 0.5) < 1e-6) {  // 120 deg: the 60 deg neighbour is their sum
    e2 += e1;
    c = 0.5;
  }
  Eigen::Matrix2i R;
  int order = 0;
  if (std::abs(c) < 1e-6) {
    R << 0, -1, 1, 0;  // e1 -> e2, e2 -> -e1: +90 deg
    order = 4;
  } else if (std::abs(c - 0.5) < 1e-6) {
    R << 0, -1, 1, 1;  // e1 -> e2, e2 -> e2 - e1: +60 deg
    order = 6;
  } else {
    return P;
  }
  Eigen::Matrix2d B;
  B.col(0) = e1;
  B.col(1) = e2;
  const Eigen::Matrix2d Binv = B.inverse();
  P.coords.reserve(obj.size());
  for (const auto& p : obj) {
    const Eigen::Vector2d ab = Binv * (p.head<2>() - obj[0].head<2>());
    const Eigen::Vector2d r = ab.array().round();
    if ((ab - r).norm() > 1e-6) return PatternLattice{};  // not on the lattice
    P.coords.emplace_back(static_cast<int>(r.x()), static_cast<int>(r.y()));
  }
  Eigen::Matrix2i M = Eigen::Matrix2i::Identity();
  for (int k = 0; k < order; ++k) {
    P.rotations.push_back(M);
    M = R * M;
  }
  P.e1 = e1;
  P.e2 = e2;
  P.cols = cols;
  P.rows = rows;
  P.amin = P.bmin = std::numeric_limits<int>::max();
  P.amax = P.bmax = std::numeric_limits<int>::min();
  for (const auto& co : P.coords) {
    P.amin = std::min(P.amin, co.x());
    P.amax = std::max(P.amax, co.x());
    P.bmin = std::min(P.bmin, co.y());
    P.bmax = std::max(P.bmax, co.y());
  }
  const std::size_t w = static_cast<std::size_t>(P.amax - P.amin + 1);
  P.index.assign(w * static_cast<std::size_t>(P.bmax - P.bmin + 1), -1);
  for (std::size_t k = 0; k < P.coords.size(); ++k) {
    int& slot = P.index[static_cast<std::size_t>(P.coords[k].x() - P.amin) +
                        static_cast<std::size_t>(P.coords[k].y() - P.bmin) * w];
    if (slot >= 0) return PatternLattice{};  // two points at one site
    slot = static_cast<int>(k);
  }
  P.ok = true;
  return P;
}

std::vector<LatticeMatch> match_lattice(const std::vector<Eigen::Vector2i>& labelled, const PatternLattice& pattern,
                                        int max_entry) {
  std::vector<LatticeMatch> out;
  if (labelled.empty() || labelled.size() != pattern.coords.size()) return out;
  const int span_a = pattern.amax - pattern.amin, span_b = pattern.bmax - pattern.bmin;
  struct Row {
    int x, y, lo;
  };
  std::vector<Row> rows_a, rows_b;
  for (int x = -max_entry; x <= max_entry; ++x) {
    for (int y = -max_entry; y <= max_entry; ++y) {
      if (std::gcd(std::abs(x), std::abs(y)) != 1) continue;  // rows of a det-1 matrix are primitive
      int lo = std::numeric_limits<int>::max(), hi = std::numeric_limits<int>::min();
      for (const auto& l : labelled) {
        const int v = x * l.x() + y * l.y();
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
      if (hi - lo == span_a) rows_a.push_back({x, y, lo});
      if (hi - lo == span_b) rows_b.push_back({x, y, lo});
    }
  }
  for (const Row& ra : rows_a) {
    for (const Row& rb : rows_b) {
      if (ra.x * rb.y - ra.y * rb.x != 1) continue;
      const int ta = pattern.amin - ra.lo, tb = pattern.bmin - rb.lo;
      bool all = true;
      for (const auto& l : labelled) {
        if (pattern.at(ra.x * l.x() + ra.y * l.y() + ta, rb.x * l.x() + rb.y * l.y() + tb) < 0) {
          all = false;
          break;
        }
      }
      if (!all) continue;  // A is one-to-one and the sizes agree: all inside means equal
      LatticeMatch m;
      m.A << ra.x, ra.y, rb.x, rb.y;
      m.t = Eigen::Vector2i(ta, tb);
      out.push_back(m);
    }
  }
  return out;
}

std::vector<LatticeMatch> match_partial_lattice(const std::vector<Eigen::Vector2i>& labelled,
                                                const PatternLattice& pattern, int max_entry) {
  std::vector<LatticeMatch> out;
  if (labelled.empty() || labelled.size() > pattern.coords.size() || pattern.cols < 1 || pattern.rows < 1) return out;
  const int span_a = pattern.amax - pattern.amin, span_b = pattern.bmax - pattern.bmin;
  struct Row {
    int x, y, lo, hi;
  };
  std::vector<Row> rows_a, rows_b;
  for (int x = -max_entry; x <= max_entry; ++x) {
    for (int y = -max_entry; y <= max_entry; ++y) {
      if (std::gcd(std::abs(x), std::abs(y)) != 1) continue;
      int lo = std::numeric_limits<int>::max(), hi = std::numeric_limits<int>::min();
      for (const auto& l : labelled) {
        const int v = x * l.x() + y * l.y();
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
      if (hi - lo <= span_a) rows_a.push_back({x, y, lo, hi});
      if (hi - lo <= span_b) rows_b.push_back({x, y, lo, hi});
    }
  }
  for (const Row& ra : rows_a) {
    for (const Row& rb : rows_b) {
      if (ra.x * rb.y - ra.y * rb.x != 1) continue;
      for (int ta = pattern.amin - ra.lo; ta <= pattern.amax - ra.hi; ++ta) {
        for (int tb = pattern.bmin - rb.lo; tb <= pattern.bmax - rb.hi; ++tb) {
          bool inside = true;
          for (const auto& l : labelled) {
            if (pattern.at(ra.x * l.x() + ra.y * l.y() + ta, rb.x * l.x() + rb.y * l.y() + tb) < 0) {
              inside = false;
              break;
            }
          }
          if (!inside) continue;
          LatticeMatch m;
          m.A << ra.x, ra.y, rb.x, rb.y;
          m.t = Eigen::Vector2i(ta, tb);
          out.push_back(m);
        }
      }
    }
  }
  return out;
}

}  // namespace order_detail

namespace {

using order_detail::LatticeMatch;
using order_detail::PatternLattice;
using Vec2 = Eigen::Vector2d;
using Mat2 = Eigen::Matrix2d;

constexpr double kParallelSin = 0.342;  // sin 20 deg: v must be this far off u's line
// The 8 steps in +- pairs; step s goes along direction s / 2: e1, e2, e1 + e2, e1 - e2.
constexpr int kSteps[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {-1, -1}, {1, -1}, {-1, 1}};
constexpr double kShortStep = 1.15;  // short directions: at most this times the second shortest
constexpr int kMatchMaxEntry = 5;
constexpr std::size_t kMinCoverSize = 4;  // candidates of smaller components still seed

struct Point {
  Vec2 p{0.0, 0.0};
  double r = 0.0;
  bool ok = false;
  // The moment ellipse's shape, scale removed: R diag(a/b, b/a) R^T (the identity for a
  // circle, the zero matrix when unknown).
  Mat2 shape = Mat2::Zero();
};

// Whether two candidates look alike: shapes within 1 in Frobenius norm (a circle and an
// ellipse of axis ratio 1.8 at 0.92; ratio 2 at 1.12). A neighbour of a dot under perspective
// differs by a few percent; a stripe or a smudge between dots does not look like them.
// Unknown shapes are alike.
bool alike(const Point& a, const Point& b) {
  if (a.shape.isZero() || b.shape.isZero()) return true;
  return (a.shape - b.shape).norm() <= 1.0;
}

Mat2 candidate_shape(const DotCandidate& d) {
  const double a = d.ellipse.semi_axis_a_px, b = d.ellipse.semi_axis_b_px;
  if (!(a > 0.0 && b > 0.0 && std::isfinite(a) && std::isfinite(b) && std::isfinite(d.ellipse.angle_rad))) return Mat2::Zero();
  const double c = std::cos(d.ellipse.angle_rad), s = std::sin(d.ellipse.angle_rad);
  Mat2 R;
  R << c, -s, s, c;
  return R * Eigen::Vector2d(a / b, b / a).asDiagonal() * R.transpose();
}

double candidate_radius(const DotCandidate& d) {
  if (d.hint.radius_px > 0.0 && std::isfinite(d.hint.radius_px)) return d.hint.radius_px;
  const double e = 0.5 * (d.ellipse.semi_axis_a_px + d.ellipse.semi_axis_b_px);
  if (e > 0.0 && std::isfinite(e)) return e;
  if (d.area_px > 0.0 && std::isfinite(d.area_px)) return std::sqrt(d.area_px / 3.14159265358979323846);
  return 0.0;
}

// A uniform bucket grid over the usable points (CSR layout).
class Buckets {
 public:
  explicit Buckets(const std::vector<Point>& pts) : pts_(pts) {
    double minx = std::numeric_limits<double>::infinity(), miny = minx, maxx = -minx, maxy = -minx;
    int n = 0;
    for (const auto& q : pts) {
      if (!q.ok) continue;
      ++n;
      minx = std::min(minx, q.p.x());
      maxx = std::max(maxx, q.p.x());
      miny = std::min(miny, q.p.y());
      maxy = std::max(maxy, q.p.y());
    }
    if (n == 0) return;
    const double w = std::max(maxx - minx, 1.0), h = std::max(maxy - miny, 1.0);
    cell_ = std::max({std::sqrt(w * h / n), w / 1024.0, h / 1024.0, 1e-6});
    x0_ = minx;
    y0_ = miny;
    nx_ = static_cast<int>(w / cell_) + 1;
    ny_ = static_cast<int>(h / cell_) + 1;
    start_.assign(static_cast<std::size_t>(nx_) * ny_ + 1, 0);
    std::vector<int> cell_of(pts.size(), -1);
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (!pts[i].ok) continue;
      const int cx = std::clamp(static_cast<int>((pts[i].p.x() - x0_) / cell_), 0, nx_ - 1);
      const int cy = std::clamp(static_cast<int>((pts[i].p.y() - y0_) / cell_), 0, ny_ - 1);
      cell_of[i] = cx + cy * nx_;
      ++start_[static_cast<std::size_t>(cell_of[i]) + 1];
    }
    for (std::size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    items_.resize(static_cast<std::size_t>(n));
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for (std::size_t i = 0; i < pts.size(); ++i)
      if (cell_of[i] >= 0) items_[static_cast<std::size_t>(fill[static_cast<std::size_t>(cell_of[i])]++)] = static_cast<int>(i);
    extent_ = std::hypot(w, h) + cell_;
  }

  double cell() const { return cell_; }
  double extent() const { return extent_; }

  // f(index, squared distance) for every point within radius of q.
  template <class F>
  void visit(const Vec2& q, double radius, F&& f) const {
    if (nx_ == 0 || !(radius >= 0.0) || !q.allFinite()) return;
    const double fx0 = std::floor((q.x() - radius - x0_) / cell_), fx1 = std::floor((q.x() + radius - x0_) / cell_);
    const double fy0 = std::floor((q.y() - radius - y0_) / cell_), fy1 = std::floor((q.y() + radius - y0_) / cell_);
    if (fx1 < 0.0 || fy1 < 0.0 || fx0 > nx_ - 1 || fy0 > ny_ - 1) return;
    const int cx0 = std::max(0, static_cast<int>(fx0)), cx1 = std::min(nx_ - 1, static_cast<int>(fx1));
    const int cy0 = std::max(0, static_cast<int>(fy0)), cy1 = std::min(ny_ - 1, static_cast<int>(fy1));
    const double r2 = radius * radius;
    for (int cy = cy0; cy <= cy1; ++cy) {
      for (int cx = cx0; cx <= cx1; ++cx) {
        const std::size_t c = static_cast<std::size_t>(cx + cy * nx_);
        for (int k = start_[c]; k < start_[c + 1]; ++k) {
          const int i = items_[static_cast<std::size_t>(k)];
          const double d2 = (pts_[static_cast<std::size_t>(i)].p - q).squaredNorm();
          if (d2 <= r2) f(i, d2);
        }
      }
    }
  }

 private:
  const std::vector<Point>& pts_;
  double x0_ = 0.0, y0_ = 0.0, cell_ = 1.0, extent_ = 0.0;
  int nx_ = 0, ny_ = 0;
  std::vector<int> start_, items_;
};

// The shortest nonzero vector of the lattice spanned by a and b (Gauss reduction).
double shortest_lattice_vector(Vec2 a, Vec2 b) {
  for (int it = 0; it < 32; ++it) {
    if (b.squaredNorm() < a.squaredNorm()) std::swap(a, b);
    const double aa = a.squaredNorm();
    if (!(aa > 0.0)) return 0.0;
    const double mu = std::round(a.dot(b) / aa);
    if (mu == 0.0) break;
    b -= mu * a;
  }
  return std::sqrt(std::min(a.squaredNorm(), b.squaredNorm()));
}

// The next point on a line of lattice points q2, q1, q0 (equal steps): under a perspective
// view the steps shrink or grow as a 1-D projective map x(t) = (a t + b)/(k t + 1), which three
// points determine (t = -2, -1, 0; the prediction is t = 1). Without q2: 2 q0 - q1.
Vec2 extrapolate(const Vec2& q0, const Vec2& q1, const Vec2* q2) {
  const Vec2 linear = 2.0 * q0 - q1;
  if (!q2) return linear;
  const Vec2 step = *q2 - q1;
  const double n2 = step.squaredNorm();
  if (!(n2 > 0.0)) return linear;
  const double k = (*q2 - 2.0 * q1 + q0).dot(step) / (2.0 * n2);
  if (!(std::abs(k) <= 0.6)) return linear;
  return (2.0 * q0 - (1.0 - k) * q1) / (1.0 + k);
}

// The lattice's nearest-neighbour directions under the local map J: the two shortest of the
// 4 step directions (never parallel) and any other about as short (hexagonal: 3 of them).
// Longer steps would extrapolate over longer distances, with larger errors.
std::array<bool, 4> short_directions(const Mat2& J) {
  std::array<double, 4> len{};
  for (int d = 0; d < 4; ++d) len[static_cast<std::size_t>(d)] = (J * Vec2(kSteps[2 * d][0], kSteps[2 * d][1])).norm();
  std::array<double, 4> sorted = len;
  std::sort(sorted.begin(), sorted.end());
  std::array<bool, 4> out{};
  for (std::size_t d = 0; d < 4; ++d) out[d] = len[d] <= kShortStep * sorted[1];
  return out;
}

std::int64_t site_key(int m, int n) {
  return static_cast<std::int64_t>((static_cast<std::uint64_t>(static_cast<std::uint32_t>(m)) << 32) |
                                   static_cast<std::uint64_t>(static_cast<std::uint32_t>(n)));
}

using Component = order_detail::LatticeComponent;

struct Nearest {
  int best = -1;
  double d1 = std::numeric_limits<double>::infinity();
  double d2 = std::numeric_limits<double>::infinity();
};

class Orderer {
 public:
  Orderer(const std::vector<Point>& pts, const GridOrderOptions& opt)
      : pts_(pts), opt_(opt), buckets_(pts), covered_(pts.size(), 0), local_(pts.size(), -1) {}

  bool compatible(double ra, double rb) const {
    return ra <= opt_.max_radius_ratio * rb && rb <= opt_.max_radius_ratio * ra;
  }

  // The nearest and second nearest candidates of radius compatible with ref_r within radius.
  Nearest nearest_two(const Vec2& q, double radius, double ref_r, int exclude = -1) const {
    Nearest nb;
    double b1 = std::numeric_limits<double>::infinity(), b2 = b1;
    buckets_.visit(q, radius, [&](int i, double d2) {
      if (i == exclude || !compatible(pts_[static_cast<std::size_t>(i)].r, ref_r)) return;
      if (d2 < b1 || (d2 == b1 && i < nb.best)) {
        b2 = b1;
        b1 = d2;
        nb.best = i;
      } else if (d2 < b2) {
        b2 = d2;
      }
    });
    nb.d1 = std::sqrt(b1);
    nb.d2 = std::sqrt(b2);
    return nb;
  }

  struct Seed {
    int index = -1;
    int confirmed = 0;  // of the pairs +-u, +-v, how many hold candidates on both sides
    int quality = 0;    // sites along the short directions that hold a candidate
    double residual = 1.0;  // their mean distance from the prediction, over tol
    Mat2 J = Mat2::Zero();
  };

  bool make_seed(int i, Seed* seed) const {
    const Point& P = pts_[static_cast<std::size_t>(i)];
    auto usable = [&](int k, double d2) {
      if (k == i) return false;
      const Point& Q = pts_[static_cast<std::size_t>(k)];
      const double dmin = std::max(P.r, Q.r);
      return d2 >= dmin * dmin && compatible(P.r, Q.r);
    };
    // u: nearest usable neighbour, by an expanding search.
    int best = -1;
    double best_d2 = std::numeric_limits<double>::infinity();
    for (double R = std::max(buckets_.cell(), 2.0 * P.r); best < 0 && R <= 2.0 * buckets_.extent(); R *= 2.0) {
      buckets_.visit(P.p, R, [&](int k, double d2) {
        if (usable(k, d2) && (d2 < best_d2 || (d2 == best_d2 && k < best))) {
          best = k;
          best_d2 = d2;
        }
      });
    }
    if (best < 0) return false;
    const Vec2 u = pts_[static_cast<std::size_t>(best)].p - P.p;
    const double lu = u.norm();
    // v: nearest usable neighbour off u's line.
    int bv = -1;
    double bv_d2 = std::numeric_limits<double>::infinity();
    buckets_.visit(P.p, 4.0 * lu, [&](int k, double d2) {
      if (!usable(k, d2)) return;
      const Vec2 w = pts_[static_cast<std::size_t>(k)].p - P.p;
      if (std::abs(u.x() * w.y() - u.y() * w.x()) < kParallelSin * lu * std::sqrt(d2)) return;
      if (d2 < bv_d2 || (d2 == bv_d2 && k < bv)) {
        bv = k;
        bv_d2 = d2;
      }
    });
    if (bv < 0) return false;
    Vec2 v = pts_[static_cast<std::size_t>(bv)].p - P.p;
    v -= std::round(u.dot(v) / u.squaredNorm()) * u;
    if (u.x() * v.y() - u.y() * v.x() < 0.0) v = -v;
    const double s = shortest_lattice_vector(u, v);
    const double tol = opt_.max_prediction_error * s;
    // A second candidate on the seed's own site: the site is ambiguous.
    if (nearest_two(P.p, tol, P.r, i).best >= 0) return false;
    Mat2 J;
    J.col(0) = u;
    J.col(1) = v;
    const auto allowed = short_directions(J);
    int quality = 0, confirmed = 0, checked = 0;
    bool hit[8] = {false, false, false, false, false, false, false, false};
    double residual = 0.0;
    for (int st = 0; st < 8; ++st) {
      if (!allowed[static_cast<std::size_t>(st / 2)]) continue;
      const Nearest nb = nearest_two(P.p + J * Vec2(kSteps[st][0], kSteps[st][1]), tol, P.r, i);
      if (nb.best < 0) continue;
      ++quality;
      hit[st] = true;
      // The candidates that define u and v, at their own sites, show nothing.
      if ((nb.best == best || nb.best == bv) && nb.d1 < 1e-9 * lu) continue;
      ++checked;
      residual += nb.d1 / tol;
    }
    // The basis seen on both sides: +-u, +-v.
    confirmed = (hit[0] && hit[1] ? 1 : 0) + (hit[2] && hit[3] ? 1 : 0);
    seed->index = i;
    seed->confirmed = confirmed;
    seed->quality = quality;
    seed->residual = checked > 0 ? residual / checked : 1.0;
    seed->J = J;
    return true;
  }

  Component grow(const Seed& seed) {
    Component comp;
    site_index_.clear();
    blocked_.clear();
    std::vector<Mat2, Eigen::aligned_allocator<Mat2>> J;
    std::vector<char> alive;
    auto lookup = [&](int m, int n) {
      const auto it = site_index_.find(site_key(m, n));
      return it == site_index_.end() || !alive[static_cast<std::size_t>(it->second)] ? -1 : it->second;
    };
    auto pos = [&](int q) -> const Vec2& {
      return pts_[static_cast<std::size_t>(comp.cand[static_cast<std::size_t>(q)])].p;
    };
    auto add = [&](const Eigen::Vector2i& site, int cand, const Mat2& j) {
      site_index_.emplace(site_key(site.x(), site.y()), static_cast<int>(comp.sites.size()));
      local_[static_cast<std::size_t>(cand)] = static_cast<int>(comp.sites.size());
      comp.sites.push_back(site);
      comp.cand.push_back(cand);
      J.push_back(j);
      alive.push_back(1);
    };
    // Local affine map at site q from its labelled neighbours (first all, then those along
    // the short directions it finds); its short directions and the local spacing.
    struct Local {
      Mat2 J;
      std::array<bool, 4> allowed;
      double spacing;
    };
    auto local = [&](std::size_t q) {
      const Eigen::Vector2i c = comp.sites[q];
      auto fit = [&](const Mat2& fallback, const std::array<bool, 4>* only) {
        Mat2 See = Mat2::Zero(), SDe = Mat2::Zero();
        for (int st = 0; st < 8; ++st) {
          if (only && !(*only)[static_cast<std::size_t>(st / 2)]) continue;
          const int k = lookup(c.x() + kSteps[st][0], c.y() + kSteps[st][1]);
          if (k < 0) continue;
          const Vec2 e(kSteps[st][0], kSteps[st][1]);
          See += e * e.transpose();
          SDe += (pos(k) - pos(static_cast<int>(q))) * e.transpose();
        }
        return See.determinant() > 0.5 ? Mat2(SDe * See.inverse()) : fallback;
      };
      Local L;
      const Mat2 J0 = fit(J[q], nullptr);
      L.allowed = short_directions(J0);
      L.J = fit(J0, &L.allowed);
      const double det = L.J.determinant();
      L.spacing = shortest_lattice_vector(L.J.col(0), L.J.col(1));
      if (!(det > 0.05 * L.J.col(0).norm() * L.J.col(1).norm())) L.spacing = 0.0;
      return L;
    };

    // The position of site c + (tx, ty) from a homography fitted to the labelled sites within
    // 2 steps of c (but `exclude`), in coordinates relative to origin and scaled by scale.
    auto homography_predict = [&](const Eigen::Vector2i& c, const Vec2& origin, double scale, int tx, int ty,
                                  int exclude, Vec2* out) {
      Eigen::Matrix<double, 8, 8> AtA = Eigen::Matrix<double, 8, 8>::Zero();
      Eigen::Matrix<double, 8, 1> Atb = Eigen::Matrix<double, 8, 1>::Zero();
      int n = 0;
      double sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
      for (int dy = -2; dy <= 2; ++dy) {
        for (int dx = -2; dx <= 2; ++dx) {
          const int k = lookup(c.x() + dx, c.y() + dy);
          if (k < 0 || k == exclude) continue;
          const Vec2 uv = (pos(k) - origin) / scale;
          const double x = dx, y = dy;
          Eigen::Matrix<double, 8, 1> r1, r2;
          r1 << x, y, 1, 0, 0, 0, -uv.x() * x, -uv.x() * y;
          r2 << 0, 0, 0, x, y, 1, -uv.y() * x, -uv.y() * y;
          AtA += r1 * r1.transpose() + r2 * r2.transpose();
          Atb += r1 * uv.x() + r2 * uv.y();
          ++n;
          sx += x;
          sy += y;
          sxx += x * x;
          sxy += x * y;
          syy += y * y;
        }
      }
      if (n < 6) return false;
      const double cxx = sxx / n - (sx / n) * (sx / n), cyy = syy / n - (sy / n) * (sy / n);
      const double cxy = sxy / n - (sx / n) * (sy / n);
      if (!(cxx * cyy - cxy * cxy > 0.05)) return false;  // the points span both directions
      const Eigen::Matrix<double, 8, 1> h = AtA.ldlt().solve(Atb);
      if (!h.allFinite()) return false;
      const double x = tx, y = ty;
      const double w = h(6) * x + h(7) * y + 1.0;
      if (!(w > 0.25)) return false;
      *out = origin + scale * Vec2((h(0) * x + h(1) * y + h(2)) / w, (h(3) * x + h(4) * y + h(5)) / w);
      return out->allFinite();
    };

    add(Eigen::Vector2i(0, 0), seed.index, seed.J);
    for (std::size_t head = 0; head < comp.sites.size(); ++head) {
      const Eigen::Vector2i c = comp.sites[head];
      const Point& P = pts_[static_cast<std::size_t>(comp.cand[head])];
      const Local L = local(head);
      if (!(L.spacing > 0.0)) continue;
      const double tol = opt_.max_prediction_error * L.spacing;
      for (int st = 0; st < 8; ++st) {
        if (!L.allowed[static_cast<std::size_t>(st / 2)]) continue;
        const Eigen::Vector2i t(c.x() + kSteps[st][0], c.y() + kSteps[st][1]);
        const std::int64_t key = site_key(t.x(), t.y());
        if (site_index_.count(key) || blocked_.count(key)) continue;
        const Vec2 d(kSteps[st][0], kSteps[st][1]);
        const int back = lookup(c.x() - kSteps[st][0], c.y() - kSteps[st][1]);
        Vec2 pred = P.p + L.J * d;
        if (back >= 0) {
          const int back2 = lookup(c.x() - 2 * kSteps[st][0], c.y() - 2 * kSteps[st][1]);
          pred = extrapolate(P.p, pos(back), back2 >= 0 ? &pos(back2) : nullptr);
        }
        Nearest nb = nearest_two(pred, 2.0 * tol, P.r);
        if (nb.best < 0 || nb.d1 > tol || (nb.d2 > tol && nb.d2 < 2.0 * nb.d1)) {
          // Not clear from the quick prediction: a local homography of the labelled
          // neighbourhood (perspective, and averaging over the points' noise).
          Vec2 hp;
          if (homography_predict(c, P.p, L.spacing, kSteps[st][0], kSteps[st][1], -1, &hp)) {
            const Nearest nh = nearest_two(hp, 2.0 * tol, P.r);
            if (nh.best >= 0 && nh.d1 <= tol) nb = nh;
          }
        }
        if (nb.best < 0 || nb.d1 > tol) continue;
        if (nb.d2 <= tol) {  // two candidates at one site: never pick one silently
          blocked_.insert(key);
          ++comp.duplicate_sites;
          continue;
        }
        if (nb.d2 < 2.0 * nb.d1) continue;
        const int k = nb.best;
        if (local_[static_cast<std::size_t>(k)] >= 0) {
          ++comp.conflicts;
          continue;
        }
        const Vec2 delta = pts_[static_cast<std::size_t>(k)].p - P.p;
        add(t, k, L.J + (delta - L.J * d) * d.transpose() / d.squaredNorm());
      }
    }

    // Leave-one-out check: every site must lie where its labelled neighbours put it (along a
    // line from two or three of them, between two, or completing a parallelogram), within the
    // tolerance. This rejects a seed that is not on the lattice (the seed is never predicted)
    // and a candidate taken on a poor prediction. Two passes: removals can cascade.
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<std::size_t> drop;
      for (std::size_t q = 0; q < comp.sites.size(); ++q) {
        if (!alive[q]) continue;
        const Local L = local(q);
        const Eigen::Vector2i c = comp.sites[q];
        const Vec2& p = pos(static_cast<int>(q));
        double best = std::numeric_limits<double>::infinity();
        for (int st = 0; st < 8; ++st) {
          if (!L.allowed[static_cast<std::size_t>(st / 2)]) continue;
          const int dx = kSteps[st][0], dy = kSteps[st][1];
          const int i1 = lookup(c.x() + dx, c.y() + dy);
          if (i1 < 0) continue;
          const int i2 = lookup(c.x() + 2 * dx, c.y() + 2 * dy);
          if (i2 >= 0) {
            const int i3 = lookup(c.x() + 3 * dx, c.y() + 3 * dy);
            best = std::min(best, (extrapolate(pos(i1), pos(i2), i3 >= 0 ? &pos(i3) : nullptr) - p).norm());
          }
          const int im = lookup(c.x() - dx, c.y() - dy);
          if (im >= 0) best = std::min(best, (0.5 * (pos(i1) + pos(im)) - p).norm());
          for (int sb = 0; sb < 8; ++sb) {
            if (sb / 2 == st / 2 || !L.allowed[static_cast<std::size_t>(sb / 2)]) continue;
            const int ib = lookup(c.x() + kSteps[sb][0], c.y() + kSteps[sb][1]);
            const int iab = lookup(c.x() + dx + kSteps[sb][0], c.y() + dy + kSteps[sb][1]);
            if (ib >= 0 && iab >= 0) best = std::min(best, (pos(i1) + pos(ib) - pos(iab) - p).norm());
          }
        }
        // Else a homography of the neighbourhood without the site: centred on it, or on a
        // labelled neighbour (at a corner, a window around the neighbour holds more dots).
        for (int st = -1; st < 8 && !(best <= opt_.max_prediction_error * L.spacing); ++st) {
          const int dx = st < 0 ? 0 : kSteps[st][0], dy = st < 0 ? 0 : kSteps[st][1];
          if (st >= 0 && lookup(c.x() + dx, c.y() + dy) < 0) continue;
          Vec2 hp;
          if (homography_predict(Eigen::Vector2i(c.x() + dx, c.y() + dy), p, L.spacing, -dx, -dy, static_cast<int>(q), &hp))
            best = std::min(best, (hp - p).norm());
        }
        if (!(best <= opt_.max_prediction_error * L.spacing)) drop.push_back(q);
      }
      if (drop.empty()) break;
      for (std::size_t q : drop) alive[q] = 0;
    }
    // A step between two labelled neighbours with a dot half-way: the labels skip a dot (a
    // sublattice, or labels from a poor seed that jump): the labelling is inconsistent. One
    // such dot may be clutter when the seed showed a clear lattice; two may not.
    const bool strong = seed.confirmed == 2 && seed.quality >= 4;
    int halfway = 0;
    for (std::size_t q = 0; q < comp.sites.size(); ++q) {
      if (!alive[q]) continue;
      const Local L = local(q);
      if (!(L.spacing > 0.0)) continue;
      const Eigen::Vector2i c = comp.sites[q];
      const Point& P = pts_[static_cast<std::size_t>(comp.cand[q])];
      for (int st = 0; st < 8; st += 2) {  // each direction once
        if (!L.allowed[static_cast<std::size_t>(st / 2)]) continue;
        const int k = lookup(c.x() + kSteps[st][0], c.y() + kSteps[st][1]);
        if (k < 0) continue;
        const Vec2 mid = 0.5 * (P.p + pos(k));
        const Nearest nb = nearest_two(mid, 0.5 * opt_.max_prediction_error * L.spacing, P.r);
        if (nb.best < 0 || nb.best == comp.cand[q] || nb.best == comp.cand[static_cast<std::size_t>(k)]) continue;
        // A skipped dot looks like the dots beside it; clutter half-way (a stripe of shadow
        // between dots) need not.
        const Point& H = pts_[static_cast<std::size_t>(nb.best)];
        if (alike(H, P) || alike(H, pts_[static_cast<std::size_t>(comp.cand[static_cast<std::size_t>(k)])])) ++halfway;
      }
    }
    if (halfway >= (strong ? 2 : 1)) comp.conflicts += halfway;
    for (int k : comp.cand) local_[static_cast<std::size_t>(k)] = -1;
    Component out;
    out.seed_strength = seed.confirmed * 1000.0 + seed.quality * 100.0 + 10.0 * (1.0 - seed.residual);
    out.strong_seed = strong;
    out.duplicate_sites = comp.duplicate_sites;
    out.conflicts = comp.conflicts;
    for (std::size_t q = 0; q < comp.sites.size(); ++q) {
      if (!alive[q]) continue;
      out.sites.push_back(comp.sites[q]);
      out.cand.push_back(comp.cand[q]);
    }
    if (out.sites.size() >= kMinCoverSize)
      for (int k : out.cand) covered_[static_cast<std::size_t>(k)] = 1;
    return out;
  }

  std::vector<Component> components() {
    std::vector<Seed> seeds;
    for (std::size_t i = 0; i < pts_.size(); ++i) {
      if (!pts_[i].ok) continue;
      Seed s;
      if (make_seed(static_cast<int>(i), &s) && s.quality >= 2) seeds.push_back(s);
    }
    std::stable_sort(seeds.begin(), seeds.end(), [](const Seed& a, const Seed& b) {
      if (a.confirmed != b.confirmed) return a.confirmed > b.confirmed;
      if (a.quality != b.quality) return a.quality > b.quality;
      return a.residual < b.residual;
    });
    std::vector<Component> comps;
    for (const Seed& s : seeds) {
      if (covered_[static_cast<std::size_t>(s.index)]) continue;
      Component c = grow(s);
      if (c.sites.size() >= 2) comps.push_back(std::move(c));
    }
    return comps;
  }

  const std::vector<Point>& points() const { return pts_; }

 private:
  const std::vector<Point>& pts_;
  const GridOrderOptions& opt_;
  Buckets buckets_;
  std::vector<char> covered_;  // in a component already: not a seed any more
  std::vector<int> local_;    // index within the growing component, -1
  std::unordered_map<std::int64_t, int> site_index_;
  std::unordered_set<std::int64_t> blocked_;
};

// Whether one integer affine map takes the first site of every pair to the second (the first
// labelling is the second's, or a coarser lattice through its points).
bool integer_map(const std::vector<std::pair<Eigen::Vector2i, Eigen::Vector2i>>& pairs) {
  if (pairs.size() < 3) return true;
  const Eigen::Vector2i d0 = pairs[0].first, c0 = pairs[0].second;
  // Two more pairs that span both directions in the first labelling.
  for (std::size_t a = 1; a < pairs.size(); ++a) {
    for (std::size_t b = a + 1; b < pairs.size(); ++b) {
      Eigen::Matrix2i D, C;
      D.col(0) = pairs[a].first - d0;
      D.col(1) = pairs[b].first - d0;
      const int det = D(0, 0) * D(1, 1) - D(0, 1) * D(1, 0);
      if (det == 0) continue;
      C.col(0) = pairs[a].second - c0;
      C.col(1) = pairs[b].second - c0;
      Eigen::Matrix2i adj;
      adj << D(1, 1), -D(0, 1), -D(1, 0), D(0, 0);
      const Eigen::Matrix2i num = C * adj;  // A = num / det
      for (int i = 0; i < 4; ++i)
        if (num(i) % det != 0) return false;
      const Eigen::Matrix2i A = num / det;
      for (const auto& pr : pairs)
        if (A * (pr.first - d0) != pr.second - c0) return false;
      return true;
    }
  }
  return true;  // all on one line: nothing to compare
}

// Whether another component's labels (pairs: its site, the grid component's site, for the
// dots both hold) agree with the grid's: the same lattice, or a coarser one through its dots,
// or a finer one that is mostly the grid's dots (a growth from clutter at the cells' centres,
// whose finer lattice is mostly holes: other_extra, its dots outside the grid component, are
// fewer than the shared ones).
bool labellings_agree(const std::vector<std::pair<Eigen::Vector2i, Eigen::Vector2i>>& pairs, std::size_t other_extra) {
  if (integer_map(pairs)) return true;
  std::vector<std::pair<Eigen::Vector2i, Eigen::Vector2i>> swapped;
  for (const auto& p : pairs) swapped.emplace_back(p.second, p.first);
  return other_extra < pairs.size() && integer_map(swapped);
}

Eigen::Matrix2i inverse_det1(const Eigen::Matrix2i& A) {
  Eigen::Matrix2i B;
  B << A(1, 1), -A(0, 1), -A(1, 0), A(0, 0);
  return B;
}

std::string grid_name(const GridPattern& g) { return std::to_string(g.cols) + "x" + std::to_string(g.rows); }

// "COLSxROWS" of the kind's grid that the labelled set is exactly, or empty.
std::string lattice_shape(const std::vector<Eigen::Vector2i>& sites, const GridPattern& grid) {
  const int n = static_cast<int>(sites.size());
  std::string best;
  int best_score = std::numeric_limits<int>::max();
  for (int c = 2; c <= n / 2; ++c) {
    if (n % c != 0 || n / c < 2) continue;
    const int r = n / c;
    if (c > 1000 || r > 1000) continue;
    const int score = std::abs(c - grid.cols) + std::abs(r - grid.rows);
    if (score >= best_score) continue;
    if (order_detail::match_lattice(sites, order_detail::make_pattern_lattice(grid.kind, c, r), kMatchMaxEntry)
            .empty())
      continue;
    best_score = score;
    best = std::to_string(c) + "x" + std::to_string(r);
  }
  return best;
}

// Homography from `from` to `to` (DLT on Hartley-normalised points); false when the points
// do not determine one (fewer than 4, or nearly collinear).
bool fit_homography(const std::vector<Vec2>& from, const std::vector<Vec2>& to, Eigen::Matrix3d* H) {
  const std::size_t n = from.size();
  if (n < 4 || to.size() != n) return false;
  auto normaliser = [](const std::vector<Vec2>& p, double* spread) {
    Vec2 c = Vec2::Zero();
    for (const Vec2& q : p) c += q / static_cast<double>(p.size());
    Mat2 cov = Mat2::Zero();
    double d = 0.0;
    for (const Vec2& q : p) {
      d += (q - c).norm() / static_cast<double>(p.size());
      cov += (q - c) * (q - c).transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Mat2> es(cov);
    *spread = es.eigenvalues()(1) > 0.0 ? std::sqrt(std::max(0.0, es.eigenvalues()(0)) / es.eigenvalues()(1)) : 0.0;
    Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
    const double s = d > 0.0 ? std::sqrt(2.0) / d : 1.0;
    T(0, 0) = T(1, 1) = s;
    T(0, 2) = -s * c.x();
    T(1, 2) = -s * c.y();
    return T;
  };
  double spread_from = 0.0, spread_to = 0.0;
  const Eigen::Matrix3d Tf = normaliser(from, &spread_from), Tt = normaliser(to, &spread_to);
  if (spread_from < 0.2 || spread_to < 0.05) return false;  // the points lie nearly on a line
  Eigen::MatrixXd M(2 * n, 9);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d a = Tf * from[i].homogeneous(), b = Tt * to[i].homogeneous();
    M.row(static_cast<Eigen::Index>(2 * i)) << 0, 0, 0, -a.x(), -a.y(), -1, b.y() * a.x(), b.y() * a.y(), b.y();
    M.row(static_cast<Eigen::Index>(2 * i + 1)) << a.x(), a.y(), 1, 0, 0, 0, -b.x() * a.x(), -b.x() * a.y(), -b.x();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(M, Eigen::ComputeFullV);
  const Eigen::VectorXd h = svd.matrixV().col(8);
  Eigen::Matrix3d Hn;
  Hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  *H = Tt.inverse() * Hn * Tf;
  return H->allFinite() && std::abs(H->determinant()) > 0.0;
}

// The image position of the pattern site `target` (lattice coordinates) predicted from the
// found dots nearest to it on the board (a homography of the 12 nearest: locally a perspective
// view, as the lens's distortion varies slowly over a few dots), and the local spacing there.
bool predict_site(const PatternLattice& pattern, const std::vector<Eigen::Vector2i>& sites,
                  const std::vector<Vec2>& image, const Eigen::Vector2i& target, Vec2* at, double* spacing) {
  auto board = [&](const Eigen::Vector2i& l) { return Vec2(l.x() * pattern.e1 + l.y() * pattern.e2); };
  const Vec2 b0 = board(target);
  std::vector<std::size_t> order(sites.size());
  std::iota(order.begin(), order.end(), 0);
  const std::size_t k = std::min<std::size_t>(12, order.size());
  std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(k), order.end(),
                    [&](std::size_t a, std::size_t b) {
                      const double da = (board(sites[a]) - b0).squaredNorm(), db = (board(sites[b]) - b0).squaredNorm();
                      return da != db ? da < db : a < b;
                    });
  std::vector<Vec2> from, to;
  for (std::size_t i = 0; i < k; ++i) {
    from.push_back(board(sites[order[i]]));
    to.push_back(image[order[i]]);
  }
  Eigen::Matrix3d H;
  if (!fit_homography(from, to, &H)) return false;
  auto map = [&](const Vec2& b) {
    const Eigen::Vector3d q = H * b.homogeneous();
    return Vec2(q.head<2>() / q.z());
  };
  *at = map(b0);
  *spacing = std::max((map(b0 + pattern.e1) - *at).norm(), (map(b0 + pattern.e2) - *at).norm());
  return at->allFinite() && std::isfinite(*spacing) && *spacing > 0.0;
}

// The partial order of component L = comps[li], the largest (method: order_grid's header
// comment, step 8): an empty string with *res filled when the index of every dot of L is
// unambiguous, else why not.
std::string order_partial(const Component& L, std::size_t li, const std::vector<Component>& comps,
                          const std::vector<Point>& pts, const PatternLattice& pattern, GridOrderResult* res) {
  const std::size_t N = pattern.coords.size();
  // Whether the sites placed by m hold a dot in every row and every column of the grid, and
  // more than half the dots of its first and last row and column: a stray blob on the
  // lattice's extension beyond a cut edge (a row of one) must not pass for the grid's edge.
  auto covers = [&](const std::vector<Eigen::Vector2i>& sites, const LatticeMatch& m) {
    std::vector<int> in_row(static_cast<std::size_t>(pattern.rows), 0), in_col(static_cast<std::size_t>(pattern.cols), 0);
    for (const auto& l : sites) {
      const Eigen::Vector2i q = m.A * l + m.t;
      const int k = pattern.at(q.x(), q.y());
      if (k < 0) return false;
      ++in_row[static_cast<std::size_t>(k / pattern.cols)];
      ++in_col[static_cast<std::size_t>(k % pattern.cols)];
    }
    if (std::count(in_row.begin(), in_row.end(), 0) > 0 || std::count(in_col.begin(), in_col.end(), 0) > 0) return false;
    return 2 * in_row.front() > pattern.cols && 2 * in_row.back() > pattern.cols && 2 * in_col.front() > pattern.rows &&
           2 * in_col.back() > pattern.rows;
  };
  if (L.conflicts > 0) return "its lattice labels are inconsistent";
  if (L.duplicate_sites > 0) return "a lattice site holds two candidates";
  // Every other lattice over some of the same dots must label them the same way, and a lattice
  // elsewhere that could itself be a partial grid (a second board) leaves the choice open.
  std::vector<int> site_of(pts.size(), -1);
  for (std::size_t k = 0; k < L.cand.size(); ++k) site_of[static_cast<std::size_t>(L.cand[k])] = static_cast<int>(k);
  for (std::size_t o = 0; o < comps.size(); ++o) {
    const Component& other = comps[o];
    if (o == li || other.conflicts > 0 || other.sites.size() < kMinCoverSize) continue;
    std::vector<std::pair<Eigen::Vector2i, Eigen::Vector2i>> shared;  // (other's site, L's site)
    for (std::size_t k = 0; k < other.cand.size(); ++k) {
      const int q = site_of[static_cast<std::size_t>(other.cand[k])];
      if (q >= 0) shared.emplace_back(other.sites[k], L.sites[static_cast<std::size_t>(q)]);
    }
    if (shared.empty()) {
      if (static_cast<int>(other.sites.size()) >= std::max(pattern.cols, pattern.rows))
        for (const LatticeMatch& m : order_detail::match_partial_lattice(other.sites, pattern, kMatchMaxEntry))
          if (covers(other.sites, m)) return "another lattice of dots could be the grid as well";
      continue;
    }
    if (!labellings_agree(shared, other.sites.size() - shared.size()))
      return "two lattices label the same dots differently";
  }
  if (static_cast<int>(L.sites.size()) < std::max(pattern.cols, pattern.rows))
    return "some row or column of the grid holds none of the found dots";
  const std::vector<LatticeMatch> matches = order_detail::match_partial_lattice(L.sites, pattern, kMatchMaxEntry);
  if (matches.empty()) return "the found dots fit the grid nowhere";
  if (matches.size() > 64) return "the found dots fit the grid in more than one way";
  // Any two placements must differ by a rotational symmetry of the whole pattern (then the
  // orders are equally valid, as for a complete grid); otherwise the dots that would tell
  // them apart are missing.
  const Eigen::Matrix2i ref_inv = inverse_det1(matches[0].A);
  auto all_symmetric = [&](const std::vector<LatticeMatch>& placements) {
    for (const LatticeMatch& m : placements) {
      const Eigen::Matrix2i S = m.A * ref_inv;
      bool symmetry = std::find(pattern.rotations.begin(), pattern.rotations.end(), S) != pattern.rotations.end();
      for (std::size_t k = 0; k < N && symmetry; ++k) {
        const Eigen::Vector2i q = S * (pattern.coords[k] - matches[0].t) + m.t;
        symmetry = pattern.at(q.x(), q.y()) >= 0;
      }
      if (!symmetry) return false;
    }
    return true;
  };
  if (!all_symmetric(matches)) return "the found dots fit the grid in more than one way";
  // Every row and column of the grid holds a found dot, its edges mostly (the same for every
  // placement).
  if (!covers(L.sites, matches[0])) return "some row or column of the grid, or most of an edge, is missing";
  // One stray blob on the lattice's extension (beyond an edge the image cut) can be what
  // rules the true placement out: the placement must stay unique without any one of the dots
  // on the grid's outer rows and columns (only those can: the pattern's point set is convex).
  for (std::size_t d = 0; d < L.sites.size(); ++d) {
    const Eigen::Vector2i q = matches[0].A * L.sites[d] + matches[0].t;
    const int k = pattern.at(q.x(), q.y());
    const int row = k / pattern.cols, col = k % pattern.cols;
    if (row != 0 && row != pattern.rows - 1 && col != 0 && col != pattern.cols - 1) continue;
    std::vector<Eigen::Vector2i> rest = L.sites;
    rest.erase(rest.begin() + static_cast<std::ptrdiff_t>(d));
    if (!all_symmetric(order_detail::match_partial_lattice(rest, pattern, kMatchMaxEntry)))
      return "without one of its edge dots the found dots fit the grid in more than one way";
  }
  std::unordered_map<std::int64_t, int> cand_at;
  for (std::size_t k = 0; k < L.sites.size(); ++k) cand_at.emplace(site_key(L.sites[k].x(), L.sites[k].y()), L.cand[k]);
  auto candidate_of = [&](const LatticeMatch& m, std::size_t k) {
    const Eigen::Vector2i l = inverse_det1(m.A) * (pattern.coords[k] - m.t);
    const auto it = cand_at.find(site_key(l.x(), l.y()));
    return it == cand_at.end() ? -1 : it->second;
  };
  // The canonical choice of the complete grid: point 0 at the smallest image x + y (ties: the
  // smaller y). Where point 0 was not found, its position is predicted from the dots around
  // it, and then the choice must win by 2 local spacings (far beyond the prediction's error),
  // so that it is the one the complete grid would have made.
  std::size_t best = 0;
  if (matches.size() > 1) {
    std::vector<Vec2> image;
    for (int c : L.cand) image.push_back(pts[static_cast<std::size_t>(c)].p);
    std::vector<Vec2> p0(matches.size());
    bool predicted = false;
    double spacing = 0.0;
    for (std::size_t mi = 0; mi < matches.size(); ++mi) {
      const int c0 = candidate_of(matches[mi], 0);
      if (c0 >= 0) {
        p0[mi] = pts[static_cast<std::size_t>(c0)].p;
        continue;
      }
      std::vector<Eigen::Vector2i> in_pattern;
      for (const auto& l : L.sites) in_pattern.push_back(matches[mi].A * l + matches[mi].t);
      double sp = 0.0;
      if (!predict_site(pattern, in_pattern, image, pattern.coords[0], &p0[mi], &sp))
        return "point 0 is missing and cannot be predicted from its neighbours";
      predicted = true;
      spacing = std::max(spacing, sp);
    }
    for (std::size_t mi = 1; mi < matches.size(); ++mi) {
      const double sum = p0[mi].x() + p0[mi].y(), best_sum = p0[best].x() + p0[best].y();
      if (sum < best_sum - 1e-9 || (std::abs(sum - best_sum) <= 1e-9 && p0[mi].y() < p0[best].y())) best = mi;
    }
    if (predicted) {
      const double best_sum = p0[best].x() + p0[best].y();
      for (std::size_t mi = 0; mi < matches.size(); ++mi)
        if (mi != best && p0[mi].x() + p0[mi].y() - best_sum < 2.0 * spacing)
          return "point 0 is missing and the grid's orientation is too close to call without it";
    }
  }
  res->dot_index.assign(N, -1);
  for (std::size_t k = 0; k < N; ++k) res->dot_index[k] = candidate_of(matches[best], k);
  res->status = GridStatus::partial;
  res->lattice_dots = static_cast<int>(L.sites.size());
  res->message = "partial: " + std::to_string(L.sites.size()) + " of " + std::to_string(N) + " dots";
  return "";
}

std::vector<Point> usable_points(const std::vector<DotCandidate>& dots, int* usable) {
  std::vector<Point> pts(dots.size());
  *usable = 0;
  for (std::size_t i = 0; i < dots.size(); ++i) {
    pts[i].p = dots[i].hint.center_px;
    pts[i].r = candidate_radius(dots[i]);
    pts[i].shape = candidate_shape(dots[i]);
    // Beyond 1e7 px a centre is garbage (and would make the bucket grid useless).
    pts[i].ok = pts[i].p.allFinite() && pts[i].p.cwiseAbs().maxCoeff() < 1e7 && pts[i].r > 0.0 && pts[i].r < 1e7;
    *usable += pts[i].ok ? 1 : 0;
  }
  return pts;
}

}  // namespace

std::vector<order_detail::LatticeComponent> order_detail::lattice_components(const std::vector<DotCandidate>& dots,
                                                                             const GridOrderOptions& options) {
  int usable = 0;
  const std::vector<Point> pts = usable_points(dots, &usable);
  Orderer orderer(pts, options);
  return orderer.components();
}

GridOrderResult order_grid(const std::vector<DotCandidate>& dots, const GridPattern& grid,
                           const GridOrderOptions& options) {
  GridOrderResult res;
  std::string why;
  if (!options.IsValid(&why)) {
    res.status = GridStatus::invalid_input;
    res.message = why;
    return res;
  }
  if (!grid.IsValid(&why)) {
    res.status = GridStatus::invalid_input;
    res.message = why;
    return res;
  }
  int usable = 0;
  const std::vector<Point> pts = usable_points(dots, &usable);
  if (usable == 0) {
    res.status = GridStatus::no_dots;
    res.message = dots.empty() ? "no candidate dots" : "no usable candidate dots (non-finite centres or radii)";
    return res;
  }
  const std::int64_t limit = std::max<std::int64_t>(options.max_candidates, 4 * static_cast<std::int64_t>(grid.num_points()));
  if (usable > limit) {
    res.status = GridStatus::too_many_candidates;
    res.message = std::to_string(usable) + " candidate dots, more than the limit of " + std::to_string(limit) +
                  " (GridOrderOptions::max_candidates): texture or clutter, not ordered";
    return res;
  }

  Orderer orderer(pts, options);
  std::vector<Component> comps = orderer.components();
  const PatternLattice pattern = order_detail::make_pattern_lattice(grid.kind, grid.cols, grid.rows);
  if (!pattern.ok) {  // cannot happen for the layouts of grid_object_points()
    res.status = GridStatus::invalid_input;
    res.message = "the grid's object points are not a square or triangular lattice";
    return res;
  }
  const std::size_t N = pattern.coords.size();
  const std::string name = grid_name(grid);

  // Complete components: exactly the grid's set, consistently labelled.
  // The same dots grown twice (from two seeds) count once.
  std::vector<std::size_t> complete;
  std::vector<std::vector<LatticeMatch>> complete_matches;
  std::vector<std::vector<int>> complete_sets;
  for (std::size_t c = 0; c < comps.size(); ++c) {
    if (comps[c].sites.size() != N || comps[c].conflicts > 0) continue;
    std::vector<int> set = comps[c].cand;
    std::sort(set.begin(), set.end());
    if (std::find(complete_sets.begin(), complete_sets.end(), set) != complete_sets.end()) continue;
    auto m = order_detail::match_lattice(comps[c].sites, pattern, kMatchMaxEntry);
    if (m.empty()) continue;
    complete.push_back(c);
    complete_matches.push_back(std::move(m));
    complete_sets.push_back(std::move(set));
  }
  std::size_t largest = 0;
  for (std::size_t c = 1; c < comps.size(); ++c)
    if (comps[c].sites.size() > comps[largest].sites.size()) largest = c;
  res.lattice_dots = comps.empty() ? 0 : static_cast<int>(comps[largest].sites.size());

  // Two different sets of dots that are each the complete grid (disjoint: two boards).
  if (complete.size() >= 2) {
    res.status = GridStatus::ambiguous;
    res.message = "found " + std::to_string(complete.size()) + " complete " + name + " grids";
    return res;
  }
  if (complete.size() == 1) {
    const Component& comp = comps[complete[0]];
    // Another self-consistent component, from a seed at least as strong or from a strong seed
    // and at least half the grid's size, that labels some of the same dots differently (no
    // integer affine map between the two labellings): one of them is wrong, and nothing says
    // which. (Growths from weaker seeds, e.g. clutter beside the grid, often wander into it
    // with labels of their own.)
    std::vector<int> site_of(pts.size(), -1);
    for (std::size_t k = 0; k < comp.cand.size(); ++k) site_of[static_cast<std::size_t>(comp.cand[k])] = static_cast<int>(k);
    for (std::size_t o = 0; o < comps.size(); ++o) {
      const Component& other = comps[o];
      if (o == complete[0] || other.conflicts > 0) continue;
      if (other.seed_strength < comp.seed_strength && !(other.strong_seed && 2 * other.sites.size() >= N)) continue;
      std::vector<std::pair<Eigen::Vector2i, Eigen::Vector2i>> shared;  // (other's site, comp's site)
      for (std::size_t k = 0; k < other.cand.size(); ++k) {
        const int q = site_of[static_cast<std::size_t>(other.cand[k])];
        if (q >= 0) shared.emplace_back(other.sites[k], comp.sites[static_cast<std::size_t>(q)]);
      }
      if (!labellings_agree(shared, other.sites.size() - shared.size())) {
        res.status = GridStatus::ambiguous;
        res.message = "two lattices label the same dots differently";
        return res;
      }
    }
    const std::vector<LatticeMatch>& matches = complete_matches[0];
    res.lattice_dots = static_cast<int>(N);
    // All matches must be related by a rotation of the lattice (the pattern's symmetry).
    const auto& rotations = pattern.rotations;
    const Eigen::Matrix2i ref_inv = inverse_det1(matches[0].A);
    for (const auto& m : matches) {
      const Eigen::Matrix2i S = m.A * ref_inv;
      if (std::find(rotations.begin(), rotations.end(), S) == rotations.end()) {
        res.status = GridStatus::ambiguous;
        res.message = "the lattice fits the " + name + " grid in ways the image cannot tell apart";
        return res;
      }
    }
    std::unordered_map<std::int64_t, int> cand_at;
    for (std::size_t k = 0; k < comp.sites.size(); ++k)
      cand_at.emplace(site_key(comp.sites[k].x(), comp.sites[k].y()), comp.cand[k]);
    auto candidate_of = [&](const LatticeMatch& m, std::size_t k) {
      const Eigen::Vector2i l = inverse_det1(m.A) * (pattern.coords[k] - m.t);
      const auto it = cand_at.find(site_key(l.x(), l.y()));
      return it == cand_at.end() ? -1 : it->second;
    };
    // Canonical choice: point 0 at the smallest image x + y (ties: smaller y).
    int best = -1;
    double best_sum = 0.0, best_y = 0.0;
    for (std::size_t mi = 0; mi < matches.size(); ++mi) {
      const int c0 = candidate_of(matches[mi], 0);
      if (c0 < 0) continue;
      const Vec2& p = pts[static_cast<std::size_t>(c0)].p;
      const double sum = p.x() + p.y();
      if (best < 0 || sum < best_sum - 1e-9 || (std::abs(sum - best_sum) <= 1e-9 && p.y() < best_y)) {
        best = static_cast<int>(mi);
        best_sum = sum;
        best_y = p.y();
      }
    }
    if (best < 0) {  // cannot happen: the match covers every site
      res.status = GridStatus::ambiguous;
      res.message = "internal: lattice match without a point 0";
      return res;
    }
    res.dot_index.resize(N);
    for (std::size_t k = 0; k < N; ++k) {
      const int c = candidate_of(matches[static_cast<std::size_t>(best)], k);
      if (c < 0) {
        res.dot_index.clear();
        res.status = GridStatus::ambiguous;
        res.message = "internal: lattice match misses a site";
        return res;
      }
      res.dot_index[k] = c;
    }
    res.status = GridStatus::found;
    res.message = "found all " + std::to_string(N) + " dots of the " + name + " grid";
    return res;
  }

  // Partial grids (GridOrderOptions::allow_partial): the largest component, when the grid
  // index of each of its dots is provably unambiguous; otherwise incomplete, with the reason.
  std::string partial_refused;
  if (options.allow_partial && !comps.empty() && comps[largest].sites.size() < N) {
    const Component& L = comps[largest];
    partial_refused = order_partial(L, largest, comps, pts, pattern, &res);
    if (partial_refused.empty()) return res;
  }

  if (comps.empty()) {
    res.status = GridStatus::incomplete;
    res.message = "found no lattice of dots among " + std::to_string(usable) + " candidates, expected " + name;
    return res;
  }
  const Component& L = comps[largest];
  const std::size_t n = L.sites.size();
  std::string extra;
  if (L.duplicate_sites > 0)
    extra = "; " + std::to_string(L.duplicate_sites) + " lattice site" + (L.duplicate_sites > 1 ? "s hold" : " holds") +
            " two candidates";
  if (L.conflicts > 0) extra += "; the lattice's labels are inconsistent";
  if (n < N) {
    res.status = GridStatus::incomplete;
    res.message = "found " + std::to_string(n) + " of " + std::to_string(N) + " dots" + extra;
    if (!partial_refused.empty()) res.message += "; not used as a partial grid: " + partial_refused;
    return res;
  }
  if (L.conflicts > 0) {
    res.status = GridStatus::ambiguous;
    res.message = "found an inconsistent lattice of " + std::to_string(n) + " dots (a dot fits two sites, or a "
                  "step skips one)" + extra;
    return res;
  }
  res.status = GridStatus::size_mismatch;
  const std::string shape = lattice_shape(L.sites, grid);
  if (!shape.empty())
    res.message = "found a lattice of " + shape + " dots, expected " + name + extra;
  else
    res.message = "found a lattice of " + std::to_string(n) + " dots that is not a " + name + " grid (" +
                  std::to_string(N) + " dots)" + extra;
  return res;
}

}  // namespace circlecal
