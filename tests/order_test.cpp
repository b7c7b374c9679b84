// order_grid: candidate dots -> the canonical grid order (or a status that says why not), on
// synthetic candidates projected through distorting cameras and on rendered views.
#include <circlecal/dots.hpp>
#include <circlecal/grid_detect.hpp>
#include <circlecal/synth.hpp>

#include "grid/order_internal.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <map>
#include <numeric>
#include <random>

namespace {

using namespace circlecal;
using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;

CameraIntrinsics make_camera(CameraModel model) {
  CameraIntrinsics c;
  c.model = model;
  c.width = 1280;
  c.height = 960;
  switch (model) {
    case CameraModel::opencv5:  // strong barrel; k2 keeps the mapping monotonic over the image
      c.params = {900.0, 905.0, 641.0, 478.0, -0.40, 0.12, 0.0008, -0.0006, 0.0};
      break;
    case CameraModel::fisheye4:  // ~150 deg diagonal field of view
      c.params = {420.0, 422.0, 640.5, 479.0, 0.05, -0.01, 0.003, -0.0005};
      break;
    default:
      c.model = CameraModel::pinhole;
      c.params = {1000.0, 1000.0, 639.5, 479.5};
      break;
  }
  return c;
}

// radius_frac: dot radius over the nearest-neighbour centre distance.
GridSpec make_grid(GridKind kind, int cols, int rows, double radius_frac) {
  GridSpec g;
  g.kind = kind;
  g.cols = cols;
  g.rows = rows;
  g.spacing_m = 0.02;
  const double nearest = kind == GridKind::asymmetric ? g.spacing_m * std::sqrt(2.0) : g.spacing_m;
  g.radius_m = radius_frac * nearest;
  return g;
}

// Board-frame centre of row i, dot j, also outside the grid (the grid's lattice extended),
// from grid_object_points() of a grid four rows and two dots larger on every side (the row
// parity is kept), so whatever the layout.
Vector3d lattice_point(const GridSpec& g, int i, int j) {
  GridSpec big = g;
  big.cols = g.cols + 4;
  big.rows = g.rows + 8;  // 4 rows on each side (an even number keeps the rows' parity)
  static thread_local GridSpec cached_for;
  static thread_local std::vector<Vector3d> cached;
  if (cached.empty() || cached_for.kind != big.kind || cached_for.cols != big.cols || cached_for.rows != big.rows ||
      cached_for.spacing_m != big.spacing_m) {
    cached = grid_object_points(big);
    cached_for = big;
  }
  const auto at = [&](int r, int c) { return cached[static_cast<std::size_t>(r * big.cols + c)]; };
  return at(i + 4, j + 2) - at(4, 2);
}

// The board offsets to a dot's nearest neighbours (4 or 6).
std::vector<Vector3d> neighbour_offsets(const GridSpec& g) {
  const auto P = order_detail::make_pattern_lattice(g.kind, g.cols, g.rows);
  std::vector<Vector3d> out;
  const Vector2d e1 = P.e1 * g.spacing_m, e2 = P.e2 * g.spacing_m;
  for (const Vector2d& e : {e1, e2, Vector2d(e2 - e1)}) {
    if (P.rotations.size() == 4 && e == e2 - e1) continue;  // square lattice: a diagonal
    out.emplace_back(e.x(), e.y(), 0.0);
    out.emplace_back(-e.x(), -e.y(), 0.0);
  }
  return out;
}

// The image of a board circle: centre, mean radius and moment ellipse of its outline.
bool project_dot(const CameraIntrinsics& cam, const Pose& pose, const Vector3d& c, double radius_m,
                 DotCandidate* out) {
  const auto pc = project(cam, transform(pose, c));
  if (!pc) return false;
  constexpr int kN = 24;
  Vector2d mean = Vector2d::Zero();
  std::vector<Vector2d> q;
  for (int k = 0; k < kN; ++k) {
    const double t = 2.0 * kPi * k / kN;
    const auto p = project(cam, transform(pose, c + radius_m * Vector3d(std::cos(t), std::sin(t), 0.0)));
    if (!p) return false;
    q.push_back(*p);
    mean += *p / kN;
  }
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  double rsum = 0.0;
  for (const auto& p : q) {
    cov += (p - mean) * (p - mean).transpose() / kN;
    rsum += (p - *pc).norm() / kN;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
  out->hint.center_px = *pc;
  out->hint.radius_px = rsum;
  out->ellipse.center_px = *pc;
  out->ellipse.semi_axis_a_px = std::sqrt(2.0 * std::max(0.0, es.eigenvalues()(1)));
  out->ellipse.semi_axis_b_px = std::sqrt(2.0 * std::max(0.0, es.eigenvalues()(0)));
  out->ellipse.angle_rad = std::atan2(es.eigenvectors()(1, 1), es.eigenvectors()(0, 1));
  out->area_px = kPi * out->ellipse.semi_axis_a_px * out->ellipse.semi_axis_b_px;
  return true;
}

struct Scene {
  std::vector<DotCandidate> dots;
  std::vector<int> truth;        // per candidate: grid point, -1 for clutter
  std::vector<Vector2d> center;  // per grid point: exact image centre
  std::vector<double> radius;    // per grid point, px
  std::vector<Vector2d> sites;   // the lattice extended by two rings, image
  std::vector<double> site_spacing;  // per site: the largest distance to its neighbours
  double spacing_ratio = 1.0;    // largest over smallest neighbour distance within the grid
};

bool make_scene(const CameraIntrinsics& cam, const Pose& pose, const GridSpec& g, Scene* s) {
  *s = Scene{};
  const auto obj = grid_object_points(g);
  for (std::size_t k = 0; k < obj.size(); ++k) {
    DotCandidate d;
    if (!project_dot(cam, pose, obj[k], g.radius_m, &d)) return false;
    s->dots.push_back(d);
    s->truth.push_back(static_cast<int>(k));
    s->center.push_back(d.hint.center_px);
    s->radius.push_back(d.hint.radius_px);
  }
  const auto offsets = neighbour_offsets(g);
  double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  for (const auto& X : obj) {
    const auto p = project(cam, transform(pose, X));
    for (const auto& o : offsets) {
      const auto q = project(cam, transform(pose, X + o));
      if (!p || !q) continue;
      lo = std::min(lo, (*q - *p).norm());
      hi = std::max(hi, (*q - *p).norm());
    }
  }
  s->spacing_ratio = hi / lo;
  // Two rings of neighbours: hexagonal rows are half a spacing apart, so 4 rows there.
  const int extra_rows = g.kind == GridKind::hexagonal ? 4 : 2;
  for (int i = -extra_rows; i <= g.rows + extra_rows - 1; ++i) {
    for (int j = -2; j <= g.cols + 1; ++j) {
      const Vector3d X = lattice_point(g, i, j);
      const auto p = project(cam, transform(pose, X));
      if (!p) continue;
      double sp = 0.0;  // the largest neighbour distance: foreshortening and the lens
                        // compress one direction, a dot is a neighbour along the other
      for (const auto& o : offsets) {
        const auto q = project(cam, transform(pose, X + o));
        if (q) sp = std::max(sp, (*q - *p).norm());
      }
      s->sites.push_back(*p);
      s->site_spacing.push_back(sp);
    }
  }
  return true;
}

double median_radius(const Scene& s) {
  std::vector<double> r = s.radius;
  std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
  return r[r.size() / 2];
}

// Clutter: candidates of similar radius anywhere in the image that overlap no grid dot.
// away_from_lattice: also not within 0.6 spacings (the larger, if the lattice is compressed
// along one direction) of any site of the grid's lattice extended by two rings: a dot there
// would look like a grid neighbour, part of a bigger grid.
void add_clutter(Scene* s, const CameraIntrinsics& cam, int count, bool away_from_lattice, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> ux(0.0, cam.width - 1.0), uy(0.0, cam.height - 1.0), ur(0.7, 1.4);
  const double r0 = median_radius(*s);
  // At most 8% of the image covered by clutter (60 dots of radius 50 px would fill it).
  count = std::min(count, static_cast<int>(0.08 * cam.width * cam.height / (kPi * r0 * r0)));
  const std::size_t grid_n = s->center.size();
  for (int added = 0, tries = 0; added < count && tries < 50 * count; ++tries) {
    const double px = ux(rng);
    const double py = uy(rng);
    const Vector2d p(px, py);
    const double r = r0 * ur(rng);
    bool ok = true;
    for (std::size_t k = 0; k < grid_n && ok; ++k) ok = (p - s->center[k]).norm() > r + s->radius[k];
    for (std::size_t k = 0; k < s->dots.size() && ok; ++k)  // clutter does not overlap clutter either
      ok = (p - s->dots[k].hint.center_px).norm() > r + s->dots[k].hint.radius_px;
    if (away_from_lattice)
      for (std::size_t k = 0; k < s->sites.size() && ok; ++k) ok = (p - s->sites[k]).norm() > 0.6 * s->site_spacing[k];
    if (!ok) continue;
    DotCandidate d;
    d.hint.center_px = p;
    d.hint.radius_px = r;
    d.ellipse.center_px = p;
    d.ellipse.semi_axis_a_px = d.ellipse.semi_axis_b_px = r;
    d.area_px = kPi * r * r;
    s->dots.push_back(d);
    s->truth.push_back(-1);
    ++added;
  }
}

// Centres jittered by sigma_px in x and y, radii by 5% (a detector's noise).
void add_jitter(Scene* s, double sigma_px, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, sigma_px), nr(1.0, 0.05);
  for (auto& d : s->dots) {
    const double dx = n(rng);
    const double dy = n(rng);
    d.hint.center_px += Vector2d(dx, dy);
    d.ellipse.center_px = d.hint.center_px;
    d.hint.radius_px *= std::max(0.5, nr(rng));
  }
}

void remove_dots(Scene* s, const std::vector<int>& grid_points) {
  Scene out = *s;
  out.dots.clear();
  out.truth.clear();
  for (std::size_t k = 0; k < s->dots.size(); ++k) {
    if (std::find(grid_points.begin(), grid_points.end(), s->truth[k]) != grid_points.end()) continue;
    out.dots.push_back(s->dots[k]);
    out.truth.push_back(s->truth[k]);
  }
  *s = out;
}

void shuffle(Scene* s, std::mt19937_64& rng) {
  std::vector<std::size_t> perm(s->dots.size());
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), rng);
  Scene out = *s;
  for (std::size_t k = 0; k < perm.size(); ++k) {
    out.dots[k] = s->dots[perm[k]];
    out.truth[k] = s->truth[perm[k]];
  }
  *s = out;
}

