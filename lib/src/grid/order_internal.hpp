#pragma once
// Building blocks of order_grid (grid/order.cpp), private to the library; exposed for tests.

#include <circlecal/grid_detect.hpp>

#include <Eigen/Core>
#include <vector>

namespace circlecal::order_detail {

// A grid's points in integer lattice coordinates (a, b): the board position is
// p0 + a*e1 + b*e2, e1 and e2 two nearest-neighbour vectors 90 deg (square lattice) or 60
// deg (triangular) apart, e2 counter-clockwise from e1 in board x, y (det > 0), both found
// from grid_object_points() itself, so the layout is never restated here. With the layouts
// of docs/conventions.md: symmetric e1 = (s, 0), e2 = (0, s); asymmetric e1 = (s, s),
// e2 = (-s, s); hexagonal e1 = (s*sqrt3/2, s/2), e2 = (0, s).
struct PatternLattice {
  bool ok = false;                      // the points are a square or triangular lattice patch
  Eigen::Vector2d e1{0, 0}, e2{0, 0};   // the basis, board units of spacing_m = 1
  std::vector<Eigen::Matrix2i> rotations;  // the lattice's rotations (4 or 6, identity first)
  std::vector<Eigen::Vector2i> coords;  // per canonical point k = i*cols + j
  int cols = 0, rows = 0;               // the grid's size (point k is row k / cols, dot k % cols)
  int amin = 0, amax = 0, bmin = 0, bmax = 0;
  std::vector<int> index;  // (a - amin) + (b - bmin)*(amax - amin + 1) -> k, or -1
  int at(int a, int b) const {
    if (a < amin || a > amax || b < bmin || b > bmax) return -1;
    return index[static_cast<std::size_t>((a - amin) + (b - bmin) * (amax - amin + 1))];
  }
};

PatternLattice make_pattern_lattice(GridKind kind, int cols, int rows);

// An integer map of lattice coordinates, det +1: p -> A p + t.
struct LatticeMatch {
  Eigen::Matrix2i A = Eigen::Matrix2i::Identity();
  Eigen::Vector2i t = Eigen::Vector2i::Zero();
};

// Every map A (entries within +-max_entry, det +1) and t with {A l + t : l in labelled} equal
// to the pattern's point set exactly. Empty when the sizes differ.
std::vector<LatticeMatch> match_lattice(const std::vector<Eigen::Vector2i>& labelled, const PatternLattice& pattern,
                                        int max_entry = 5);

// Every map A (entries within +-max_entry, det +1) and t that takes the labelled sites into
// the pattern's point set (a subset, not necessarily all of it). For the partial grids of
// order_grid: the true placement is always among them, so when they all differ by a symmetry
// of the pattern, the labels fix every index.
std::vector<LatticeMatch> match_partial_lattice(const std::vector<Eigen::Vector2i>& labelled,
                                                const PatternLattice& pattern, int max_entry = 5);

// The lattice components order_grid builds, in creation order (seed quality order): integer
// sites in each seed's basis and the candidate at each.
struct LatticeComponent {
  std::vector<Eigen::Vector2i> sites;
  std::vector<int> cand;
  int duplicate_sites = 0;  // sites with two candidates within the tolerance
  int conflicts = 0;        // a candidate predicted at a second site, or a dot half-way along a step
  double seed_strength = 0;  // how well the seed's neighbourhood showed a lattice (larger: better)
  bool strong_seed = false;  // both -u and -v confirmed and at least 4 neighbour sites
};
std::vector<LatticeComponent> lattice_components(const std::vector<DotCandidate>& dots, const GridOrderOptions& options);

}  // namespace circlecal::order_detail
