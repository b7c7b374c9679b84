// detect_grid: candidate dots -> ordered grid -> sub-pixel centres, with timings.
#include <circlecal/grid_detect.hpp>

#include "grid/dot_search.hpp"

#include <algorithm>
#include <chrono>
#include <limits>
#include <map>

namespace circlecal {

bool GridDetectOptions::IsValid(std::string* error) const {
  return candidates.IsValid(error) && order.IsValid(error);
}

GridLocators make_grid_locators(std::string_view name, std::string_view fallback, const LocatorOptions& options,
                                std::string* error) {
  GridLocators out;
  std::string why;
  if (!options.IsValid(&why)) {
    if (error) *error = why;
    return out;
  }
  const std::string main_name = name.empty() ? default_locator_name() : std::string(name);
  out.locator = make_locator(main_name, options);
  if (!out.locator) {
    if (error) *error = "unknown locator '" + main_name + "'";
    return out;
  }
  if (!fallback.empty() && fallback != main_name) {
    out.fallback = make_locator(fallback, options);
    if (!out.fallback && error) *error = "unknown locator '" + std::string(fallback) + "'";
  }
  return out;
}

int GridObservation::num_present() const {
  return static_cast<int>(std::count(present.begin(), present.end(), true));
}

namespace {
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

GridObservation detect_grid(const GrayImage& image, const GridPattern& grid, const GridDetectOptions& options) {
  const GridLocators locators = make_grid_locators("");
  return detect_grid(image, grid, options, *locators.locator, locators.fallback.get());
}

GridObservation detect_grid(const GrayImage& image, const GridPattern& grid, const GridDetectOptions& options,
                            const Locator& locator, const Locator* fallback) {
  GridObservation obs;
  std::string why;
  if (!options.IsValid(&why)) {
    obs.status = GridStatus::invalid_input;
    obs.message = why;
    return obs;
  }
  if (!grid.IsValid(&why)) {
    obs.status = GridStatus::invalid_input;
    obs.message = why;
    return obs;
  }
  if (image.empty()) {
    obs.status = GridStatus::invalid_input;
    obs.message = "empty image";
    return obs;
  }
  // Automatic polarity, for a grid: dark dots first, then light ones if the dark candidates
  // hold no complete grid (the grid size decides; find_dot_candidates' own automatic choice
  // is for when no grid is known). The image's part of the search (8-bit image, pyramid,
  // local means) is prepared once for both, so a light-dot image costs only the dark
  // search and ordering on top (GridTimings::polarity_s).
  std::vector<Polarity> polarities = {options.candidates.polarity};
  if (options.candidates.polarity == Polarity::automatic) polarities = {Polarity::dark, Polarity::light};
  DotCandidateResult candidates;
  GridOrderResult order;
  auto t0 = std::chrono::steady_clock::now();
  const grid_detail::DotSearch search = grid_detail::prepare_dot_search(image, options.candidates);
  obs.timings.candidates_s = seconds_since(t0);
  double kept_candidates_s = 0.0, kept_order_s = 0.0, all_candidates_s = 0.0, all_order_s = 0.0;
  for (Polarity polarity : polarities) {
    t0 = std::chrono::steady_clock::now();
    DotCandidateResult these = grid_detail::search_dots(search, polarity);
    const double candidates_s = seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    GridOrderResult this_order = order_grid(these.dots, grid, options.order);
    const double order_s = seconds_since(t0);
    all_candidates_s += candidates_s;
    all_order_s += order_s;
    // Keep the found one, else a partial one (the more dots the better), else the one that
    // got furthest (for the message).
    auto rank = [](const GridOrderResult& o) { return o.found() ? 2 : o.usable() ? 1 : 0; };
    const bool better = candidates.dots.empty() || rank(this_order) > rank(order) ||
                        (rank(this_order) == rank(order) && this_order.lattice_dots > order.lattice_dots);
    if (better) {
      candidates = std::move(these);
      order = std::move(this_order);
      kept_candidates_s = candidates_s;
      kept_order_s = order_s;
    }
    if (order.found()) break;
  }
  // The kept polarity's search and ordering are the stages' times; the other polarity's,
  // tried in vain, are the price of not knowing the polarity.
  obs.timings.candidates_s += kept_candidates_s;
  obs.timings.order_s = kept_order_s;
  obs.timings.polarity_s = (all_candidates_s - kept_candidates_s) + (all_order_s - kept_order_s);
  obs.candidates = static_cast<int>(candidates.dots.size());
  obs.lattice_dots = order.lattice_dots;
  obs.status = order.status;
  obs.message = order.message;
  if (!order.usable()) {
    obs.dots = candidates.dots;  // for overlays and diagnostics
    return obs;
  }

  t0 = std::chrono::steady_clock::now();
  std::map<LocateStatus, int> failures;
  int present = 0;
  for (int index : order.dot_index) {
    if (index < 0) {  // partial: this point was not found
      obs.points_px.emplace_back(std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN());
      obs.present.push_back(false);
      obs.located.emplace_back();
      obs.dots.emplace_back();
      continue;
    }
    ++present;
    const DotCandidate& dot = candidates.dots[static_cast<std::size_t>(index)];
    LocateResult r = locator.locate(image, dot.hint);
    if (!r.ok() && fallback) {
      LocateResult second = fallback->locate(image, dot.hint);
      if (second.ok()) {
        r = std::move(second);
        ++obs.fallback_dots;
      }
    }
    if (!r.ok()) ++failures[r.status];
    obs.points_px.push_back(r.ok() ? r.center_px : dot.hint.center_px);
    obs.present.push_back(true);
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
    if (options.order.allow_partial && 2 * failed <= present) {
      // The ordering fixed every dot's index; a dot the locators cannot measure (e.g. below
      // their smallest radius at the periphery of a wide lens) is left out, and the others
      // keep their indices: a partial grid. (When they fail on most dots, something else is
      // wrong: locate_failed.)
      for (std::size_t k = 0; k < obs.located.size(); ++k) {
        if (!obs.present[k] || obs.located[k].ok()) continue;
        obs.present[k] = false;
        obs.points_px[k].setConstant(std::numeric_limits<double>::quiet_NaN());
      }
      obs.status = GridStatus::partial;
      obs.message = "partial: " + std::to_string(present - failed) + " of " + std::to_string(grid.num_points()) +
                    " dots (" + std::to_string(failed) + " not located: " + detail + ")";
      return obs;
    }
    obs.status = GridStatus::locate_failed;
    obs.message = "grid ordered, but the locator failed on " + std::to_string(failed) + " of " +
                  std::to_string(present) + " dots (" + detail + ")";
  }
  return obs;
}

}  // namespace circlecal
