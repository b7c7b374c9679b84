#pragma once
// Circle-grid targets: kinds, sizes and the object-point layout (docs/conventions.md).

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace circlecal {

enum class GridKind {
  symmetric,   // OpenCV CALIB_CB_SYMMETRIC_GRID
  asymmetric,  // OpenCV CALIB_CB_ASYMMETRIC_GRID
  hexagonal,   // BoofCV CIRCLE_HEXAGONAL: alternate rows offset by half the in-row spacing
};

const char* to_string(GridKind kind);
std::optional<GridKind> grid_kind_from_string(std::string_view name);

// The pattern: what detection needs. Size as OpenCV's patternSize: cols = dots per row,
// rows = number of rows. The one size rule: 2..1000 dots per side.
struct GridPattern {
  GridKind kind = GridKind::symmetric;
  int cols = 0;
  int rows = 0;
  bool IsValid(std::string* error) const;
  int num_points() const { return cols * rows; }
};

// The physical target: the pattern plus what calibration needs, in metres.
// spacing_m: symmetric, the centre distance along rows and columns;
//            asymmetric, OpenCV's squareSize (row pitch; dots in a row are 2*spacing apart);
//            hexagonal, the distance between neighbouring centres (BoofCV's
//            shapeDistance); dots in a row are sqrt(3)*spacing apart, rows spacing/2.
// Aggregate: GridSpec{GridKind::symmetric, 10, 8, 0.025, 0.0075} or GridSpec{pattern, s, r}.
struct GridSpec : GridPattern {
  double spacing_m = 0.0;
  double radius_m = 0.0;  // dot radius
  // The pattern's rule, then positive spacing and radius, and dots that do not touch.
  bool IsValid(std::string* error) const;
};

// Parses "KIND:COLSxROWS", e.g. "symmetric:10x8", into a pattern that passes
// GridPattern::IsValid (or nullopt with *error saying why).
std::optional<GridPattern> parse_grid_size(std::string_view text, std::string* error);

// Board-frame centres (z = 0) in canonical order: row-major, row i then dot j, point index
// i*cols + j. See docs/conventions.md for the layout of each kind.
std::vector<Eigen::Vector3d> grid_object_points(const GridSpec& grid);

// The rotations of the board about its centre (multiples of 30 degrees in its plane) that
// map the grid's points onto themselves, as permutations: perm[k] is the index of the point
// that point k is turned onto. The identity first; a pattern without symmetry has only it.
std::vector<std::vector<int>> grid_symmetries(const GridSpec& grid);

}  // namespace circlecal
