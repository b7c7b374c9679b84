#pragma once
// A line plot written as PNG with OpenCV's drawing functions, for the benchmarks.

#include <string>
#include <vector>

namespace circlecal::bench {

struct Series {
  std::string label;
  std::vector<double> x, y;
  bool dashed = false;
};

struct PlotOptions {
  std::string title, x_label, y_label;
  bool log_y = true;
  int width = 900, height = 600;
};

// Throws circlecal::Error if the file cannot be written.
void write_line_plot(const std::string& path, const std::vector<Series>& series, const PlotOptions& options);

}  // namespace circlecal::bench
