#include "plot.hpp"

#include <circlecal/error.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace circlecal::bench {

void write_line_plot(const std::string& path, const std::vector<Series>& series, const PlotOptions& o) {
  cv::Mat img(o.height, o.width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 90, right = 230, top = 50, bottom = 70;
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  for (const auto& s : series)
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!(s.y[i] > 0.0) && o.log_y) continue;
      xmin = std::min(xmin, s.x[i]);
      xmax = std::max(xmax, s.x[i]);
      ymin = std::min(ymin, s.y[i]);
      ymax = std::max(ymax, s.y[i]);
    }
  if (!(xmax > xmin) || !(ymax > ymin)) throw Error("plot '" + path + "': no data to draw");
  auto ty = [&](double y) { return o.log_y ? std::log10(y) : y; };
  double y0 = ty(ymin), y1 = ty(ymax);
  if (o.log_y) {
    y0 = std::floor(y0);
    y1 = std::ceil(y1);
  }
  auto px = [&](double x, double y) {
    return cv::Point(static_cast<int>(left + (x - xmin) / (xmax - xmin) * (o.width - left - right)),
                     static_cast<int>(o.height - bottom - (ty(y) - y0) / (y1 - y0) * (o.height - top - bottom)));
  };
  const cv::Scalar grey(200, 200, 200), black(0, 0, 0);
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  if (o.log_y) {
    for (int e = static_cast<int>(y0); e <= static_cast<int>(y1); ++e) {
      const double v = std::pow(10.0, e);
      cv::line(img, px(xmin, v), px(xmax, v), grey, 1);
      char label[32];
      std::snprintf(label, sizeof label, "1e%d", e);
      cv::putText(img, label, px(xmin, v) + cv::Point(-70, 5), font, 0.5, black, 1, cv::LINE_AA);
    }
  }
  for (double x = std::ceil(xmin); x <= xmax; x += std::max(1.0, std::round((xmax - xmin) / 6.0))) {
    cv::line(img, px(x, o.log_y ? std::pow(10.0, y0) : ymin), px(x, o.log_y ? std::pow(10.0, y1) : ymax), grey, 1);
    char label[32];
    std::snprintf(label, sizeof label, "%g", x);
    cv::putText(img, label, cv::Point(px(x, 1.0).x - 10, o.height - bottom + 22), font, 0.5, black, 1, cv::LINE_AA);
  }
  cv::rectangle(img, cv::Point(left, top), cv::Point(o.width - right, o.height - bottom), black, 1);
  static const cv::Scalar kColours[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44},  {40, 39, 214},
                                        {189, 103, 148}, {75, 86, 140}, {194, 119, 227}, {127, 127, 127},
                                        {34, 189, 188},  {207, 190, 23}};
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    const cv::Scalar colour = s.dashed ? black : kColours[k % 10];
    for (std::size_t i = 1; i < s.x.size(); ++i) {
      if (o.log_y && (!(s.y[i - 1] > 0.0) || !(s.y[i] > 0.0))) continue;
      const cv::Point a = px(s.x[i - 1], s.y[i - 1]), b = px(s.x[i], s.y[i]);
      if (s.dashed) {
        for (int t = 0; t < 10; t += 2)
          cv::line(img, a + (b - a) * t / 10, a + (b - a) * (t + 1) / 10, colour, 2, cv::LINE_AA);
      } else {
        cv::line(img, a, b, colour, 2, cv::LINE_AA);
      }
    }
    for (std::size_t i = 0; i < s.x.size(); ++i)
      if (!o.log_y || s.y[i] > 0.0) cv::circle(img, px(s.x[i], s.y[i]), 3, colour, cv::FILLED, cv::LINE_AA);
    const cv::Point key(o.width - right + 15, top + 20 + 24 * static_cast<int>(k));
    cv::line(img, key, key + cv::Point(25, 0), colour, 2);
    cv::putText(img, s.label, key + cv::Point(32, 5), font, 0.5, black, 1, cv::LINE_AA);
  }
  cv::putText(img, o.title, cv::Point(left, 22), font, 0.65, black, 1, cv::LINE_AA);
  cv::putText(img, o.x_label, cv::Point((o.width - right + left) / 2 - 40, o.height - 20), font, 0.55, black, 1,
              cv::LINE_AA);
  cv::putText(img, o.y_label, cv::Point(8, top - 6), font, 0.5, black, 1, cv::LINE_AA);
  if (!cv::imwrite(path, img)) throw Error("cannot write plot '" + path + "'");
}

}  // namespace circlecal::bench
