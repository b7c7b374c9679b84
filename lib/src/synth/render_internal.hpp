#pragma once
// Building blocks of the renderer (synth/render.cpp), exposed for tests and for other
// library code that needs the exact outlines. Private to the library.

#include <circlecal/camera.hpp>
#include <circlecal/grid.hpp>
#include <circlecal/image.hpp>
#include <circlecal/synth.hpp>

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

namespace circlecal::synth_detail {

// Points with camera-frame z at or below this (metres) count as behind the camera.
inline constexpr double kMinDepthM = 1e-6;

// Exact coverage of every pixel of a width x height image by the disk (row-major, in [0, 1]):
// 1 inside, 0 outside (pixel-corner distance tests), the analytic area on boundary pixels.
std::vector<double> disk_coverage_image(int width, int height, const Eigen::Vector2d& center, double radius);

// The image outline of a board-frame circle (centre on z = 0, radius radius_m, in the board
// plane) as a closed polygon, vertices in order without repeating the first. The number of
// vertices adapts so that every chord's sagitta against the projected curve stays below
// max_sagitta_px (estimated from the projected midpoint of each chord). Returns false (and
// leaves polygon unspecified) when part of the circle is behind the camera or projects to a
// non-finite point. angles, if given, receives each vertex's angle t on the circle
// centre + radius (cos t, sin t, 0), t in [0, 2 pi).
bool project_circle_outline(const CameraIntrinsics& camera, const Pose& cam_from_board,
                            const Eigen::Vector3d& center_board, double radius_m, double max_sagitta_px,
                            std::vector<Eigen::Vector2d>* polygon, std::vector<double>* angles = nullptr);

// The image outline of the board-frame rectangle [x0, x1] x [y0, y1] (z = 0), its edges
// sampled as projected curves with the same sagitta rule. Chords wholly outside the image
// (with a margin) are not refined: they cannot change the coverage inside the image.
bool project_rectangle_outline(const CameraIntrinsics& camera, const Pose& cam_from_board, double x0, double x1,
                               double y0, double y1, double max_sagitta_px, std::vector<Eigen::Vector2d>* polygon);

// The pillbox defocus kernel (defocus_blur): size x size values, row-major, centred; each
// the exact area of the pixel inside the disk of radius_px about the centre pixel's centre,
// over pi radius_px^2 (no renormalisation: the sum is 1 to rounding).
std::vector<double> pillbox_kernel(double radius_px, int* size);

// Rounds to u8, encodes as JPEG at quality (1..100) and decodes, in memory (OpenCV).
void jpeg_roundtrip(GrayImage* image, int quality);

// The folded gradient's ramp at u (board metres): slope +1 about centers[0], centers[2], ...
// and -1 about centers[1], ..., zero at each centre, folding midway between consecutive
// centres (sorted, distinct); beyond the outer centres the gaps repeat (fallback_gap when
// there is one centre).
double folded_ramp(const std::vector<double>& centers, double fallback_gap, double u);

// The sorted distinct positions u = X cos(angle) + Y sin(angle) of the grid's dot centres.
std::vector<double> gradient_centers(const GridSpec& grid, double angle_deg);

// Board-plane coordinates (X, Y, metres) of the point each pixel centre's ray hits: exact at
// nodes every step_px (and the last row and column), bilinear between; valid = 0 where a
// node's ray misses the plane (or cannot be unprojected).
bool board_coordinates(const CameraIntrinsics& camera, const Pose& cam_from_board, int step_px,
                       std::vector<Eigen::Vector2d>* board_xy, std::vector<unsigned char>* valid);

// The print texture's noise field n(X, Y) on the board (PhotometricOptions::print_texture):
// 32 plane waves, seeded; unit RMS in expectation.
class TextureField {
 public:
  TextureField(double radius_m, std::uint64_t seed);
  double operator()(const Eigen::Vector2d& board_xy) const;

 private:
  static constexpr int kWaves = 32;
  struct Wave {
    double kx, ky, phase;
  };
  std::array<Wave, kWaves> waves_{};
};

// Step 1 of PhotometricOptions on the exact irradiance image (row-major W x H): the print
// texture on the board's share of each pixel (board_coverage: the board polygon's coverage,
// needed only with print_texture), then vignetting and the folded gradient.
void illuminate(const CameraIntrinsics& camera, const Pose& cam_from_board, const GridSpec& grid,
                const PhotometricOptions& photo, double background_grey, const std::vector<double>& board_coverage,
                std::vector<double>* irradiance);

// Smallest distance from the polygon's vertices to the image boundary (the outer edges of the
// border pixels, x = -0.5 and x = width - 0.5, ...); negative when a vertex is outside.
double min_inside_distance(const std::vector<Eigen::Vector2d>& polygon, int width, int height);

}  // namespace circlecal::synth_detail
