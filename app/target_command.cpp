// calib_circles target: a printable target (PDF or SVG, by --out's extension) at exact
// physical scale, from --grid/--spacing-m/--radius-m or a config's grid section
// (target.hpp does the layout and the drawing).
#include "commands.hpp"

#include <circlecal/config.hpp>
#include <circlecal/target.hpp>

#include <cstdio>
#include <iostream>
#include <memory>

namespace circlecal::app {
namespace {

struct TargetArgs {
  std::string out;
  std::string grid;
  double spacing_m = 0.0;
  double radius_m = 0.0;
  std::string config;
  std::string page = "A4";
  bool landscape = false;
  std::string polarity;  // empty: the config's when dark or light, else dark
  double margin_mm = 10.0;
  bool origin_mark = false;
};

int usage(const std::string& message) {
  std::cerr << "error: " << message << "\n";
  return kExitUsage;
}

int run_target(const TargetArgs& a) {
  if (!print_format_from_path(a.out)) return usage("--out: expected a file name ending in .pdf or .svg, got '" + a.out + "'");
  if (a.grid.empty() == a.config.empty()) return usage("give the grid either as --grid KIND:COLSxROWS or as --config FILE");
  if (!a.config.empty() && (a.spacing_m > 0.0 || a.radius_m > 0.0))
    return usage("--spacing-m and --radius-m go with --grid; with --config the grid section gives them");
  std::string why;
  const std::optional<PageSize> page = parse_page_size(a.page, &why);
  if (!page) return usage("--page: " + why);

  TargetOptions options;
  options.page = *page;
  options.orientation = a.landscape ? PageOrientation::landscape : PageOrientation::automatic;
  options.margin_mm = a.margin_mm;
  options.origin_mark = a.origin_mark;
  options.polarity = a.polarity == "light" ? Polarity::light : Polarity::dark;
  if (!a.grid.empty()) {
    const std::optional<GridPattern> pattern = parse_grid_size(a.grid, &why);
    if (!pattern) return usage("--grid: " + why);
    if (!(a.spacing_m > 0.0) || !(a.radius_m > 0.0)) return usage("--grid needs --spacing-m and --radius-m (metres)");
    options.grid = GridSpec{*pattern, a.spacing_m, a.radius_m};
    if (!options.grid.IsValid(&why)) return usage("--grid/--spacing-m/--radius-m: " + why);
  } else {
    const RunConfig cfg = load_config(a.config);  // throws circlecal::Error naming file, line and key
    options.grid = cfg.grid;
    if (a.polarity.empty() && cfg.polarity == Polarity::light) options.polarity = Polarity::light;
  }
  if (!options.IsValid(&why)) return usage(why);

  const TargetResult result = write_target(a.out, options);
  if (!result.ok()) {
    std::cerr << "error: " << result.message << "\n";
    return result.status == TargetStatus::invalid_options ? kExitUsage : kExitInputError;
  }
  const TargetLayout& L = result.layout;
  std::printf("wrote %s: %s:%dx%d, spacing %g mm, dot radius %g mm, %s dots, on %s %s (%g x %g mm); print at 100%%\n",
              a.out.c_str(), to_string(options.grid.kind), options.grid.cols, options.grid.rows,
              1000.0 * options.grid.spacing_m, 1000.0 * options.grid.radius_m,
              options.polarity == Polarity::dark ? "dark" : "light", options.page.name.c_str(),
              L.landscape ? "landscape" : "portrait", L.page_width_mm, L.page_height_mm);
  return kExitOk;
}

}  // namespace

void add_target_command(CLI::App& app, Runner* run) {
  auto a = std::make_shared<TargetArgs>();
  CLI::App* sub = app.add_subcommand("target", "Write a printable circle-grid target (PDF or SVG) at exact scale");
  sub->add_option("--out", a->out, "Output file, .pdf or .svg")->required();
  sub->add_option("--grid", a->grid, "KIND:COLSxROWS, e.g. symmetric:10x8 (or --config)");
  sub->add_option("--spacing-m", a->spacing_m, "Dot spacing in m, as everywhere (docs/conventions.md)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--radius-m", a->radius_m, "Dot radius in m")->check(CLI::PositiveNumber);
  sub->add_option("--config", a->config, "Run config whose grid section gives the target");
  sub->add_option("--page", a->page, "A4 (default), A3, letter or WxHmm, e.g. 500x400mm");
  sub->add_flag("--landscape", a->landscape, "Landscape (default: portrait if the target fits, else landscape)");
  sub->add_option("--polarity", a->polarity, "dark: black dots on white (default); light: white dots on black")
      ->check(CLI::IsMember({"dark", "light"}));
  sub->add_option("--margin-mm", a->margin_mm, "Free margin on every side of the page, mm (default 10)")
      ->check(CLI::Range(0.0, 200.0));
  sub->add_flag("--origin-mark", a->origin_mark, "An L outside the dots at board point (0,0), arms along x and y");
  sub->callback([run, a] { *run = [a] { return run_target(*a); }; });
}

}  // namespace circlecal::app