// The pattern's rotational symmetries as permutations of the canonical points, from the
// object points alone (a rotation about the centroid by a multiple of 90 deg, or 60 deg for
// hexagonal grids, that maps the point set onto itself). Always holds the identity.
std::vector<std::vector<int>> symmetry_permutations(const GridSpec& g) {
  const auto pts = grid_object_points(g);
  Vector3d c = Vector3d::Zero();
  for (const auto& p : pts) c += p / static_cast<double>(pts.size());
  const int n = g.kind == GridKind::hexagonal ? 6 : 4;
  std::vector<std::vector<int>> out;
  for (int k = 0; k < n; ++k) {
    const double t = 2.0 * kPi * k / n;
    std::vector<int> perm;
    for (const auto& p : pts) {
      const Vector3d d = p - c;
      const Vector3d q = c + Vector3d(std::cos(t) * d.x() - std::sin(t) * d.y(), std::sin(t) * d.x() + std::cos(t) * d.y(), 0);
      int found = -1;
      for (std::size_t m = 0; m < pts.size(); ++m)
        if ((pts[m] - q).norm() < 1e-9) found = static_cast<int>(m);
      if (found < 0) break;
      perm.push_back(found);
    }
    if (perm.size() == pts.size()) out.push_back(perm);
  }
  return out;
}

// A partial order is right when every found point is the truth's up to one and the same
// symmetry of the pattern, and that symmetry is the canonical one: no alternative puts point
// 0 at a smaller image x + y (its candidate's centre where it was found, else its exact
// centre; the ordering predicts a missing point 0 and then decides only with a margin).
bool partial_order_is_right(const GridOrderResult& r, const Scene& s, const std::vector<std::vector<int>>& syms,
                            std::string* why) {
  const std::size_t N = s.center.size();
  if (r.dot_index.size() != N) {
    *why = "dot_index has " + std::to_string(r.dot_index.size()) + " entries";
    return false;
  }
  auto point0_sum = [&](int truth_point) {
    for (std::size_t c = 0; c < s.truth.size(); ++c)
      if (s.truth[c] == truth_point) return s.dots[c].hint.center_px.x() + s.dots[c].hint.center_px.y();
    const Vector2d& p = s.center[static_cast<std::size_t>(truth_point)];
    return p.x() + p.y();
  };
  for (const auto& sym : syms) {
    bool all = true;
    for (std::size_t k = 0; k < N && all; ++k) {
      const int c = r.dot_index[k];
      if (c < 0) continue;
      all = c < static_cast<int>(s.truth.size()) && s.truth[static_cast<std::size_t>(c)] == sym[k];
    }
    if (!all) continue;
    const double chosen = point0_sum(sym[0]);
    for (const auto& other : syms) {
      // The alternative order k -> sym(other(k)) has truth point sym(other(0)) at point 0.
      if (point0_sum(sym[static_cast<std::size_t>(other[0])]) < chosen - 1e-9) {
        *why = "a symmetric alternative has point 0 at a smaller x + y";
        return false;
      }
    }
    return true;
  }
  *why = "the found points are not the truth's up to one symmetry of the pattern";
  return false;
}

// A found order is right when it is the truth up to one of the pattern's symmetries and point
// 0 is, among the symmetric alternatives, the one with the smallest image x + y.
bool order_is_right(const GridOrderResult& r, const Scene& s, const std::vector<std::vector<int>>& syms,
                    std::string* why) {
  const std::size_t N = s.center.size();
  if (r.dot_index.size() != N) {
    *why = "dot_index has " + std::to_string(r.dot_index.size()) + " entries";
    return false;
  }
  std::vector<int> t(N);
  for (std::size_t k = 0; k < N; ++k) {
    const int c = r.dot_index[k];
    if (c < 0 || c >= static_cast<int>(s.truth.size()) || s.truth[static_cast<std::size_t>(c)] < 0) {
      *why = "point " + std::to_string(k) + " is not a grid dot";
      return false;
    }
    t[k] = s.truth[static_cast<std::size_t>(c)];
  }
  if (std::find(syms.begin(), syms.end(), t) == syms.end()) {
    *why = "the order is not the truth up to the pattern's symmetry";
    return false;
  }
  const Vector2d p0 = s.dots[static_cast<std::size_t>(r.dot_index[0])].hint.center_px;
  for (const auto& sym : syms) {
    // The alternative order k -> t(sym(k)) has truth point t(sym(0)) at point 0.
    const int alt = t[static_cast<std::size_t>(sym[0])];
    for (std::size_t c = 0; c < s.truth.size(); ++c) {
      if (s.truth[c] != alt) continue;
      const Vector2d q = s.dots[c].hint.center_px;
      if (q.x() + q.y() < p0.x() + p0.y() - 1e-9) {
        *why = "a symmetric alternative has point 0 at a smaller x + y";
        return false;
      }
    }
  }
  return true;
}

struct Tally {
  int trials = 0, found_right = 0, partial_right = 0, wrong = 0;
  std::map<GridStatus, int> status;
  std::string first_wrong, first_miss;
  double max_ratio_found = 0.0;
  double order_ms = 0.0;
  int missed_moderate = 0;  // not found, spacing ratio at most 3
  void add(const GridOrderResult& r, const Scene& s, const std::vector<std::vector<int>>& syms, const std::string& tag) {
    ++trials;
    if (r.found()) max_ratio_found = std::max(max_ratio_found, s.spacing_ratio);
    if (!r.found() && s.spacing_ratio <= 3.0) ++missed_moderate;
    ++status[r.status];
    if (r.status == GridStatus::partial) {
      std::string why;
      if (partial_order_is_right(r, s, syms, &why)) {
        ++partial_right;
      } else {
        ++wrong;
        if (first_wrong.empty()) first_wrong = tag + ": " + why;
      }
    } else if (r.found()) {
      std::string why;
      if (order_is_right(r, s, syms, &why)) {
        ++found_right;
      } else {
        ++wrong;
        if (first_wrong.empty()) first_wrong = tag + ": " + why;
      }
    } else {
      if (first_miss.empty()) first_miss = tag + ": " + to_string(r.status) + " (" + r.message + ")";
      if (std::getenv("ORDER_VERBOSE"))
        std::cout << "  miss " << tag << ": " << r.message << " (spacing ratio " << s.spacing_ratio << ")\n";
    }
  }
  std::string summary() const {
    std::string out = std::to_string(trials) + " trials (";
    if (order_ms > 0.0) out += "order_grid " + std::to_string(order_ms).substr(0, 6) + " ms in all; ";
    out += "largest spacing ratio found " + std::to_string(max_ratio_found).substr(0, 4) + "):";
    for (const auto& [st, n] : status) out += std::string(" ") + to_string(st) + "=" + std::to_string(n);
    if (!first_wrong.empty()) out += "; first wrong: " + first_wrong;
    if (!first_miss.empty()) out += "; first miss: " + first_miss;
    return out;
  }
};

