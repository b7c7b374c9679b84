// The seed's baseline: grey-level centroid with the background removed.
#include "locate/common.hpp"
#include "locate/locators.hpp"

#include <cmath>

namespace circlecal {
namespace {

using namespace locate_detail;

class CentroidLocator final : public Locator {
 public:
  explicit CentroidLocator(const LocatorOptions& options) : options_(options) {}
  std::string_view name() const override { return "centroid"; }

  LocateResult locate(const GrayImage& image, const DotHint& hint) const override {
    Window window;
    DotLevels levels;
    if (auto failure = prepare(image, hint, options_, 2, &window, &levels)) return *failure;
    // Weight = how far a pixel is from the background towards the dot, clipped at zero,
    // inside a disk that holds the whole dot plus its blurred rim.
    const double sign = levels.polarity == Polarity::dark ? -1.0 : 1.0;
    const double reach = 1.25 * hint.radius_px + 1.5;
    const double reach2 = reach * reach;
    double sw = 0.0, sx = 0.0, sy = 0.0;
    for (int y = window.y0; y <= window.y1; ++y) {
      const double dy = y - hint.center_px.y();
      for (int x = window.x0; x <= window.x1; ++x) {
        const double dx = x - hint.center_px.x();
        if (dx * dx + dy * dy > reach2) continue;
        const double w = sign * (image.at(x, y) - levels.background);
        if (w <= 0.0) continue;
        sw += w;
        sx += w * x;
        sy += w * y;
      }
    }
    if (!(sw > 0.0)) return fail(LocateStatus::no_contrast, "no pixel differs from the background");
    // Radius: that of the disk with the same summed weight (area-equivalent).
    LocateResult r = circle_result({sx / sw, sy / sw}, std::sqrt(sw / levels.contrast() / M_PI), levels);
    if (auto cut = check_outline_inside(image, r.ellipse, kBorderMarginPx)) return *cut;
    return r;
  }

 private:
  LocatorOptions options_;
};

}  // namespace

std::unique_ptr<Locator> make_centroid_locator(const LocatorOptions& options) {
  return std::make_unique<CentroidLocator>(options);
}

}  // namespace circlecal
