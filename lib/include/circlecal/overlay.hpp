#pragma once
// Detection overlays: a PNG per image that a person can check at a glance.

#include <circlecal/grid.hpp>
#include <circlecal/grid_detect.hpp>
#include <circlecal/image.hpp>

#include <string>

namespace circlecal {

// Draws the image in colour with each grid point's outline, its row and column, the rows
// joined in order, and point 0 marked; for a grid that was not found, the candidate dots
// and the status message. Written atomically; throws circlecal::Error naming the file.
void write_detection_overlay(const std::string& path, const GrayImage& image, const GridPattern& grid,
                             const GridObservation& observation);

}  // namespace circlecal