struct Case {
  GridKind kind;
  int cols, rows;
  double radius_frac;
};

const std::vector<Case>& all_cases() {
  static const std::vector<Case> cases = {
      {GridKind::symmetric, 10, 8, 0.3},   {GridKind::symmetric, 4, 4, 0.35},
      {GridKind::asymmetric, 4, 11, 0.3},  {GridKind::asymmetric, 4, 10, 0.3},
      {GridKind::hexagonal, 14, 24, 1.0 / 2.4},  // gaps of 0.2 diameters
      {GridKind::hexagonal, 5, 6, 0.35},
  };
  return cases;
}

std::string case_name(const Case& c) {
  return std::string(to_string(c.kind)) + ":" + std::to_string(c.cols) + "x" + std::to_string(c.rows);
}

// cos of the angle between the board's +z and the ray to its centre: > 0 when the camera
// sees the board's front (the side the object points are laid out on, x right, y down).
double facing(const Pose& pose, const GridSpec& g) {
  const auto obj = grid_object_points(g);
  Vector3d c = Vector3d::Zero();
  for (const auto& p : obj) c += p / static_cast<double>(obj.size());
  const Vector3d ray = transform(pose, c).normalized();
  const Vector3d n = rotation_matrix(pose.rotation_rad) * Vector3d::UnitZ();
  return n.dot(ray);
}


constexpr double kMinFacing = 0.342;  // cos 70 deg
constexpr double kMinRadiusPx = 3.0;  // as find_dot_candidates' default: smaller dots are not found

// Poses from sample_board_poses whose board faces the camera at most 70 deg off the line of
// sight (the tilt is against the optical axis: off-axis, under a fisheye lens, the board can
// be seen edge-on or even from behind, and then its image is mirrored).
std::vector<Pose> sampled_poses(const CameraIntrinsics& cam, const GridSpec& g, int count, double max_tilt_deg,
                                std::uint64_t seed, double min_fill = 0.25, double max_fill = 0.7) {
  PoseSamplingOptions po;
  po.count = 2 * count;
  po.max_tilt_deg = max_tilt_deg;
  po.seed = seed;
  po.min_fill = min_fill;
  po.max_fill = max_fill;
  std::vector<Pose> out;
  for (const Pose& p : sample_board_poses(cam, g, po))
    if (facing(p, g) > kMinFacing && static_cast<int>(out.size()) < count) out.push_back(p);
  return out;
}

// The same distribution as sample_board_poses (tilt uniform in [0, max] about a random axis,
// roll uniform in 360 deg, a random fill of the image and a random place in it) from the dot
// centres and radii alone, ~100x faster than exact outlines: synthetic candidates need no
// exact margins. Dots stay margin_px inside the image; the board faces the camera.
// Also every dot's mean radius is at least kMinRadiusPx.
std::vector<Pose> fast_poses(const CameraIntrinsics& cam, const GridSpec& g, int count, double max_tilt_deg,
                             std::uint64_t seed, double min_fill = 0.25, double max_fill = 0.7,
                             double margin_px = 4.0) {
  const auto obj = grid_object_points(g);
  Vector3d lo = obj[0], hi = obj[0];
  for (const auto& p : obj) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Vector3d center = 0.5 * (lo + hi);
  const double size_m = std::max(hi.x() - lo.x(), hi.y() - lo.y()) + 2.0 * g.radius_m;
  const double W = cam.width, H = cam.height, f = cam.params[0];
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Pose> out;
  struct Box {
    bool ok = false;
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    double min_r = 1e300;
  };
  auto box = [&](const Pose& pose) {
    Box b;
    for (const auto& X : obj) {
      const auto p = project(cam, transform(pose, X));
      const auto q = project(cam, transform(pose, X + Vector3d(g.radius_m, 0, 0)));
      const auto q2 = project(cam, transform(pose, X + Vector3d(0, g.radius_m, 0)));
      if (!p || !q || !q2) return Box{};
      const double r = std::max((*q - *p).norm(), (*q2 - *p).norm());
      b.min_r = std::min(b.min_r, 0.5 * ((*q - *p).norm() + (*q2 - *p).norm()));
      b.x0 = std::min(b.x0, p->x() - r);
      b.x1 = std::max(b.x1, p->x() + r);
      b.y0 = std::min(b.y0, p->y() - r);
      b.y1 = std::max(b.y1, p->y() + r);
    }
    b.ok = true;
    return b;
  };
  for (int attempt = 0; attempt < 200 * count && static_cast<int>(out.size()) < count; ++attempt) {
    const double tilt = unit(rng) * max_tilt_deg * kPi / 180.0, psi = unit(rng) * 2.0 * kPi;
    const double roll = (2.0 * unit(rng) - 1.0) * kPi;
    const double fill = min_fill + unit(rng) * (max_fill - min_fill);
    const double ux = unit(rng), uy = unit(rng);
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(tilt, Vector3d(std::cos(psi), std::sin(psi), 0.0)) *
                               Eigen::AngleAxisd(roll, Vector3d::UnitZ()))
                                  .toRotationMatrix();
    const Eigen::AngleAxisd aa(R);
    Pose pose;
    pose.rotation_rad = aa.angle() * aa.axis();
    Vector3d at(0.0, 0.0, f * size_m / (fill * W));
    auto place = [&] { pose.translation_m = at - R * center; };
    place();
    Box b;
    for (int it = 0; it < 3; ++it) {
      b = box(pose);
      if (!b.ok) break;
      at.z() *= std::max((b.x1 - b.x0) / W, (b.y1 - b.y0) / H) / fill;
      place();
    }
    b = box(pose);
    if (!b.ok) continue;
    const double slack_x = W - 2 * margin_px - (b.x1 - b.x0), slack_y = H - 2 * margin_px - (b.y1 - b.y0);
    if (slack_x < 0 || slack_y < 0) continue;
    const double tx = margin_px + ux * slack_x, ty = margin_px + uy * slack_y;
    for (int it = 0; it < 5 && b.ok; ++it) {
      at.x() += (tx - b.x0) * at.z() / f;
      at.y() += (ty - b.y0) * at.z() / f;
      place();
      b = box(pose);
    }
    if (!b.ok || b.x0 < margin_px - 0.5 || b.y0 < margin_px - 0.5 || b.x1 > W - margin_px || b.y1 > H - margin_px)
      continue;
    if (facing(pose, g) <= kMinFacing || b.min_r < kMinRadiusPx) continue;
    out.push_back(pose);
  }
  return out;
}

const std::vector<CameraModel> kModels = {CameraModel::pinhole, CameraModel::opencv5, CameraModel::fisheye4};

// Fill of the image by the grid: the fisheye's field of view is ~150 deg, so a board filling
// 70% of it would be a few board widths from the lens (and at 60 deg tilt its near side over
// five times larger than its far side); calibration views are farther away.
std::vector<Pose> trial_poses(CameraModel model, const GridSpec& g, int count, std::uint64_t seed,
                              double max_tilt_deg = 60.0) {
  const CameraIntrinsics cam = make_camera(model);
  if (model == CameraModel::fisheye4) return fast_poses(cam, g, count, max_tilt_deg, seed, 0.2, 0.5);
  return fast_poses(cam, g, count, max_tilt_deg, seed, 0.25, 0.7);
}

