#pragma once
// Building blocks of the renderer (synth/render.cpp), exposed for tests and for other
// library code that needs the exact outlines. Private to the library.

#include <circlecal/camera.hpp>

#include <Eigen/Core>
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

// Smallest distance from the polygon's vertices to the image boundary (the outer edges of the
// border pixels, x = -0.5 and x = width - 0.5, ...); negative when a vertex is outside.
double min_inside_distance(const std::vector<Eigen::Vector2d>& polygon, int width, int height);

}  // namespace circlecal::synth_detail
