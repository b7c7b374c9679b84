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
#include <string>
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

// Pillbox (uniform disk) defocus PSF of radius radius_px, exactly area-integrated over each
// pixel (the kernel is the disk's coverage of each pixel over its area pi r^2; border
// replicated); no-op for radius_px <= 0.
void defocus_blur(GrayImage* image, double radius_px);

// Photometric stress of a rendered view: uneven light, a tone curve, saturation, print
// texture, defocus and JPEG. Every default is off (the image is then bit-identical to a
// render without it). Applied in this order (physically: light x reflectance, then the
// optics, then the sensor, then the file):
//  1. irradiance = reflectance x vignetting x gradient x texture, the three factors
//     evaluated at each pixel centre (the reflectance is the exact area sample);
//  2. optics: the pillbox defocus, then the Gaussian blur (ViewRenderOptions::blur_sigma_px);
//  3. sensor: Gaussian noise (ViewRenderOptions::noise, sigma from the SNR and the nominal
//     dot/board contrast), x gain, clipped to [0, 255] (when gain or gamma is set), gamma,
//     quantised (depth);
//  4. JPEG encode + decode at jpeg_quality (8-bit: the image is rounded to u8 first).
// The truth (RenderedDot) is geometric and does not depend on any of this.
struct PhotometricOptions {
  // Radial vignetting, quadratic in the distance rho from the image centre
  // ((W-1)/2, (H-1)/2): factor 1 - vignetting (rho / rho_corner)^2, rho_corner the distance
  // to the centre of the corner pixel; 0.25 = 25% darker at the corners. [0, 1).
  double vignetting = 0.0;
  // Light gradient across each dot, a fraction of the local light per dot diameter
  // (2 radius_m on the board): the light is a function of the board point (X, Y) hit by the
  // pixel's ray, piecewise linear in u = X cos(angle) + Y sin(angle) with slope
  // +-gradient / (2 radius_m). A gradient this steep cannot be one ramp over a whole board,
  // so it is folded: the slope changes sign halfway between consecutive dot centres along
  // u, so each dot centre lies mid-ramp (dots alternate up and down) and the light stays
  // within 1 +- gradient * (half the centre gap along u) / (2 radius_m). For the board axes
  // (angle 0 or 90) every dot of every grid kind is centred on a ramp; a fold crosses a dot
  // only if the gap between its u and the next is less than the dot's diameter (other
  // angles, hexagonal rows along y). The light falls on the background beyond the board
  // too (the board's plane). [0, 1].
  // With gradient_folded = false the ramp is one straight line through the board's centre
  // (light 1 there, clamped at 0.05): the physical case, for boards a few dots across
  // (a 4x3 board of big dots: 1 +- 0.65 at 20% per diameter).
  double gradient = 0.0;
  double gradient_angle_deg = 0.0;  // board frame, from the board's x axis
  bool gradient_folded = true;
  // Gamma applied to the normalised intensity: out = 255 (in / 255)^gamma; 1 = off.
  // 0.45 is a camera's encoding curve, 2.2 its inverse. [0.1, 10].
  double gamma = 1.0;
  // Gain (exposure) before the sensor's clip at 255: a gain > 1 saturates the bright greys.
  // (0, 100]; 1 = off.
  double gain = 1.0;
  // Print texture: the board's reflectance (dots included, not the background outside the
  // board) times 1 + print_texture * n(X, Y), n a smooth seeded noise field on the board,
  // unit RMS, the sum of 32 plane waves with random directions and phases and wavelengths
  // uniform in [1, 4] x radius_m. print_texture is its RMS relative amplitude. [0, 0.3].
  double print_texture = 0.0;
  std::uint64_t texture_seed = 1;
  // Pillbox defocus radius in px (defocus_blur). [0, 50]; 0 = off.
  double defocus_radius_px = 0.0;
  // JPEG quality 1..100 (OpenCV's IMWRITE_JPEG_QUALITY); 0 = no JPEG.
  int jpeg_quality = 0;

  bool IsValid(std::string* error) const;
  bool any() const;  // some effect is on
};

struct ViewRenderOptions {
  double dot_grey = 40.0;
  double board_grey = 210.0;
  double background_grey = 90.0;  // outside the board
  double board_margin_m = -1.0;   // board edge beyond the outer dot centres; <0: 1.5 spacings
  double blur_sigma_px = 0.0;
  NoiseOptions noise;
  SampleDepth depth = SampleDepth::u8;
  double max_sagitta_px = 1e-6;   // outline polygon tolerance against the true curve
  PhotometricOptions photometric;  // off by default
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
// wholly behind the camera, or photometric options that are not IsValid, make the view
// invalid: dots is then empty.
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