// View v of the complete-grid trials: jitter on odd views, clutter on views 2 and 3 mod 4.
Scene complete_scene(const CameraIntrinsics& cam, const Pose& pose, const GridSpec& g, int v, std::uint64_t salt) {
  std::mt19937_64 rng(salt * 1000003 + static_cast<std::uint64_t>(v));
  Scene s;
  make_scene(cam, pose, g, &s);
  if (v % 4 == 1 || v % 4 == 3) add_jitter(&s, 0.3, rng);
  if (v % 4 >= 2) add_clutter(&s, cam, 60, /*away_from_lattice=*/true, rng);
  shuffle(&s, rng);
  return s;
}

// ORDER_SEED (environment, default 0) shifts every random trial's seed, to run the random
// trials on other data: ORDER_SEED=7 build/tests/circlecal_tests --gtest_filter='OrderGrid.*'.
std::uint64_t seed_offset() {
  static const std::uint64_t offset = std::getenv("ORDER_SEED") ? std::strtoull(std::getenv("ORDER_SEED"), nullptr, 10) : 0;
  return offset;
}

std::uint64_t salt_of(const Case& c, CameraModel model) {
  return static_cast<std::uint64_t>(c.cols * 131 + c.rows * 7 + static_cast<int>(c.kind) * 10007 +
                                    static_cast<int>(model) * 1000003) +
         seed_offset() * 7919;
}

// Complete grids only (GridOrderOptions::allow_partial off).
GridOrderOptions strict_options() {
  GridOrderOptions o;
  o.allow_partial = false;
  return o;
}

}  // namespace

// ---------------------------------------------------------------------------------------

TEST(OrderGrid, StatusNamesAndOptions) {
  EXPECT_STREQ(to_string(GridStatus::found), "found");
  EXPECT_STREQ(to_string(GridStatus::no_dots), "no_dots");
  EXPECT_STREQ(to_string(GridStatus::incomplete), "incomplete");
  EXPECT_STREQ(to_string(GridStatus::size_mismatch), "size_mismatch");
  EXPECT_STREQ(to_string(GridStatus::ambiguous), "ambiguous");
  EXPECT_STREQ(to_string(GridStatus::invalid_input), "invalid_input");
  std::string why;
  EXPECT_TRUE(GridOrderOptions{}.IsValid(&why)) << why;
  GridOrderOptions o;
  o.max_prediction_error = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  o.max_prediction_error = 0.6;
  EXPECT_FALSE(o.IsValid(&why));
  o = GridOrderOptions{};
  o.max_radius_ratio = 0.9;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_FALSE(why.empty());
  DotCandidate d;
  d.hint.radius_px = 5;
  const auto r = order_grid({d}, make_grid(GridKind::symmetric, 4, 4, 0.3), o);
  EXPECT_EQ(r.status, GridStatus::invalid_input);
  EXPECT_FALSE(r.message.empty());
}

