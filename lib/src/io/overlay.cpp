#include <circlecal/error.hpp>
#include <circlecal/overlay.hpp>

#include <circlecal/atomic_file.hpp>

#include "io/codecs.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace circlecal {

namespace {

cv::Point2f pt(const Eigen::Vector2d& p) { return {static_cast<float>(p.x()), static_cast<float>(p.y())}; }

void draw_ellipse(cv::Mat& img, const Ellipse& e, const cv::Scalar& colour, int thickness) {
  if (!(e.semi_axis_a_px > 0.0) || !(e.semi_axis_b_px > 0.0)) return;
  cv::ellipse(img,
              cv::RotatedRect(pt(e.center_px),
                              cv::Size2f(static_cast<float>(2 * e.semi_axis_a_px), static_cast<float>(2 * e.semi_axis_b_px)),
                              static_cast<float>(e.angle_rad * 180.0 / M_PI)),
              colour, thickness, cv::LINE_AA);
}

}  // namespace

void write_detection_overlay(const std::string& path, const GrayImage& image, const GridPattern& grid,
                             const GridObservation& obs) {
  if (image.empty()) throw Error("cannot write overlay '" + path + "': empty image");
  cv::Mat grey(image.height, image.width, CV_8UC1);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) grey.at<uchar>(y, x) = cv::saturate_cast<uchar>(image.at(x, y));
  cv::Mat img;
  cv::cvtColor(grey, img, cv::COLOR_GRAY2BGR);
  const double scale = std::max(0.35, std::min(image.width, image.height) / 1500.0);
  const int thick = std::max(1, static_cast<int>(std::lround(2 * scale)));
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  const bool ordered = obs.usable() || obs.status == GridStatus::locate_failed;
  if (ordered && static_cast<int>(obs.points_px.size()) == grid.num_points()) {
    // Rows joined in order, coloured by row (as OpenCV's drawChessboardCorners does).
    for (int i = 0; i < grid.rows; ++i) {
      const cv::Scalar colour = cv::Scalar(255 * ((i + 1) % 3 == 0), 200 * (i % 3 == 0) + 55, 255 * (i % 2));
      for (int j = 0; j < grid.cols; ++j) {
        const int k = i * grid.cols + j;
        if (!obs.present[static_cast<std::size_t>(k)]) continue;  // partial: not found
        const cv::Point2f p = pt(obs.points_px[static_cast<std::size_t>(k)]);
        if (j > 0 && obs.present[static_cast<std::size_t>(k - 1)]) cv::line(img, pt(obs.points_px[static_cast<std::size_t>(k - 1)]), p, colour, thick, cv::LINE_AA);
        const LocateResult& r = obs.located[static_cast<std::size_t>(k)];
        draw_ellipse(img, r.ok() ? r.ellipse : obs.dots[static_cast<std::size_t>(k)].ellipse,
                     r.ok() ? cv::Scalar(0, 200, 0) : cv::Scalar(0, 0, 255), thick);
        cv::drawMarker(img, p, cv::Scalar(0, 0, 255), cv::MARKER_CROSS, static_cast<int>(6 * scale + 4), 1);
        cv::putText(img, std::to_string(i) + "," + std::to_string(j), p + cv::Point2f(4, -4), font, 0.4 * scale,
                    cv::Scalar(255, 0, 0), 1, cv::LINE_AA);
      }
    }
    if (obs.present.front()) {
      const cv::Point2f first = pt(obs.points_px.front());
      const double r0 = std::max(8.0, 1.6 * obs.dots.front().hint.radius_px);
      cv::circle(img, first, static_cast<int>(r0), cv::Scalar(0, 0, 255), 2 * thick, cv::LINE_AA);
      cv::putText(img, "0", first + cv::Point2f(static_cast<float>(r0), static_cast<float>(-r0)), font, 0.8 * scale,
                  cv::Scalar(0, 0, 255), 2, cv::LINE_AA);
    }
  } else {
    for (const DotCandidate& d : obs.dots) draw_ellipse(img, d.ellipse, cv::Scalar(0, 200, 255), thick);
  }
  const std::string text = std::string(to_string(obs.status)) + (obs.message.empty() ? "" : ": " + obs.message);
  cv::putText(img, text, cv::Point(10, static_cast<int>(30 * scale + 10)), font, 0.7 * scale, cv::Scalar(0, 0, 0),
              4, cv::LINE_AA);
  cv::putText(img, text, cv::Point(10, static_cast<int>(30 * scale + 10)), font, 0.7 * scale,
              obs.found() ? cv::Scalar(0, 220, 0) : cv::Scalar(0, 0, 255), 1, cv::LINE_AA);
  std::vector<uchar> bytes;
  if (!io_detail::imencode(".png", img, &bytes)) throw Error("cannot write overlay '" + path + "': PNG encoding failed");
  write_file_atomically(path, std::string(bytes.begin(), bytes.end()));
}

}  // namespace circlecal
