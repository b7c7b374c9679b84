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
  // Automatic polarity, for a grid: dark dots first, then light ones if the dark candidates
  // hold no complete grid (the grid size decides; find_dot_candidates' own automatic choice
  // is for when no grid is known). A light-dot target costs both passes, a dark one one.
  std::vector<Polarity> polarities = {options.candidates.polarity};
  if (options.candidates.polarity == Polarity::automatic) polarities = {Polarity::dark, Polarity::light};
  DotCandidateResult candidates;
  GridOrderResult order;
  auto t0 = std::chrono::steady_clock::now();
  for (Polarity polarity : polarities) {
    DotCandidateOptions candidate_options = options.candidates;
    candidate_options.polarity = polarity;
    t0 = std::chrono::steady_clock::now();
    DotCandidateResult these = find_dot_candidates(image, candidate_options);
    obs.timings.candidates_s += seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    GridOrderResult this_order = order_grid(these.dots, grid, options.order);
    obs.timings.order_s += seconds_since(t0);
    // Keep the found one, else the one that got furthest (for the message).
    const bool better = this_order.found() || candidates.dots.empty() || this_order.lattice_dots > order.lattice_dots;
    if (better) {
      candidates = std::move(these);
      order = std::move(this_order);
    }
    if (order.found()) break;
  }
  obs.candidates = static_cast<int>(candidates.dots.size());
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