TEST(OrderGrid, NoDotsInvalidGridAndTinyGrids) {
  const GridSpec g = make_grid(GridKind::symmetric, 4, 4, 0.3);
  EXPECT_EQ(order_grid({}, g).status, GridStatus::no_dots);
  GridSpec bad = g;
  bad.cols = 1;
  EXPECT_EQ(order_grid({}, bad).status, GridStatus::invalid_input);
  // Spacing and radius are not needed; rows run along x here, so the order is plain.
  GridSpec bare;
  bare.cols = 3;
  bare.rows = 2;
  std::vector<DotCandidate> dots;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j) {
      DotCandidate d;
      d.hint.center_px = Vector2d(100 + 30 * j, 50 + 30 * i);
      d.hint.radius_px = 8;
      dots.push_back(d);
    }
  auto r = order_grid(dots, bare);
  ASSERT_TRUE(r.found()) << r.message;
  EXPECT_EQ(r.dot_index, (std::vector<int>{0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(r.lattice_dots, 6);
  // One dot only: no lattice.
  r = order_grid({dots[0]}, bare);
  EXPECT_EQ(r.status, GridStatus::incomplete) << r.message;
  // Non-finite candidates are skipped, never ordered.
  dots.push_back(dots[0]);
  dots.back().hint.center_px.x() = std::numeric_limits<double>::quiet_NaN();
  r = order_grid(dots, bare);
  ASSERT_TRUE(r.found()) << r.message;
  EXPECT_EQ(r.dot_index, (std::vector<int>{0, 1, 2, 3, 4, 5}));
}

TEST(OrderGrid, PatternLatticeAndSymmetries) {
  using namespace order_detail;
  // The lattice coordinates reproduce the object points through a basis of two nearest-
  // neighbour vectors, 90 deg (4 rotations) or 60 deg (6) apart, counter-clockwise.
  for (const Case& c : all_cases()) {
    const GridSpec g = make_grid(c.kind, c.cols, c.rows, c.radius_frac);
    const auto obj = grid_object_points(g);
    const PatternLattice P = make_pattern_lattice(g.kind, g.cols, g.rows);
    ASSERT_TRUE(P.ok) << case_name(c);
    const double s = g.spacing_m;
    const double nearest = c.kind == GridKind::asymmetric ? s * std::sqrt(2.0) : s;
    const Vector2d e1 = P.e1 * s, e2 = P.e2 * s;
    EXPECT_NEAR(e1.norm(), nearest, 1e-12);
    EXPECT_NEAR(e2.norm(), nearest, 1e-12);
    const double cosine = e1.dot(e2) / (e1.norm() * e2.norm());
    EXPECT_NEAR(cosine, c.kind == GridKind::hexagonal ? 0.5 : 0.0, 1e-9) << case_name(c);
    EXPECT_EQ(P.rotations.size(), c.kind == GridKind::hexagonal ? 6u : 4u);
    EXPECT_GT(e1.x() * e2.y() - e1.y() * e2.x(), 0.0);  // orientation-preserving basis
    for (std::size_t k = 0; k < obj.size(); ++k) {
      const Vector2d q = obj[0].head<2>() + P.coords[k].x() * e1 + P.coords[k].y() * e2;
      EXPECT_NEAR((q - obj[k].head<2>()).norm(), 0.0, 1e-12) << case_name(c) << " point " << k;
    }
    // No two object points closer than the basis vectors.
    for (std::size_t a = 0; a < obj.size() && a < 40; ++a)
      for (std::size_t b = a + 1; b < obj.size(); ++b) EXPECT_GE((obj[a] - obj[b]).norm(), nearest - 1e-12);
  }
  EXPECT_EQ(symmetry_permutations(make_grid(GridKind::symmetric, 10, 8, 0.3)).size(), 2u);
  EXPECT_EQ(symmetry_permutations(make_grid(GridKind::symmetric, 4, 4, 0.3)).size(), 4u);
  EXPECT_EQ(symmetry_permutations(make_grid(GridKind::asymmetric, 4, 11, 0.3)).size(), 1u);
  EXPECT_EQ(symmetry_permutations(make_grid(GridKind::asymmetric, 4, 10, 0.3)).size(), 2u);
  EXPECT_EQ(symmetry_permutations(make_grid(GridKind::hexagonal, 14, 24, 0.3)).size(), 2u);
  EXPECT_EQ(symmetry_permutations(make_grid(GridKind::hexagonal, 5, 5, 0.3)).size(), 1u);
  // A pattern's integer self-maps are its rotational symmetries and nothing else (no shear
  // or 90-degree map of a hexagonal set), for every size up to 9x9 except the 2x2 sets of
  // the asymmetric and hexagonal kinds: zigzag chains, which an affine map can flip
  // (DegenerateGridsAreNotFound).
  for (GridKind kind : {GridKind::symmetric, GridKind::asymmetric, GridKind::hexagonal})
    for (int cols = 2; cols <= 9; ++cols)
      for (int rows = 2; rows <= 9; ++rows) {
        const GridSpec g = make_grid(kind, cols, rows, 0.3);
        const PatternLattice P = make_pattern_lattice(kind, cols, rows);
        const std::size_t self = match_lattice(P.coords, P).size(), syms = symmetry_permutations(g).size();
        if (kind != GridKind::symmetric && cols == 2 && rows == 2)
          EXPECT_EQ(self, 2 * syms) << to_string(kind) << " 2x2";
        else
          EXPECT_EQ(self, syms) << to_string(kind) << " " << cols << "x" << rows;
      }
}

TEST(OrderGrid, DegenerateGridsAreNotFound) {
  // asymmetric:2x2 and hexagonal:2x2 are zigzag chains (each dot has one or two nearest
  // neighbours, all on one side), not lattice patches: nothing in the image orients them.
  const CameraIntrinsics cam = make_camera(CameraModel::pinhole);
  for (GridKind kind : {GridKind::hexagonal, GridKind::asymmetric}) {
    const GridSpec g = make_grid(kind, 2, 2, 0.3);
    Pose pose;
    pose.rotation_rad = Vector3d(0.2, -0.1, 0.4);
    pose.translation_m = Vector3d(-0.01, -0.01, 0.3);
    Scene s;
    ASSERT_TRUE(make_scene(cam, pose, g, &s));
    const auto r = order_grid(s.dots, g);
    EXPECT_FALSE(r.found()) << to_string(kind) << ": " << r.message;
    EXPECT_NE(r.status, GridStatus::no_dots) << to_string(kind);
  }
}

TEST(OrderGrid, CompleteGridsAreFoundInTheCanonicalOrder) {
  // 6 grids x 3 cameras x 70 views, tilt up to 60 deg, any roll; a quarter each clean, with
  // 0.3 px (and 5% radius) jitter, with clutter, with both.
  const int kViews = 70;
  for (const Case& c : all_cases()) {
    const GridSpec g = make_grid(c.kind, c.cols, c.rows, c.radius_frac);
    const auto syms = symmetry_permutations(g);
    Tally tally;
    for (CameraModel model : kModels) {
      const CameraIntrinsics cam = make_camera(model);
      const auto poses = trial_poses(model, g, kViews, salt_of(c, model));
      EXPECT_EQ(poses.size(), static_cast<std::size_t>(kViews)) << case_name(c);
      for (std::size_t v = 0; v < poses.size(); ++v) {
        const Scene s = complete_scene(cam, poses[v], g, static_cast<int>(v), salt_of(c, model));
        const auto t0 = std::chrono::steady_clock::now();
        const auto r = order_grid(s.dots, g);
        tally.order_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        tally.add(r, s, syms, std::string(to_string(model)) + " view " + std::to_string(v));
      }
    }
    std::cout << case_name(c) << ": " << tally.summary() << "\n";
    EXPECT_EQ(tally.wrong, 0) << case_name(c) << ": " << tally.summary();
    // Every view whose dot spacing varies up to 3x over the grid (both axes, all dots); of
    // the rest (a 4x4 grid a few board widths from a fisheye lens, its near side 5x its far
    // side), nearly all.
    EXPECT_EQ(tally.missed_moderate, 0) << case_name(c) << ": " << tally.summary();
    EXPECT_GE(tally.found_right, tally.trials * 98 / 100) << case_name(c) << ": " << tally.summary();
  }
}

TEST(OrderGrid, SampledBoardPosesAreFound) {
  // The library's own pose sampler (exact outlines in frame), fewer views: it is slower.
  for (const Case& c : all_cases()) {
    if (c.cols * c.rows > 100) continue;
    const GridSpec g = make_grid(c.kind, c.cols, c.rows, c.radius_frac);
    const auto syms = symmetry_permutations(g);
    Tally tally;
    for (CameraModel model : {CameraModel::pinhole, CameraModel::opencv5}) {
      const CameraIntrinsics cam = make_camera(model);
      const auto poses = sampled_poses(cam, g, 8, 60.0, 77);
      for (std::size_t v = 0; v < poses.size(); ++v) {
        const Scene s = complete_scene(cam, poses[v], g, static_cast<int>(v), 99);
        tally.add(order_grid(s.dots, g), s, syms, std::string(to_string(model)) + " view " + std::to_string(v));
      }
    }
    EXPECT_GE(tally.trials, 12) << case_name(c);
    EXPECT_EQ(tally.wrong, 0) << case_name(c) << ": " << tally.summary();
    EXPECT_EQ(tally.found_right, tally.trials) << case_name(c) << ": " << tally.summary();
  }
}

TEST(OrderGrid, CanonicalChoiceIsTheSameRuleInEveryView) {
  // A square grid (90 deg symmetry) and a symmetric one (180 deg), fronto-parallel, rolled in
  // 5 deg steps through a full turn: point 0 is always the symmetric alternative with the
  // smallest x + y (order_is_right checks that), and it moves to another physical dot only
  // where the alternatives swap places in x + y.
  const CameraIntrinsics cam = make_camera(CameraModel::pinhole);
  for (const auto& [cols, rows] : {std::pair<int, int>{4, 4}, std::pair<int, int>{10, 8}}) {
    const GridSpec g = make_grid(GridKind::symmetric, cols, rows, 0.3);
    const auto syms = symmetry_permutations(g);
    const auto obj = grid_object_points(g);
    Vector3d center = Vector3d::Zero();
    for (const auto& p : obj) center += p / static_cast<double>(obj.size());
    int changes = 0, previous = -1;
    Tally tally;
    for (int deg = 0; deg < 360; deg += 5) {
      Pose pose;
      pose.rotation_rad = Vector3d(0, 0, deg * kPi / 180.0 + 0.01);
      pose.translation_m = Vector3d(0, 0, 0.6) - rotation_matrix(pose.rotation_rad) * center;
      Scene s;
      ASSERT_TRUE(make_scene(cam, pose, g, &s));
      const auto r = order_grid(s.dots, g);
      tally.add(r, s, syms, std::to_string(deg) + " deg");
      if (!r.found()) continue;
      const int first = s.truth[static_cast<std::size_t>(r.dot_index[0])];
      if (previous >= 0 && first != previous) ++changes;
      previous = first;
    }
    EXPECT_EQ(tally.found_right, tally.trials) << tally.summary();
    // Over a full turn the corner with the smallest x + y changes once per symmetry step.
    EXPECT_EQ(changes, static_cast<int>(syms.size())) << cols << "x" << rows;
  }
}

TEST(OrderGrid, MissingDotsGiveIncomplete) {
  for (const Case& c : all_cases()) {
    const GridSpec g = make_grid(c.kind, c.cols, c.rows, c.radius_frac);
    Tally tally;
    int incomplete = 0, counted = 0, clutter_incomplete = 0, clutter_views = 0;
    for (CameraModel model : kModels) {
      const CameraIntrinsics cam = make_camera(model);
      const auto poses = trial_poses(model, g, 16, salt_of(c, model) + 1);
      for (std::size_t v = 0; v < poses.size(); ++v) {
        std::mt19937_64 rng(v * 31 + static_cast<std::uint64_t>(model));
        Scene s = complete_scene(cam, poses[v], g, static_cast<int>(v), salt_of(c, model) + 1);
        std::vector<int> gone;
        const int n_gone = 1 + static_cast<int>(v % 3);
        while (static_cast<int>(gone.size()) < n_gone) {
          const int k = static_cast<int>(rng() % static_cast<std::uint64_t>(g.num_points()));
          if (std::find(gone.begin(), gone.end(), k) == gone.end()) gone.push_back(k);
        }
        remove_dots(&s, gone);
        const auto r = order_grid(s.dots, g, strict_options());
        tally.add(r, s, symmetry_permutations(g), "view " + std::to_string(v));
        // Without clutter: "found n of N dots"; clutter can extend the lattice (views 2, 3 mod 4).
        const bool clutter = v % 4 >= 2;
        const bool said = r.message.find("of " + std::to_string(g.num_points()) + " dots") != std::string::npos;
        incomplete += r.status == GridStatus::incomplete || clutter ? 1 : 0;
        counted += said || clutter ? 1 : 0;
        clutter_incomplete += clutter && r.status == GridStatus::incomplete ? 1 : 0;
        clutter_views += clutter ? 1 : 0;
      }
    }
    EXPECT_EQ(tally.found_right + tally.wrong, 0) << case_name(c) << ": " << tally.summary();
    EXPECT_EQ(incomplete, tally.trials) << case_name(c) << ": " << tally.summary();
    EXPECT_EQ(counted, tally.trials) << case_name(c);
    EXPECT_GE(clutter_incomplete, clutter_views * 8 / 10) << case_name(c) << ": " << tally.summary();
  }
}

TEST(OrderGrid, GridCutByTheImageBorderGivesIncomplete) {
  // The image border: every dot beyond a random straight line through the grid is gone. As
  // in the complete trials, a quarter of the views each clean, jittered, with clutter, both.
  for (const Case& c : all_cases()) {
    const GridSpec g = make_grid(c.kind, c.cols, c.rows, c.radius_frac);
    Tally tally;
    int incomplete = 0;
    for (CameraModel model : kModels) {
      const CameraIntrinsics cam = make_camera(model);
      const auto poses = trial_poses(model, g, 16, salt_of(c, model) + 2);
      for (std::size_t v = 0; v < poses.size(); ++v) {
        std::mt19937_64 rng(v * 17 + 5);
        Scene s = complete_scene(cam, poses[v], g, static_cast<int>(v), salt_of(c, model) + 2);
        const double a = std::uniform_real_distribution<double>(0, 2 * kPi)(rng);
        const Vector2d n(std::cos(a), std::sin(a));
        std::vector<double> proj;
        for (const auto& p : s.center) proj.push_back(n.dot(p));
        std::sort(proj.begin(), proj.end());
        // Keep between 10% and 90% of the dots.
        const double cut = proj[proj.size() / 10 + rng() % (proj.size() * 8 / 10)];
        std::vector<int> gone;
        for (std::size_t k = 0; k < s.center.size(); ++k)
          if (n.dot(s.center[k]) > cut) gone.push_back(static_cast<int>(k));
        remove_dots(&s, gone);
        const auto r = order_grid(s.dots, g, strict_options());
        tally.add(r, s, symmetry_permutations(g), "view " + std::to_string(v));
        // Without clutter the largest lattice is a part of the grid; clutter can extend it.
        const bool clutter = v % 4 >= 2;
        // (or leave it inconsistent: ambiguous, a refusal as well).
        incomplete += r.status == GridStatus::incomplete ||
                              (clutter && (r.status == GridStatus::size_mismatch || r.status == GridStatus::ambiguous))
                          ? 1
                          : 0;
      }
    }
    EXPECT_EQ(tally.found_right + tally.wrong, 0) << case_name(c) << ": " << tally.summary();
    EXPECT_EQ(incomplete, tally.trials) << case_name(c) << ": " << tally.summary();
  }
}

// Partial grids (allow_partial, the default) on 10,000+ trials: every kind, three lenses,
// tilts to 60 deg, dots removed at random, by a border of the image, in a corner, and the
// smallest ones (the periphery of a wide lens), with jitter and clutter. A partial result
// must have every found dot at its true index (up to the pattern's symmetry, resolved by
// the canonical rule): zero misorders. Prints the acceptance rate per way of removing dots.
TEST(OrderGrid, PartialGridsAreNeverMisordered) {
  const int kPoses = 30, kVariants = 20;
  const char* kWays[] = {"one dot", "5% at random", "20% at random", "half at random", "border cut",
                         "corner", "smallest 10%", "border cut + 5%"};
  constexpr int kNumWays = 8;
  int trials = 0, wrong = 0, accepted = 0;
  std::array<int, kNumWays> way_trials{}, way_accepted{};
  std::string first_wrong;
  const auto t0 = std::chrono::steady_clock::now();
  for (const Case& c : all_cases()) {
    const GridSpec g = make_grid(c.kind, c.cols, c.rows, c.radius_frac);
    const auto syms = symmetry_permutations(g);
    for (CameraModel model : kModels) {
      const CameraIntrinsics cam = make_camera(model);
      const auto poses = trial_poses(model, g, kPoses, salt_of(c, model) + 5);
      for (std::size_t v = 0; v < poses.size(); ++v) {
        Scene base;
        make_scene(cam, poses[v], g, &base);
        for (int variant = 0; variant < kVariants; ++variant) {
          std::mt19937_64 rng(salt_of(c, model) * 31 + v * 1009 + static_cast<std::uint64_t>(variant));
          std::uniform_real_distribution<double> unit(0.0, 1.0);
          Scene s = base;
          const int way = variant % kNumWays;
          const std::size_t N = s.center.size();
          std::vector<int> gone;
          auto random_fraction = [&](double f) {
            for (std::size_t k = 0; k < N; ++k)
              if (unit(rng) < f) gone.push_back(static_cast<int>(k));
          };
          auto border_cut = [&] {
            const double a = unit(rng) * 2.0 * kPi;
            const Vector2d n(std::cos(a), std::sin(a));
            std::vector<double> proj;
            for (const auto& p : s.center) proj.push_back(n.dot(p));
            std::sort(proj.begin(), proj.end());
            const double cut = proj[N / 2 + static_cast<std::size_t>(unit(rng) * 0.45 * N)];  // keep 50-95%
            for (std::size_t k = 0; k < N; ++k)
              if (n.dot(s.center[k]) > cut) gone.push_back(static_cast<int>(k));
          };
          if (way == 0) gone.push_back(static_cast<int>(rng() % N));
          if (way == 1) random_fraction(0.05);
          if (way == 2) random_fraction(0.2);
          if (way == 3) random_fraction(0.5);
          if (way == 4) border_cut();
          if (way == 5) {  // the dots nearest one of the grid's corners (in the image)
            const int corners[4] = {0, g.cols - 1, g.num_points() - g.cols, g.num_points() - 1};
            const Vector2d corner = s.center[static_cast<std::size_t>(corners[rng() % 4])];
            std::vector<double> d;
            for (const auto& p : s.center) d.push_back((p - corner).norm());
            std::vector<double> sorted = d;
            std::sort(sorted.begin(), sorted.end());
            const double r = sorted[1 + static_cast<std::size_t>(unit(rng) * 0.15 * N)];
            for (std::size_t k = 0; k < N; ++k)
              if (d[k] <= r) gone.push_back(static_cast<int>(k));
          }
          if (way == 6) {
            std::vector<double> sorted = s.radius;
            std::sort(sorted.begin(), sorted.end());
            const double r = sorted[N / 10];
            for (std::size_t k = 0; k < N; ++k)
              if (s.radius[k] <= r) gone.push_back(static_cast<int>(k));
          }
          if (way == 7) {
            border_cut();
            random_fraction(0.05);
          }
          std::sort(gone.begin(), gone.end());
          gone.erase(std::unique(gone.begin(), gone.end()), gone.end());
          if (gone.empty()) gone.push_back(static_cast<int>(rng() % N));
          remove_dots(&s, gone);
          if (variant % 2 == 1) add_jitter(&s, 0.3, rng);
          if (variant % 5 == 4) add_clutter(&s, cam, 40, /*away_from_lattice=*/false, rng);
          shuffle(&s, rng);
          const GridOrderResult r = order_grid(s.dots, g);
          ++trials;
          ++way_trials[static_cast<std::size_t>(way)];
          EXPECT_NE(r.status, GridStatus::found) << "dots were removed";
          if (r.status != GridStatus::partial) continue;
          ++accepted;
          ++way_accepted[static_cast<std::size_t>(way)];
          std::string why;
          if (!partial_order_is_right(r, s, syms, &why)) {
            ++wrong;
            if (std::getenv("ORDER_VERBOSE"))
              std::cout << "  wrong: " << case_name(c) << " " << to_string(model) << " v" << v << " variant " << variant
                        << ": " << why << " (" << r.message << ")\n";
            if (first_wrong.empty())
              first_wrong = case_name(c) + " " + to_string(model) + " view " + std::to_string(v) + " variant " +
                            std::to_string(variant) + ": " + why;
          }
          int present = 0;
          for (int k : r.dot_index) present += k >= 0 ? 1 : 0;
          EXPECT_LE(present, static_cast<int>(N - gone.size())) << "a partial grid holds at most the dots left";
          EXPECT_EQ(present, r.lattice_dots);
        }
      }
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "partial grids: " << trials << " trials, " << accepted << " accepted ("
            << 100.0 * accepted / std::max(trials, 1) << "%), " << wrong << " misordered, " << seconds << " s\n";
  for (int w = 0; w < kNumWays; ++w)
    std::cout << "  " << kWays[w] << ": " << way_accepted[static_cast<std::size_t>(w)] << " of "
              << way_trials[static_cast<std::size_t>(w)] << " accepted\n";
  EXPECT_GE(trials, 10000);
  EXPECT_EQ(wrong, 0) << first_wrong;
  // The partial path is worth having: most grids missing one dot are used.
  EXPECT_GE(way_accepted[0], way_trials[0] * 8 / 10);
}

TEST(OrderGrid, DuplicatedDotsAreNeverPickedSilently) {
  // OpenCV #4775: the same dot twice. The site is ambiguous: the grid is not found, and the
  // message says why.
  for (const Case& c : all_cases()) {
    const GridSpec g = make_grid(c.kind, c.cols, c.rows, c.radius_frac);
    Tally tally;
    int said = 0;
    for (CameraModel model : kModels) {
      const CameraIntrinsics cam = make_camera(model);
      const auto poses = trial_poses(model, g, 15, salt_of(c, model) + 3);
      for (std::size_t v = 0; v < poses.size(); ++v) {
        std::mt19937_64 rng(v * 13 + 1);
        Scene s = complete_scene(cam, poses[v], g, static_cast<int>(v), salt_of(c, model) + 3);
        const int copies = 1 + static_cast<int>(v % 2);
        for (int k = 0; k < copies; ++k) {
          std::size_t i = 0;
          do i = rng() % s.dots.size();
          while (s.truth[i] < 0);
          DotCandidate d = s.dots[i];
          const double off = 0.1 + 0.4 * std::uniform_real_distribution<double>(0, 1)(rng);
          d.hint.center_px += Vector2d(off, -0.5 * off);
          s.dots.push_back(d);
          s.truth.push_back(s.truth[i]);  // the same grid point: either copy is "right"
        }
        shuffle(&s, rng);
        const auto r = order_grid(s.dots, g);
        tally.add(r, s, symmetry_permutations(g), "view " + std::to_string(v));
        said += r.message.find("two candidates") != std::string::npos ? 1 : 0;
      }
    }
    EXPECT_EQ(tally.found_right + tally.wrong, 0) << case_name(c) << ": " << tally.summary();
    EXPECT_EQ(said, tally.trials) << case_name(c) << ": " << tally.summary();
  }
}

TEST(OrderGrid, LargerOrOtherShapedLatticeGivesSizeMismatch) {
  struct M {
    GridSpec board, spec;
    std::string shape, shape_rotated;  // expected in the message (a square spec: either)
  };
  const std::vector<M> cases = {
      {make_grid(GridKind::symmetric, 12, 9, 0.3), make_grid(GridKind::symmetric, 10, 8, 0.3), "12x9", ""},
      {make_grid(GridKind::symmetric, 20, 4, 0.3), make_grid(GridKind::symmetric, 10, 8, 0.3), "20x4", ""},
      {make_grid(GridKind::symmetric, 5, 4, 0.3), make_grid(GridKind::symmetric, 4, 4, 0.35), "5x4", "4x5"},
      {make_grid(GridKind::asymmetric, 4, 12, 0.3), make_grid(GridKind::asymmetric, 4, 11, 0.3), "4x12", ""},
      {make_grid(GridKind::hexagonal, 16, 26, 1 / 2.4), make_grid(GridKind::hexagonal, 14, 24, 1 / 2.4), "16x26", ""},
      {make_grid(GridKind::hexagonal, 6, 5, 0.35), make_grid(GridKind::hexagonal, 5, 6, 0.35), "6x5", ""},
  };
  for (const M& m : cases) {
    int mismatch = 0, named = 0, trials = 0;
    for (CameraModel model : kModels) {
      const CameraIntrinsics cam = make_camera(model);
      for (const Pose& pose : trial_poses(model, m.board, 10, 4242, 45.0)) {
        Scene s;
        ASSERT_TRUE(make_scene(cam, pose, m.board, &s));
        const auto r = order_grid(s.dots, m.spec);
        ++trials;
        EXPECT_FALSE(r.found()) << m.shape;
        mismatch += r.status == GridStatus::size_mismatch ? 1 : 0;
        named += r.message.find(m.shape) != std::string::npos ||
                         (!m.shape_rotated.empty() && r.message.find(m.shape_rotated) != std::string::npos)
                     ? 1
                     : 0;
      }
    }
    EXPECT_EQ(mismatch, trials) << m.shape;
    EXPECT_EQ(named, trials) << m.shape;
  }
}

TEST(OrderGrid, TwoCompleteGridsAreAmbiguous) {
  const CameraIntrinsics cam = make_camera(CameraModel::pinhole);
  for (const Case& c : all_cases()) {
    if (c.cols * c.rows > 100) continue;
    const GridSpec g = make_grid(c.kind, c.cols, c.rows, c.radius_frac);
    const auto obj = grid_object_points(g);
    Vector3d center = Vector3d::Zero();
    double width = 0.0;
    for (const auto& p : obj) {
      center += p / static_cast<double>(obj.size());
      width = std::max(width, p.x());
    }
    Scene both;
    for (int side = 0; side < 2; ++side) {
      Pose pose;
      pose.rotation_rad = Vector3d(0.1, side ? 0.3 : -0.3, side ? 0.5 : 2.0);
      const double z = 0.5 + width * 4.0;
      pose.translation_m = Vector3d((side ? 0.7 : -0.7) * width * 1.6, 0.0, z) - rotation_matrix(pose.rotation_rad) * center;
      Scene s;
      ASSERT_TRUE(make_scene(cam, pose, g, &s));
      both.dots.insert(both.dots.end(), s.dots.begin(), s.dots.end());
    }
    const auto r = order_grid(both.dots, g);
    EXPECT_EQ(r.status, GridStatus::ambiguous) << case_name(c) << ": " << r.message;
    // Either one alone is found.
    std::vector<DotCandidate> one(both.dots.begin(), both.dots.begin() + static_cast<long>(obj.size()));
    EXPECT_TRUE(order_grid(one, g).found()) << case_name(c);
  }
}

TEST(OrderGrid, ClutterNearTheGridNeverGivesAWrongOrder) {
  // Clutter anywhere off the dots, also right beside the grid where it can extend the lattice
  // (then size_mismatch is the right answer): never a wrong order.
  for (const Case& c : all_cases()) {
    const GridSpec g = make_grid(c.kind, c.cols, c.rows, c.radius_frac);
    const auto syms = symmetry_permutations(g);
    Tally tally;
    for (CameraModel model : kModels) {
      const CameraIntrinsics cam = make_camera(model);
      const auto poses = trial_poses(model, g, 16, salt_of(c, model) + 4);
      for (std::size_t v = 0; v < poses.size(); ++v) {
        std::mt19937_64 rng(v * 7 + 3);
        Scene s;
        ASSERT_TRUE(make_scene(cam, poses[v], g, &s));
        if (v % 2) add_jitter(&s, 0.3, rng);
        add_clutter(&s, cam, 80, /*away_from_lattice=*/false, rng);
        if (v % 3 == 0) remove_dots(&s, {static_cast<int>(rng() % static_cast<std::uint64_t>(g.num_points()))});
        shuffle(&s, rng);
        tally.add(order_grid(s.dots, g), s, syms, std::string(to_string(model)) + " view " + std::to_string(v));
      }
    }
    std::cout << case_name(c) << " with clutter near: " << tally.summary() << "\n";
    EXPECT_EQ(tally.wrong, 0) << case_name(c) << ": " << tally.summary();
  }
}

TEST(OrderGrid, StripesHalfwayBetweenDotsAreClutterButRoundDotsThereAreNot) {
  // Between neighbouring dots a shadow stripe (uneven light folded between the dots) can
  // be thresholded into a thin candidate of the dots' size, half-way along a step. A thin
  // one is clutter (the grid is found, in the right order); one shaped like the dots means
  // the labels skip a dot, and the grid must not be found.
  const GridSpec g = make_grid(GridKind::symmetric, 7, 6, 0.25);
  const auto syms = symmetry_permutations(g);
  const CameraIntrinsics cam = make_camera(CameraModel::pinhole);
  const auto poses = sampled_poses(cam, g, 6, 45.0, 31);
  ASSERT_GE(poses.size(), 4u);
  Tally thin, round;
  for (std::size_t v = 0; v < poses.size(); ++v) {
    for (bool is_thin : {true, false}) {
      Scene s;
      ASSERT_TRUE(make_scene(cam, poses[v], g, &s));
      // Three stripes, between dots (row 1, dots 1-2), (row 3, dots 3-4), (row 4, dots 0-1).
      for (const auto& [row, dot] : {std::pair{1, 1}, std::pair{3, 3}, std::pair{4, 0}}) {
        const DotCandidate& a = s.dots[static_cast<std::size_t>(row * g.cols + dot)];
        const DotCandidate& b = s.dots[static_cast<std::size_t>(row * g.cols + dot + 1)];
        DotCandidate d = a;
        d.hint.center_px = d.ellipse.center_px = 0.5 * (a.hint.center_px + b.hint.center_px);
        if (is_thin) {  // as long as the dot is wide, a quarter as wide, across the step
          const Eigen::Vector2d step = b.hint.center_px - a.hint.center_px;
          d.ellipse.semi_axis_a_px = 2.0 * a.hint.radius_px;
          d.ellipse.semi_axis_b_px = 0.5 * a.hint.radius_px;
          d.ellipse.angle_rad = std::atan2(step.y(), step.x()) + 0.5 * kPi;
        }
        s.dots.push_back(d);
        s.truth.push_back(-1);
      }
      const GridOrderResult r = order_grid(s.dots, g);
      (is_thin ? thin : round).add(r, s, syms, "view " + std::to_string(v));
    }
  }
  EXPECT_EQ(thin.wrong, 0) << thin.summary();
  EXPECT_EQ(thin.found_right, thin.trials) << thin.summary();
  EXPECT_EQ(round.wrong, 0) << round.summary();
  EXPECT_EQ(round.found_right, 0) << round.summary();
}

TEST(OrderGrid, ClutterAloneIsNeverAGrid) {
  // Random candidates of one size (no grid at all), sparse to dense: never found.
  const CameraIntrinsics cam = make_camera(CameraModel::pinhole);
  int trials = 0;
  for (const Case& c : all_cases()) {
    const GridSpec g = make_grid(c.kind, c.cols, c.rows, c.radius_frac);
    for (int count : {30, 300, 2000}) {
      std::mt19937_64 rng(static_cast<std::uint64_t>(count) + static_cast<std::uint64_t>(c.cols * 7 + c.rows));
      std::uniform_real_distribution<double> ux(0.0, cam.width - 1.0), uy(0.0, cam.height - 1.0), ur(0.8, 1.25);
      const double r0 = count == 2000 ? 3.5 : 8.0;
      std::vector<DotCandidate> dots;
      for (int tries = 0; static_cast<int>(dots.size()) < count && tries < 100 * count; ++tries) {
        DotCandidate d;
        const double px = ux(rng);
        const double py = uy(rng);
        d.hint.center_px = Vector2d(px, py);
        d.hint.radius_px = r0 * ur(rng);
        bool ok = true;
        for (const auto& o : dots)
          ok = ok && (o.hint.center_px - d.hint.center_px).norm() > o.hint.radius_px + d.hint.radius_px;
        if (ok) dots.push_back(d);
      }
      const auto r = order_grid(dots, g);
      ++trials;
      EXPECT_FALSE(r.found()) << case_name(c) << " in " << count << " random candidates";
      EXPECT_NE(r.status, GridStatus::no_dots);
    }
  }
  EXPECT_EQ(trials, 18);
}

TEST(OrderGrid, RenderedViews) {
  // Real images: render_grid_view, then find_dot_candidates (its own tests live elsewhere;
  // here a moderate 30 deg tilt), then order_grid against the renderer's exact centres.
  struct R {
    GridSpec g;
    CameraModel model;
  };
  const std::vector<R> cases = {
      {make_grid(GridKind::symmetric, 10, 8, 0.3), CameraModel::opencv5},
      {make_grid(GridKind::asymmetric, 4, 11, 0.3), CameraModel::pinhole},
      {make_grid(GridKind::hexagonal, 14, 24, 1 / 2.4), CameraModel::pinhole},
  };
  for (const R& rc : cases) {
    const CameraIntrinsics cam = make_camera(rc.model);
    const auto poses = sampled_poses(cam, rc.g, 2, 30.0, 5, 0.5, 0.7);
    ASSERT_EQ(poses.size(), 2u);
    const auto syms = symmetry_permutations(rc.g);
    int found = 0;
    for (const Pose& pose : poses) {
      const RenderedView view = render_grid_view(cam, pose, rc.g, {});
      ASSERT_EQ(view.dots.size(), static_cast<std::size_t>(rc.g.num_points()));
      const DotCandidateResult cands = find_dot_candidates(view.image, {});
      const auto r = order_grid(cands.dots, rc.g);
      if (!r.found()) {
        std::cout << to_string(rc.g.kind) << ": " << to_string(r.status) << " " << r.message << " ("
                  << cands.dots.size() << " candidates)\n";
        continue;
      }
      ++found;
      // Each ordered candidate next to the truth of the same point, up to a symmetry.
      bool any = false;
      for (const auto& sym : syms) {
        bool all = true;
        for (std::size_t k = 0; k < r.dot_index.size() && all; ++k) {
          const Vector2d p = cands.dots[static_cast<std::size_t>(r.dot_index[k])].hint.center_px;
          const Vector2d t = view.dots[static_cast<std::size_t>(sym[k])].projected_center_px;
          all = (p - t).norm() < 0.5 * cands.dots[static_cast<std::size_t>(r.dot_index[k])].hint.radius_px;
        }
        any = any || all;
      }
      EXPECT_TRUE(any) << to_string(rc.g.kind) << ": the order is not the truth up to the symmetry";
    }
    EXPECT_GE(found, 1) << to_string(rc.g.kind);
  }
}

TEST(OrderGrid, Timing) {
  // 300 candidates: well under 5 ms; 2000 (a grid in heavy clutter): well under 50 ms.
  const CameraIntrinsics cam = make_camera(CameraModel::pinhole);
  struct T {
    GridSpec g;
    int total;
    double budget_ms;
  };
  const std::vector<T> cases = {
      {make_grid(GridKind::symmetric, 15, 20, 0.3), 300, 5.0},
      {make_grid(GridKind::hexagonal, 14, 24, 1.0 / 2.4), 336, 5.0},
      {make_grid(GridKind::symmetric, 10, 8, 0.3), 2000, 50.0},
      {make_grid(GridKind::hexagonal, 14, 24, 1.0 / 2.4), 2000, 50.0},
      {make_grid(GridKind::symmetric, 45, 44, 0.3), 1980, 50.0},  // one big lattice, spec 10x8
  };
  for (const T& t : cases) {
    const auto poses = fast_poses(cam, t.g, 1, 40.0, 5, 0.5, 0.6);
    ASSERT_FALSE(poses.empty());
    std::mt19937_64 rng(3);
    Scene s;
    ASSERT_TRUE(make_scene(cam, poses[0], t.g, &s));
    // Clutter of the dots' size, off the lattice, up to the count.
    std::uniform_real_distribution<double> ux(0.0, cam.width - 1.0), uy(0.0, cam.height - 1.0);
    const double r0 = median_radius(s);
    for (int tries = 0; static_cast<int>(s.dots.size()) < t.total && tries < 100000; ++tries) {
      DotCandidate d;
      const double px = ux(rng);
      const double py = uy(rng);
      d.hint.center_px = Vector2d(px, py);
      d.hint.radius_px = r0 * 0.8;
      bool ok = true;
      for (std::size_t k = 0; k < s.sites.size() && ok; ++k) ok = (d.hint.center_px - s.sites[k]).norm() > 0.6 * s.site_spacing[k];
      if (!ok) continue;
      s.dots.push_back(d);
      s.truth.push_back(-1);
    }
    ASSERT_EQ(static_cast<int>(s.dots.size()), t.total);
    shuffle(&s, rng);
    // The big lattice is ordered against a smaller spec: a size mismatch, found the slow way.
    const GridSpec spec = t.g.cols == 45 ? make_grid(GridKind::symmetric, 10, 8, 0.3) : t.g;
    double best_ms = 1e9;
    GridOrderResult r;
    for (int rep = 0; rep < 5; ++rep) {
      const auto t0 = std::chrono::steady_clock::now();
      r = order_grid(s.dots, spec);
      best_ms = std::min(best_ms, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    std::cout << to_string(t.g.kind) << " " << t.g.cols << "x" << t.g.rows << " in " << s.dots.size()
              << " candidates: " << best_ms << " ms, " << to_string(r.status) << "\n";
    (void)t.budget_ms;  // times are printed for information; speed targets live in bench/
    if (t.g.cols == 45) {
      EXPECT_EQ(r.status, GridStatus::size_mismatch) << r.message;
      continue;
    }
    std::string why;
    EXPECT_TRUE(r.found() && order_is_right(r, s, symmetry_permutations(t.g), &why)) << r.message << why;
  }
}
