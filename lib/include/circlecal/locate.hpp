#pragma once
// Sub-pixel centre locators: image + approximate dot -> sub-pixel centre with a status.
//
// Every locator implements Locator; the registry maps the name that `--method` takes to a
// factory. Centres follow the pixel convention of image.hpp (top-left pixel centre at 0,0).

#include <circlecal/image.hpp>

#include <Eigen/Core>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace circlecal {

// Where a dot roughly is: from a candidate detector, a grid prediction or a user.
struct DotHint {
  Eigen::Vector2d center_px{0.0, 0.0};
  double radius_px = 0.0;  // approximate radius; for an ellipse, its mean semi-axis
  Polarity polarity = Polarity::automatic;
};

enum class LocateStatus {
  ok,
  invalid_input,        // empty image, non-finite values, absurd hint
  touches_border,       // the dot's neighbourhood leaves the image
  no_contrast,          // dot and background are not distinguishable
  too_few_edge_points,  // edge-based methods: not enough accepted edge points
  did_not_converge,     // iterative methods: the solve failed or ran away
};

const char* to_string(LocateStatus status);

// An ellipse in pixel coordinates: centre, semi-axes a >= b, and the angle of the a axis
// from +x towards +y.
struct Ellipse {
  Eigen::Vector2d center_px{0.0, 0.0};
  double semi_axis_a_px = 0.0;
  double semi_axis_b_px = 0.0;
  double angle_rad = 0.0;
};

struct LocateResult {
  LocateStatus status = LocateStatus::invalid_input;
  Eigen::Vector2d center_px{0.0, 0.0};  // meaningful only when ok()
  double radius_px = 0.0;               // fitted radius (mean semi-axis for ellipses)
  Ellipse ellipse;                      // the fitted outline (a circle for circle fits)
  Polarity polarity = Polarity::automatic;  // resolved polarity, never automatic when ok()
  int edge_points = 0;                  // edge points used by edge-based methods
  double contrast = 0.0;                // |dot grey - background grey|, 8-bit units
  double psf_sigma_px = 0.0;            // fitted Gaussian PSF sigma (model_fit; 0 = sharp)
  std::string message;                  // human-readable detail when not ok()

  bool ok() const { return status == LocateStatus::ok; }
};

enum class LightModel { even, affine, tied };

// Options shared by the locators. Each locator reads the fields it needs.
struct LocatorOptions {
  int mask_size = 7;            // odd moment-mask diameter n (5, 7, 9, ...)
  double min_contrast = 8.0;    // grey levels: the seed's threshold T on |k|, and the
                                // minimum dot/background difference
  double window_scale = 1.6;    // half-size of the analysis window in dot radii
  int max_iterations = 100;     // iterative fits (most converge in under 10)
  // Model locators' light across the window (docs/locators.md, "Light"):
  //   even:   background and contrast constant (evenly lit images);
  //   affine: background and contrast each affine, six parameters (any smooth light, an
  //           additive gradient included): the default;
  //   tied:   one affine gain on both (illumination alone: vignetting, a light ramp).
  // Dots under 4 px of minor semi-axis always get even light.
  LightModel light = LightModel::affine;
  bool IsValid(std::string* error) const;
};

class Locator {
 public:
  virtual ~Locator() = default;
  virtual std::string_view name() const = 0;
  // Locates one dot. Never throws on image content; bad input is a status.
  virtual LocateResult locate(const GrayImage& image, const DotHint& hint) const = 0;
};

// Registered method names, in a fixed order.
std::vector<std::string> locator_names();
// The most accurate method, used when none is named.
std::string default_locator_name();
// Builds a locator by name; nullptr for an unknown name.
std::unique_ptr<Locator> make_locator(std::string_view name, const LocatorOptions& options = {});

}  // namespace circlecal
