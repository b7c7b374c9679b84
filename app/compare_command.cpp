// calib_circles compare --config FILE.yaml [--locators a,b,...] [--out DIR]: calibrates the
// same images with several centre locators, each without and with the bias model, and
// tabulates the results (OUT/comparison.md), with the errors against the renderer's truth
// when the config names one. Each run's files go to OUT/<locator>/ and OUT/<locator>-bias/;
// everything is written together at the end, or nothing.
#include "commands.hpp"
#include "interrupt.hpp"
#include "pipeline.hpp"

#include <circlecal/atomic_file.hpp>
#include <circlecal/config.hpp>
#include <circlecal/error.hpp>
#include <circlecal/locate.hpp>
#include <circlecal/projection_diff.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <memory>
#include <optional>

namespace circlecal::app {
namespace {

struct CompareArgs {
  std::string config;
  std::vector<std::string> locators;
  std::string out;
};

struct Row {
  std::string locator;
  BiasCorrection bias = BiasCorrection::none;
  std::string failure;  // empty when the calibration worked
  int found = 0, listed = 0;
  std::optional<CalibrationRun> run;
  ProjectionDiffResult vs_best;
  std::string dir_name;
};

std::string num(double v, const char* f = "%.4f") {
  if (!std::isfinite(v)) return "–";
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string one_line(std::string s) {
  std::replace(s.begin(), s.end(), '\n', ' ');
  std::replace(s.begin(), s.end(), '|', '/');
  return s;
}

std::string table(const std::vector<Row>& rows, bool truth, const Row* best) {
  std::string t = "| locator | bias | grids found | RMS reproj. px | σ(fx) px | proj. diff vs best px |";
  if (truth) t += " centre err vs region centroid px | centre err vs projected centre px | proj. err vs truth px |";
  t += "\n|---|---|---|---|---|---|";
  if (truth) t += "---|---|---|";
  t += "\n";
  for (const Row& r : rows) {
    t += "| " + r.locator + " | " + bias_name(r.bias) + " | ";
    if (r.listed > 0) t += std::to_string(r.found) + "/" + std::to_string(r.listed);
    t += " |";
    if (!r.run) {
      t += " failed: " + one_line(r.failure) + " | | |";
      if (truth) t += " | | |";
      t += "\n";
      continue;
    }
    const CalibrationResult& res = r.run->result;
    const double sfx = res.param_stddev.empty() ? NAN : res.param_stddev[0];
    t += " " + num(res.rms_reprojection_error_px) + " | " + num(sfx) + " | ";
    t += (&r == best ? std::string("(best)") : num(r.vs_best.rms_px)) + " |";
    if (truth) {
      const TruthFigures& f = r.run->truth;
      t += " " + num(f.centre_rms_vs_region_px) + " | " + num(f.centre_rms_vs_projected_px) + " | " +
           num(f.projection_rms_px) + " |";
    }
    t += "\n";
  }
  return t;
}

std::string explanation(bool truth, const Row* best) {
  std::string s =
      "\nBest: " + (best ? best->locator + " (bias " + bias_name(best->bias) + ")" : std::string("none")) +
      (truth ? ", the lowest projection error against the true camera.\n"
             : ", the lowest RMS reprojection error (no truth given).\n");
  s += "Projection differences are RMS over a 16 px grid inside the convex hull of the observed dots, after the best "
       "rotation between the two cameras (mrcal's implied transformation at infinity).\n\n"
       "The RMS reprojection error only says how well the model fits the measured centres. It flatters a locator "
       "whose centres are biased consistently (a centroid measures the centre of the dot's image, not the image of "
       "the circle's centre): the calibration absorbs such a bias into wrong parameters and still fits well. The "
       "columns against the truth";
  s += truth ? " show the real error." : " (set `truth:` in the config) show the real error.";
  s += "\n";
  return s;
}

// The views every compared locator found. A locator that found fewer than half of the
// most successful locator's views would shrink the common set for all: it is left out of
// the comparison (its detection becomes a failure that says so). Each remaining run keeps
// only the common views; the others move to its rejected list.
struct CommonViews {
  std::vector<int> found;  // per locator, its own count of views
  int listed = 0;
  int used = 0;            // the common views
};
CommonViews restrict_to_common_views(std::vector<std::optional<DetectionRun>>* dets,
                                     std::vector<std::string>* failures) {
  CommonViews out;
  out.found.assign(dets->size(), 0);
  std::size_t most = 0;
  for (std::size_t i = 0; i < dets->size(); ++i) {
    if (!(*dets)[i]) continue;
    out.found[i] = static_cast<int>((*dets)[i]->views.size());
    out.listed = static_cast<int>((*dets)[i]->detections.size());
    most = std::max(most, (*dets)[i]->views.size());
  }
  std::optional<std::vector<std::string>> common;  // sorted paths
  for (std::size_t i = 0; i < dets->size(); ++i) {
    std::optional<DetectionRun>& d = (*dets)[i];
    if (!d) continue;
    if (2 * d->views.size() < most) {
      (*failures)[i] = "found the grid in " + std::to_string(d->views.size()) + " images, fewer than half of the " +
                       std::to_string(most) + " another locator found: not compared";
      d.reset();
      continue;
    }
    std::vector<std::string> paths = d->used_paths;
    std::sort(paths.begin(), paths.end());
    if (!common) {
      common = paths;
    } else {
      std::vector<std::string> both;
      std::set_intersection(common->begin(), common->end(), paths.begin(), paths.end(), std::back_inserter(both));
      common = both;
    }
  }
  if (!common) return out;
  out.used = static_cast<int>(common->size());
  for (std::optional<DetectionRun>& d : *dets) {
    if (!d) continue;
    DetectionRun kept = *d;
    kept.views.clear();
    kept.used_paths.clear();
    for (std::size_t v = 0; v < d->views.size(); ++v) {
      if (std::binary_search(common->begin(), common->end(), d->used_paths[v])) {
        kept.views.push_back(d->views[v]);
        kept.used_paths.push_back(d->used_paths[v]);
      } else {
        kept.rejected.push_back({d->used_paths[v], "not found by every compared locator (compare uses the common views)"});
      }
    }
    d = std::move(kept);
  }
  return out;
}

int run_compare(const CompareArgs& args) {
  install_interrupt_handler();
  const RunConfig cfg = load_config(args.config);
  require_one_camera(cfg);
  std::vector<std::string> locators = args.locators;
  if (locators.empty()) locators = cfg.locators.size() > 1 ? cfg.locators : locator_names();
  const std::vector<std::string> known = locator_names();
  for (const std::string& l : locators)
    if (std::find(known.begin(), known.end(), l) == known.end()) {
      std::string list;
      for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
      throw Error("--locators: unknown locator '" + l + "' (known: " + list + ")");
    }
  const std::string out_dir = args.out.empty() ? cfg.output_dir : args.out;
  const std::string out_what = args.out.empty() ? "'output' in " + cfg.source : "--out";
  std::optional<RenderTruth> truth;
  if (!cfg.truth_path.empty()) truth = read_truth(cfg.truth_path);

  // Detection once per locator, for both bias settings.
  std::vector<std::optional<DetectionRun>> dets(locators.size());
  std::vector<std::string> failures(locators.size());
  for (std::size_t i = 0; i < locators.size(); ++i) {
    try {
      dets[i] = detect_views(cfg, locators[i]);
    } catch (const Error& e) {
      failures[i] = e.what();
    }
  }
  const CommonViews common = restrict_to_common_views(&dets, &failures);

  std::vector<Row> rows;
  for (std::size_t i = 0; i < locators.size(); ++i) {
    const std::string& locator = locators[i];
    const std::optional<DetectionRun>& det = dets[i];
    const std::string& failure = failures[i];
    for (BiasCorrection bias : {BiasCorrection::none, BiasCorrection::model}) {
      Row row;
      row.locator = locator;
      row.bias = bias;
      row.dir_name = locator + (bias == BiasCorrection::model ? "-bias" : "");
      row.found = common.found[i];
      row.listed = common.listed;
      if (det) {
        CalibrationOptions options = cfg.calibration;
        options.bias = bias;
        try {
          row.run = calibrate_views(*det, cfg.grid, options, truth ? &*truth : nullptr, cfg.truth_path);
        } catch (const Error& e) {
          row.failure = e.what();
        }
      } else {
        row.failure = failure;
      }
      std::fprintf(stderr, "%s, bias %s: %s\n", locator.c_str(), bias_name(bias),
                   row.run ? "calibrated" : row.failure.c_str());
      rows.push_back(std::move(row));
    }
  }

  const Row* best = nullptr;
  auto score = [&](const Row& r) {
    return truth ? r.run->truth.projection_rms_px : r.run->result.rms_reprojection_error_px;
  };
  for (const Row& r : rows)
    if (r.run && (!best || score(r) < score(*best))) best = &r;
  if (!best) {
    std::string why;
    for (const Row& r : rows)
      if (r.bias == BiasCorrection::none) why += "\n  " + r.locator + ": " + r.failure;
    throw Error("no locator gave a calibration:" + why);
  }
  for (Row& r : rows)
    if (r.run && &r != best)
      r.vs_best = projection_difference(r.run->result.intrinsics, best->run->result.intrinsics, observed_region(*r.run));

  const std::string md_table = table(rows, truth.has_value(), best);
  const std::string views_line = "Every row calibrates the same " + std::to_string(common.used) + " of " +
                                 std::to_string(common.listed) +
                                 " listed images: those in which every compared locator found the grid (the "
                                 "intersection; 'grids found' is each locator's own count). A locator that found "
                                 "fewer than half of the best locator's grids is not compared (its row says so).\n\n";
  const std::string md = "# Locator comparison\n\nConfig: `" + cfg.source + "`" +
                         (truth ? ", truth: `" + cfg.truth_path + "`" : std::string()) + ".\n\n" + views_line +
                         md_table + explanation(truth.has_value(), best);
  OutputSet set;
  const std::filesystem::path out(out_dir);
  for (const Row& r : rows)
    if (r.run) stage_outputs(&set, *r.run, cfg.grid, (out / r.dir_name).string(), out_what, OutputLayout{});
  set.make_directory(out_dir, out_what);
  const std::string md_path = (out / "comparison.md").string();
  write_file_atomically(set.stage(md_path), md);
  set.commit();

  std::printf("%s%s", views_line.c_str(), md_table.c_str());
  std::printf("%s", explanation(truth.has_value(), best).c_str());
  std::printf("wrote %s and, per row, %s/<locator>[-bias]/\n", md_path.c_str(), out_dir.c_str());
  return kExitOk;
}

}  // namespace

void add_compare_command(CLI::App& app, Runner* run) {
  auto args = std::make_shared<CompareArgs>();
  CLI::App* sub = app.add_subcommand("compare", "Calibrate with several centre locators, with and without the bias "
                                                "model, and compare them (against the truth when given)");
  sub->add_option("--config", args->config, "Run config (config/*.yaml shows every key)")->required();
  sub->add_option("--locators", args->locators,
                  "Comma-separated locators (default: the config's 'locators', or all registered ones)")
      ->delimiter(',');
  sub->add_option("--out", args->out, "Output directory (default: the config's 'output')");
  sub->callback([run, args] { *run = [args] { return run_compare(*args); }; });
}

}  // namespace circlecal::app
