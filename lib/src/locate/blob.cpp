// The centre OpenCV's SimpleBlobDetector gives (what cv::findCirclesGrid uses), run on a
// window around the dot with OpenCV's default detector parameters, except that the area
// limits follow the hint instead of OpenCV's fixed maxArea = 5000 px.
#include "locate/common.hpp"
#include "locate/locators.hpp"

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include <cmath>

namespace circlecal {
namespace {

using namespace locate_detail;

class BlobLocator final : public Locator {
 public:
  explicit BlobLocator(const LocatorOptions& options) : options_(options) {}
  std::string_view name() const override { return "blob"; }

  LocateResult locate(const GrayImage& image, const DotHint& hint) const override {
    Window window;
    DotLevels levels;
    if (auto failure = prepare(image, hint, options_, 4, &window, &levels)) return *failure;
    cv::Mat roi(window.height(), window.width(), CV_8UC1);
    for (int y = 0; y < roi.rows; ++y)
      for (int x = 0; x < roi.cols; ++x)
        roi.at<uchar>(y, x) = cv::saturate_cast<uchar>(image.at(window.x0 + x, window.y0 + y));
    cv::SimpleBlobDetector::Params params;  // OpenCV defaults, as findCirclesGrid uses them
    params.blobColor = levels.polarity == Polarity::dark ? 0 : 255;
    params.minArea = static_cast<float>(std::max(4.0, 0.2 * M_PI * hint.radius_px * hint.radius_px));
    params.maxArea = static_cast<float>(4.0 * M_PI * hint.radius_px * hint.radius_px + 50.0);
    auto detector = cv::SimpleBlobDetector::create(params);
    std::vector<cv::KeyPoint> keypoints;
    // The window may be clipped by the image border: the background is extended by
    // replication so that the detector's contours never meet the window's edge.
    const int pad = static_cast<int>(std::ceil(hint.radius_px)) + 4;
    cv::Mat padded;
    cv::copyMakeBorder(roi, padded, pad, pad, pad, pad, cv::BORDER_REPLICATE);
    detector->detect(padded, keypoints);
    const Eigen::Vector2d local_hint = hint.center_px - Eigen::Vector2d(window.x0 - pad, window.y0 - pad);
    const cv::KeyPoint* best = nullptr;
    double best_d = hint.radius_px;
    for (const auto& kp : keypoints) {
      const double d = std::hypot(kp.pt.x - local_hint.x(), kp.pt.y - local_hint.y());
      if (d < best_d) {
        best_d = d;
        best = &kp;
      }
    }
    if (!best) {
      // A dot cut by the border is no blob to the detector: say why, when that is the case.
      const Ellipse hinted{hint.center_px, hint.radius_px, hint.radius_px, 0.0};
      if (auto cut = check_outline_inside(image, hinted, kBorderMarginPx)) return *cut;
      return fail(LocateStatus::no_contrast, "SimpleBlobDetector found no blob at the hint");
    }
    LocateResult r =
        circle_result({best->pt.x + window.x0 - pad, best->pt.y + window.y0 - pad}, best->size / 2.0, levels);
    if (auto cut = check_outline_inside(image, r.ellipse, kBorderMarginPx)) return *cut;
    return r;
  }

 private:
  LocatorOptions options_;
};

}  // namespace

std::unique_ptr<Locator> make_blob_locator(const LocatorOptions& options) {
  return std::make_unique<BlobLocator>(options);
}

}  // namespace circlecal
