// Grid kinds, size parsing and the object-point layout of docs/conventions.md.
#include <circlecal/grid.hpp>

#include <gtest/gtest.h>

#include <cmath>

using namespace circlecal;

TEST(GridSize, ParsesKindAndSize) {
  std::string why;
  const auto g = parse_grid_size("hexagonal:14x24", &why);
  ASSERT_TRUE(g.has_value()) << why;
  EXPECT_EQ(g->kind, GridKind::hexagonal);
  EXPECT_EQ(g->cols, 14);
  EXPECT_EQ(g->rows, 24);
}

TEST(GridSize, RejectsMalformedText) {
  std::string why;
  for (const char* bad : {"symmetric", "square:4x4", "symmetric:4", "symmetric:4x", "symmetric:ax4",
                          "symmetric:1x4", "symmetric:4x4x", "asymmetric:-3x4", "symmetric:4x99999"}) {
    EXPECT_FALSE(parse_grid_size(bad, &why).has_value()) << bad;
    EXPECT_FALSE(why.empty()) << bad;
  }
}

TEST(GridLayout, SymmetricMatchesOpenCVStandardPoints) {
  GridSpec g{GridKind::symmetric, 4, 3, 0.02, 0.005};
  const auto p = grid_object_points(g);
  ASSERT_EQ(p.size(), 12u);
  EXPECT_DOUBLE_EQ(p[1].x(), 0.02);   // along the row first
  EXPECT_DOUBLE_EQ(p[4].y(), 0.02);   // then the next row
  EXPECT_DOUBLE_EQ(p[11].x(), 0.06);
  EXPECT_DOUBLE_EQ(p[11].y(), 0.04);
}

TEST(GridLayout, AsymmetricMatchesOpenCVStandardPoints) {
  // OpenCV's calibration sample: Point3f((2*j + i % 2)*squareSize, i*squareSize, 0).
  GridSpec g{GridKind::asymmetric, 4, 11, 0.01, 0.003};
  const auto p = grid_object_points(g);
  for (int i = 0; i < 11; ++i)
    for (int j = 0; j < 4; ++j) {
      EXPECT_DOUBLE_EQ(p[static_cast<std::size_t>(i * 4 + j)].x(), (2 * j + i % 2) * 0.01);
      EXPECT_DOUBLE_EQ(p[static_cast<std::size_t>(i * 4 + j)].y(), i * 0.01);
    }
}

TEST(GridLayout, HexagonalIsBoofcvsLayoutWithNeighboursAtSpacing) {
  // BoofCV's CIRCLE_HEXAGONAL numRows x numCols grid with dots where (row + col) is even:
  // row i holds numCols/2 dots sqrt(3)*s apart, rows are s/2 apart, odd rows offset.
  GridSpec g{GridKind::hexagonal, 5, 4, 0.012, 0.005};
  const auto p = grid_object_points(g);
  const double s = 0.012;
  EXPECT_NEAR((p[1] - p[0]).norm(), s * std::sqrt(3.0), 1e-15);  // along a row
  EXPECT_NEAR((p[5] - p[0]).norm(), s, 1e-15);                   // to the next, offset row
  EXPECT_NEAR((p[5] - p[1]).norm(), s, 1e-15);
  EXPECT_NEAR((p[10] - p[0]).norm(), s, 1e-15);                  // two rows down
  const Eigen::Vector3d d = p[5] - p[0];
  EXPECT_NEAR(std::atan2(d.y(), d.x()), M_PI / 6.0, 1e-12);      // neighbours at 30 + 60 k degrees
  // Every dot's nearest neighbours are exactly s away: no pair is closer.
  for (std::size_t a = 0; a < p.size(); ++a)
    for (std::size_t b = a + 1; b < p.size(); ++b) EXPECT_GE((p[a] - p[b]).norm(), s - 1e-15);
}

TEST(GridSpecValidity, RejectsOverlappingDots) {
  std::string why;
  EXPECT_FALSE((GridSpec{GridKind::symmetric, 4, 4, 0.01, 0.006}).IsValid(&why));
  EXPECT_TRUE((GridSpec{GridKind::symmetric, 4, 4, 0.01, 0.004}).IsValid(&why)) << why;
}
