#pragma once
// Ground-truth renderer: images of disks and of whole circle grids with exactly known
// centres. Pixel values are exact area samples: a pixel's value is the area-weighted mean of
// the dot and background greys over the pixel's square (image.hpp convention).

#include <circlecal/camera.hpp>
#include <circlecal/grid.hpp>
#include <circlecal/image.hpp>

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <vector>

namespace circlecal {

enum class SampleDepth { float32, u8, u16 };

struct NoiseOptions {
  // SNR = 20 lg(k / sigma) dB with k the dot/background grey difference (the seed's eq. 12).
  // Infinity means no noise.
  double snr_db = std::numeric_limits<double>::infinity();
  std::uint64_t seed = 1;
};

// sigma of the additive Gaussian noise for a given SNR and contrast k (grey levels).
double noise_sigma(double snr_db, double contrast);

// Adds N(0, sigma^2) noise from a seeded generator (std::mt19937_64, deterministic).
void add_gaussian_noise(GrayImage* image, double sigma, std::uint64_t seed);

// Rounds to the depth's levels and clamps (u8: 0..255; u16: steps of 1/257 in 8-bit units).
void quantize(GrayImage* image, SampleDepth depth);

// Gaussian blur of standard deviation sigma_px (the lens PSF); no-op for sigma_px <= 0.
void gaussian_blur(GrayImage* image, double sigma_px);

struct DiskRenderOptions {
  int width = 64;
  int height = 64;
  Eigen::Vector2d center_px{31.5, 31.5};
  double radius_px = 20.0;
  double dot_grey = 50.0;
  double background_grey = 150.0;
  double blur_sigma_px = 0.0;
  NoiseOptions noise;
  SampleDepth depth = SampleDepth::float32;
};

// One disk, exact analytic area sampling, then blur, noise and quantisation in that order.
GrayImage render_disk(const DiskRenderOptions& options);

struct ViewRenderOptions {
  double dot_grey = 40.0;
  double board_grey = 210.0;
  double background_grey = 90.0;  // outside the board
  double board_margin_m = -1.0;   // board edge beyond the outer dot centres; <0: 1.5 spacings
  double blur_sigma_px = 0.0;
  NoiseOptions noise;
  SampleDepth depth = SampleDepth::u8;
  double max_sagitta_px = 1e-6;   // outline polygon tolerance against the true curve
};

struct RenderedDot {
  Eigen::Vector2d projected_center_px{0.0, 0.0};  // projection of the circle's 3-D centre
  Eigen::Vector2d region_centroid_px{0.0, 0.0};   // area centroid of the dot's image region
  bool in_frame = false;  // the whole dot lies inside the image, away from the border
};

struct RenderedView {
  GrayImage image;
  std::vector<RenderedDot> dots;  // canonical grid order (grid.hpp)
};

// Renders the board (dots on a board on a background) seen by the camera. Dots partly or
// wholly behind the camera make the view invalid: dots is then empty.
RenderedView render_grid_view(const CameraIntrinsics& camera, const Pose& cam_from_board,
                              const GridSpec& grid, const ViewRenderOptions& options);

struct PoseSamplingOptions {
  int count = 12;
  double max_tilt_deg = 45.0;        // angle between board normal and optical axis
  double min_fill = 0.25;            // board's image extent over the image's, lower bound
  double max_fill = 0.70;
  double border_margin_px = 8.0;     // every dot's outline stays this far inside the image
  std::uint64_t seed = 1;
  double max_roll_deg = 180.0;       // in-plane rotation about the normal, uniform in [-max, max]
};

// Random but reproducible board poses with the whole grid in frame.
std::vector<Pose> sample_board_poses(const CameraIntrinsics& camera, const GridSpec& grid,
                                     const PoseSamplingOptions& options);

}  // namespace circlecal
