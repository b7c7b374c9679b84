// detect_grid: candidate dots -> ordered grid -> sub-pixel centres, with timings.
#include <circlecal/grid_detect.hpp>

#include <chrono>
#include <map>

namespace circlecal {

bool GridDetectOptions::IsValid(std::string* error) const {
  if (!candidates.IsValid(error) || !order.IsValid(error) || !locator_options.IsValid(error)) return false;
  for (const std::string* name : {&locator, &fallback_locator}) {
    if (!name->empty() && !make_locator(*name, locator_options)) {
      if (error) *error = "unknown locator '" + *name + "'";
      return false;
    }
  }
  return true;
}

namespace {
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

GridObservation detect_grid(const GrayImage& image, const GridSpec& grid, const GridDetectOptions& options) {
  GridObservation obs;
  std::string why;
  if (!options.IsValid(&why)) {
    obs.status = GridStatus::invalid_input;
    obs.message = why;
    return obs;
  }
  if (grid.cols < 2 || grid.rows < 2) {
    obs.status = GridStatus::invalid_input;
    obs.message = "the grid needs at least 2x2 dots";
    return obs;
  }
  if (image.empty()) {
    obs.status = GridStatus::invalid_input;
    obs.message = "empty image";
    return obs;
  }
  auto t0 = std::chrono::steady_clock::now();
  const DotCandidateResult candidates = find_dot_candidates(image, options.candidates);
  obs.timings.candidates_s = seconds_since(t0);
  obs.candidates = static_cast<int>(candidates.dots.size());

  t0 = std::chrono::steady_clock::now();
  const GridOrderResult order = order_grid(candidates.dots, grid, options.order);
  obs.timings.order_s = seconds_since(t0);
  obs.lattice_dots = order.lattice_dots;
  obs.status = order.status;
  obs.message = order.message;
  if (!order.found()) {
    obs.dots = candidates.dots;  // for overlays and diagnostics
    return obs;
  }

  t0 = std::chrono::steady_clock::now();
  const auto locator = make_locator(options.locator.empty() ? default_locator_name() : options.locator,
                                    options.locator_options);
  const std::string main_name = options.locator.empty() ? default_locator_name() : options.locator;
  const auto fallback = options.fallback_locator.empty() || options.fallback_locator == main_name
                            ? nullptr
                            : make_locator(options.fallback_locator, options.locator_options);
  std::map<LocateStatus, int> failures;
  for (int index : order.dot_index) {
    const DotCandidate& dot = candidates.dots[static_cast<std::size_t>(index)];
    LocateResult r = locator->locate(image, dot.hint);
    if (!r.ok() && fallback) {
      LocateResult second = fallback->locate(image, dot.hint);
      if (second.ok()) {
        r = std::move(second);
        ++obs.fallback_dots;
      }
    }
    if (!r.ok()) ++failures[r.status];
    obs.points_px.push_back(r.ok() ? r.center_px : dot.hint.center_px);
    obs.located.push_back(std::move(r));
    obs.dots.push_back(dot);
  }
  obs.timings.locate_s = seconds_since(t0);
  if (!failures.empty()) {
    int failed = 0;
    std::string detail;
    for (const auto& [status, count] : failures) {
      failed += count;
      detail += (detail.empty() ? "" : ", ") + std::to_string(count) + " " + to_string(status);
    }
    obs.status = GridStatus::locate_failed;
    obs.message = "grid ordered, but the locator failed on " + std::to_string(failed) + " of " +
                  std::to_string(grid.num_points()) + " dots (" + detail + ")";
  }
  return obs;
}

}  // namespace circlecal
