// Run configuration files: YAML -> RunConfig, with located error messages.

#include <circlecal/config.hpp>

#include <circlecal/camera.hpp>
#include <circlecal/error.hpp>
#include <circlecal/locate.hpp>
#include <circlecal/target_formats.hpp>

#include "io/yaml_located.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <map>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <glob.h>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace circlecal {
namespace {

using io_detail::describe;

namespace fs = std::filesystem;

std::string join(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

// " (did you mean 'x'?)" when a valid name is close, else "".
std::string suggestion(const std::string& name, const std::vector<std::string>& valid) {
  std::string best;
  std::size_t best_d = std::string::npos;
  for (const std::string& v : valid) {
    const std::size_t d = edit_distance(name, v);
    if (d < best_d) best_d = d, best = v;
  }
  if (best.empty() || best_d > std::max<std::size_t>(2, name.size() / 3)) return "";
  return " (did you mean '" + best + "'?)";
}


class Parser {
 public:
  explicit Parser(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const YAML::Mark& mark, const std::string& key, const std::string& what) const {
    io_detail::throw_at(file_, mark, key, what);
  }
  [[noreturn]] void fail(const YAML::Node& n, const std::string& key, const std::string& what) const {
    fail(n.Mark(), key, what);
  }

  // Checks that `n` is a mapping with only `allowed` keys, no duplicates, and `required` present.
  void check_map(const YAML::Node& n, const std::string& path, const std::vector<std::string>& allowed,
                 const std::vector<std::string>& required) const {
    if (!n.IsMap()) fail(n, path.empty() ? "(top level)" : path, "expected a mapping, got " + describe(n));
    std::set<std::string> seen;
    for (const auto& kv : n) {
      const std::string prefix = path.empty() ? "" : path + ".";
      if (!kv.first.IsScalar()) fail(kv.first, path.empty() ? "(top level)" : path, "expected a key, got " + describe(kv.first));
      const std::string key = kv.first.Scalar();
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end())
        fail(kv.first, prefix + key, "unknown key" + suggestion(key, allowed) + "; valid keys: " + join(allowed));
      if (!seen.insert(key).second) fail(kv.first, prefix + key, "duplicated key");
    }
    for (const std::string& key : required)
      if (!seen.count(key)) fail(n, (path.empty() ? "" : path + ".") + key, "missing required key");
  }

  std::string get_string(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar() || n.Scalar().empty()) fail(n, key, "expected a non-empty string, got " + describe(n));
    return n.Scalar();
  }

  std::string get_choice(const YAML::Node& n, const std::string& key, const std::vector<std::string>& valid) const {
    if (!n.IsScalar()) fail(n, key, "expected one of " + join(valid) + ", got " + describe(n));
    const std::string s = n.Scalar();
    if (std::find(valid.begin(), valid.end(), s) == valid.end())
      fail(n, key, "expected one of " + join(valid) + ", got '" + s + "'" + suggestion(s, valid));
    return s;
  }

  int get_int(const YAML::Node& n, const std::string& key, int min) const {
    int v = 0;
    const std::string expect = "expected an integer >= " + std::to_string(min);
    if (!n.IsScalar() || !YAML::convert<int>::decode(n, v)) fail(n, key, expect + ", got " + describe(n));
    if (v < min) fail(n, key, expect + ", got " + n.Scalar());
    return v;
  }

  // A finite number; `positive`: > 0.
  double get_double(const YAML::Node& n, const std::string& key, const std::string& expect) const {
    double v = 0.0;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v))
      fail(n, key, "expected " + expect + ", got " + describe(n));
    return v;
  }

  std::string resolve(const std::string& dir, const std::string& p) const {
    fs::path r = fs::path(p);
    if (r.is_relative()) r = fs::path(dir) / r;
    r = r.lexically_normal();
    if (r.filename().empty() && r.has_parent_path() && r != r.root_path()) r = r.parent_path();
    return r.string();
  }

  RunConfig parse(const std::string& text) const {
    YAML::Node root;
    try {
      root = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      fail(e.mark, "", "YAML syntax error: " + e.msg);
    }
    RunConfig c;
    c.source = file_;
    c.config_dir = fs::absolute(fs::path(file_)).parent_path().lexically_normal().string();
    if (root.IsNull()) fail(YAML::Mark::null_mark(), "", "empty config; expected a mapping with images, grid, camera and output");
    check_map(root, "",
              {"images", "grid", "polarity", "locator", "locators", "camera", "output", "truth", "threads", "allow_truncated",
               "outliers", "loss", "bias", "detection", "uncertainty_range_m", "cameras", "pair_by", "max_iterations"},
              {});
    // One camera (images + camera) or a rig (cameras), not both.
    const bool rig = static_cast<bool>(root["cameras"]);
    for (const char* key : {"images", "camera"}) {
      if (rig && root[key])
        fail(root[key], key,
             "a rig config gives its images and lens per camera (cameras[i].images, cameras[i].camera): give "
             "either 'images' and 'camera' (one camera) or 'cameras' (a rig), not both");
      if (!rig && !root[key]) fail(root, key, "missing required key");
    }
    for (const char* key : {"grid", "output"})
      if (!root[key]) fail(root, key, "missing required key");
    for (const char* key : {"pair_by", "max_iterations"})
      if (!rig && root[key])
        fail(root[key], key,
             std::string("only for a rig (cameras:)") +
                 (std::string(key) == "max_iterations" ? "; one camera's is camera.max_iterations" : ""));

    if (!rig) c.images = parse_images(root["images"], "images", c.config_dir);

    // grid: ours, or a target file of another tool (grid.from)
    const YAML::Node grid = root["grid"];
    if (grid.IsMap() && grid["from"]) {
      parse_grid_from(grid, c);
    } else {
      check_map(grid, "grid", {"kind", "cols", "rows", "spacing_m", "radius_m", "from", "warp"},
                {"kind", "cols", "rows", "spacing_m", "radius_m"});
      c.grid.kind = *grid_kind_from_string(get_choice(grid["kind"], "grid.kind", {"symmetric", "asymmetric", "hexagonal"}));
      c.grid.cols = get_int(grid["cols"], "grid.cols", 2);
      c.grid.rows = get_int(grid["rows"], "grid.rows", 2);
      c.grid.spacing_m = get_positive(grid["spacing_m"], "grid.spacing_m");
      c.grid.radius_m = get_positive(grid["radius_m"], "grid.radius_m");
    }
    // Nearest neighbouring centres (docs/conventions.md): s for symmetric and hexagonal, s*sqrt(2) for asymmetric.
    const YAML::Node radius_node = grid["radius_m"] ? grid["radius_m"] : grid;
    const double neighbour = c.grid.kind == GridKind::asymmetric ? c.grid.spacing_m * std::sqrt(2.0) : c.grid.spacing_m;
    if (!(c.grid.radius_m < neighbour / 2.0)) {
      std::ostringstream s;
      s << "expected a radius below half the distance between neighbouring centres (" << neighbour / 2.0
        << " m for this " << to_string(c.grid.kind) << " grid), got " << c.grid.radius_m << "; dots would touch";
      fail(radius_node, "grid.radius_m", s.str());
    }
    if (const YAML::Node w = grid["warp"]; w && !w.IsNull()) {
      if (!w.IsScalar() || !YAML::convert<bool>::decode(w, c.calibration.board_warp))
        fail(w, "grid.warp", "expected true or false, got " + describe(w));
    }
    std::string why;
    if (!c.grid.IsValid(&why)) fail(grid, "grid", why);

    // polarity
    if (const YAML::Node p = root["polarity"]; p && !p.IsNull()) c.polarity = get_polarity(p, "polarity");

    // locator / locators
    const std::vector<std::string> names = locator_names();
    const YAML::Node loc = root["locator"], locs = root["locators"];
    if (loc && locs) fail(locs, "locators", "give either 'locator' or 'locators', not both");
    if (loc) {
      c.locators.push_back(get_choice(loc, "locator", names));
    } else if (locs) {
      if (!locs.IsSequence() || locs.size() == 0)
        fail(locs, "locators", "expected a non-empty list of locator names (" + join(names) + "), got " + describe(locs));
      std::set<std::string> seen;
      for (std::size_t i = 0; i < locs.size(); ++i) {
        const std::string key = "locators[" + std::to_string(i) + "]";
        const std::string s = get_choice(locs[i], key, names);
        if (!seen.insert(s).second) fail(locs[i], key, "locator '" + s + "' is listed twice");
        c.locators.push_back(s);
      }
    } else {
      c.locators.push_back(default_locator_name());
    }

    // camera
    if (!rig) parse_camera(root["camera"], "camera", &c.calibration);
    if (const YAML::Node it = root["max_iterations"]; it && !it.IsNull())
      c.calibration.max_iterations = get_int(it, "max_iterations", 1);

    // output, truth, threads, bias
    c.output_dir = resolve(c.config_dir, get_string(root["output"], "output"));
    if (const YAML::Node t = root["truth"]; t && !t.IsNull()) c.truth_path = resolve(c.config_dir, get_string(t, "truth"));
    if (const YAML::Node t = root["threads"]; t && !t.IsNull()) c.threads = get_int(t, "threads", 0);
    if (const YAML::Node t = root["allow_truncated"]; t && !t.IsNull()) {
      if (!t.IsScalar() || !YAML::convert<bool>::decode(t, c.allow_truncated))
        fail(t, "allow_truncated", "expected true or false, got " + describe(t));
    }
    if (const YAML::Node b = root["bias"]; b && !b.IsNull())
      c.calibration.bias = get_choice(b, "bias", {"none", "model"}) == "model" ? BiasCorrection::model : BiasCorrection::none;

    // detection
    if (const YAML::Node d = root["detection"]; d && !d.IsNull()) {
      check_map(d, "detection", {"partial"}, {});
      if (const YAML::Node p = d["partial"]; p && !p.IsNull())
        c.partial = get_choice(p, "detection.partial", {"true", "false"}) == "true";
    }

    // uncertainty_range_m: null (or absent) = at infinity
    if (const YAML::Node u = root["uncertainty_range_m"]; u && !u.IsNull()) {
      const double r = get_double(u, "uncertainty_range_m", "a positive number of metres (or null: infinity)");
      if (!(r > 0.0) || !std::isfinite(r))
        fail(u, "uncertainty_range_m", "expected a positive number of metres (or null: infinity), got " + u.Scalar());
      c.uncertainty_range_m = r;
    }

    // outliers
    if (const YAML::Node o = root["outliers"]; o && !o.IsNull()) {
      check_map(o, "outliers", {"k_sigma", "max_rounds", "min_px"}, {"k_sigma"});
      const double k = get_double(o["k_sigma"], "outliers.k_sigma", "a number >= 1");
      if (!(k >= 1.0)) fail(o["k_sigma"], "outliers.k_sigma", "expected a number >= 1, got " + o["k_sigma"].Scalar() + " (below 1 rejects most points)");
      c.calibration.outlier_k_sigma = k;
      if (o["max_rounds"]) c.calibration.max_outlier_rounds = get_int(o["max_rounds"], "outliers.max_rounds", 1);
      if (o["min_px"]) {
        const double m = get_double(o["min_px"], "outliers.min_px", "a number of pixels >= 0");
        if (!(m >= 0.0)) fail(o["min_px"], "outliers.min_px", "expected a number of pixels >= 0, got " + o["min_px"].Scalar());
        c.calibration.outlier_min_px = m;
      }
    }

    // loss
    if (const YAML::Node l = root["loss"]; l && !l.IsNull()) {
      check_map(l, "loss", {"kind", "scale_px"}, {"kind"});
      const std::string kind = get_choice(l["kind"], "loss.kind", {"none", "huber", "cauchy"});
      c.calibration.loss = kind == "huber" ? RobustLoss::huber : kind == "cauchy" ? RobustLoss::cauchy : RobustLoss::none;
      if (l["scale_px"]) {
        const double s = get_double(l["scale_px"], "loss.scale_px", "a positive number (pixels)");
        if (!(s > 0.0)) fail(l["scale_px"], "loss.scale_px", "expected a positive number (pixels), got " + l["scale_px"].Scalar());
        c.calibration.loss_scale_px = s;
      }
    }

    if (!c.calibration.IsValid(&why)) fail(root, "", "invalid calibration options: " + why);
    if (rig) parse_rig(root, c);  // last: each camera starts from the shared options above
    return c;
  }

 private:
  Polarity get_polarity(const YAML::Node& n, const std::string& key) const {
    const std::string s = get_choice(n, key, {"dark", "light", "auto"});
    return s == "dark" ? Polarity::dark : s == "light" ? Polarity::light : Polarity::automatic;
  }

  // images: a glob or a list of globs, relative to the config's directory.
  std::vector<std::string> parse_images(const YAML::Node& images, const std::string& key, const std::string& dir) const {
    std::vector<std::string> out;
    if (images.IsScalar()) {
      out.push_back(resolve(dir, get_string(images, key)));
    } else if (images.IsSequence()) {
      if (images.size() == 0) fail(images, key, "expected at least one glob or file, got an empty list");
      for (std::size_t i = 0; i < images.size(); ++i)
        out.push_back(resolve(dir, get_string(images[i], key + "[" + std::to_string(i) + "]")));
    } else {
      fail(images, key, "expected a glob or a list of globs, got " + describe(images));
    }
    return out;
  }

  // camera: {model, fix, max_iterations}: the lens and what it holds fixed, into `opt`.
  // In a rig (`rig`), max_iterations belongs to the joint solve (the top level's).
  void parse_camera(const YAML::Node& cam, const std::string& key, CalibrationOptions* opt, bool rig = false) const {
    check_map(cam, key, {"model", "fix", "max_iterations"}, {"model"});
    std::vector<std::string> models;
    for (const LensModelInfo& m : lens_models()) models.push_back(m.name);
    const CameraModel model = *camera_model_from_string(get_choice(cam["model"], key + ".model", models));
    opt->model = model;
    if (const YAML::Node fix = cam["fix"]; fix && !fix.IsNull()) parse_fix(fix, model, *opt, key + ".fix");
    if (const YAML::Node it = cam["max_iterations"]; it && !it.IsNull()) {
      if (rig) fail(it, key + ".max_iterations", "a rig is solved as one problem: set the top-level max_iterations");
      opt->max_iterations = get_int(it, key + ".max_iterations", 1);
    }
  }

  // cameras: [{name, images, camera, polarity?}, ...] (config.hpp), pair_by.
  void parse_rig(const YAML::Node& root, RunConfig& c) const {
    const YAML::Node cams = root["cameras"];
    if (!cams.IsSequence() || cams.size() < 2)
      fail(cams, "cameras",
           "expected a list of at least 2 cameras ({name, images, camera}), got " +
               (cams.IsSequence() ? "a list of " + std::to_string(cams.size()) : describe(cams)) +
               "; one camera is the top-level images and camera");
    std::map<std::string, std::size_t> index_of;
    for (std::size_t i = 0; i < cams.size(); ++i) {
      const YAML::Node e = cams[i];
      const std::string key = "cameras[" + std::to_string(i) + "]";
      check_map(e, key, {"name", "images", "camera", "polarity"}, {"name", "images", "camera"});
      RigCameraConfig rc;
      rc.name = get_string(e["name"], key + ".name");
      if (!is_usable_camera_name(rc.name))
        fail(e["name"], key + ".name",
             "expected a name usable in file names (up to 64 letters, digits, '_', '-', '.', not starting with "
             "'.'), got '" + rc.name + "'");
      if (const auto [it, fresh] = index_of.emplace(rc.name, i); !fresh)
        fail(e["name"], key + ".name",
             "camera name '" + rc.name + "' is already used by cameras[" + std::to_string(it->second) +
                 "]; names must be unique (they name the output files)");
      rc.images = parse_images(e["images"], key + ".images", c.config_dir);
      rc.images_at = where(e["images"].Mark());
      rc.polarity = e["polarity"] && !e["polarity"].IsNull() ? get_polarity(e["polarity"], key + ".polarity") : c.polarity;
      CalibrationOptions lens;
      parse_camera(e["camera"], key + ".camera", &lens, true);
      rc.calibration = with_lens(c.calibration, lens);
      std::string why;
      if (!rc.calibration.IsValid(&why)) fail(e["camera"], key + ".camera", "invalid calibration options: " + why);
      c.cameras.push_back(std::move(rc));
    }
    if (const YAML::Node p = root["pair_by"]; p && !p.IsNull())
      c.pair_by = get_choice(p, "pair_by", {"order", "stem"}) == "stem" ? RigPairing::stem : RigPairing::order;
  }

  std::string where(const YAML::Mark& mark) const { return io_detail::location(file_, mark); }

  // A positive finite number, metres.

  double get_positive(const YAML::Node& n, const std::string& key) const {
    const double v = get_double(n, key, "a positive number (metres)");
    if (!(v > 0.0)) fail(n, key, "expected a positive number (metres), got " + n.Scalar());
    return v;
  }

  // grid: {from: FILE, unit_m | spacing_m | radius_m}: a BoofCV or Kalibr target file,
  // relative to the config's directory (target_formats.hpp). BoofCV's sizes are in an
  // arbitrary unit: unit_m (metres per unit) or spacing_m (the centre distance in metres,
  // the dot size scaled with it) gives the scale. Kalibr's file has no dot size: radius_m.
  void parse_grid_from(const YAML::Node& grid, RunConfig& c) const {
    check_map(grid, "grid", {"from", "unit_m", "spacing_m", "radius_m", "warp"}, {"from"});
    c.grid_file = resolve(c.config_dir, get_string(grid["from"], "grid.from"));
    TargetFile target;
    try {
      target = read_target_file(c.grid_file);
    } catch (const Error& e) {
      // Like every config error: the config, its line and the key first, then the target
      // file's own message (which names that file, and its line where it has one).
      fail(grid["from"], "grid.from", e.what());
    }
    c.grid = target.grid;
    const YAML::Node unit = grid["unit_m"], spacing = grid["spacing_m"], radius = grid["radius_m"];
    if (target.format == TargetFormat::boofcv) {
      if (radius) fail(radius, "grid.radius_m", "the BoofCV target " + c.grid_file + " gives the dot size; give only unit_m or spacing_m");
      if (unit && spacing) fail(spacing, "grid.spacing_m", "give either unit_m or spacing_m, not both");
      if (!unit && !spacing)
        fail(grid, "grid.unit_m",
             "the BoofCV target " + c.grid_file + " gives its sizes in an arbitrary unit (centre distance " +
                 format_number(target.grid.spacing_m) +
                 "): set unit_m (metres per unit, e.g. 0.01 for centimetres) or spacing_m (the centre distance in metres)");
      const double scale = unit ? get_positive(unit, "grid.unit_m") : get_positive(spacing, "grid.spacing_m") / target.grid.spacing_m;
      c.grid.spacing_m = target.grid.spacing_m * scale;
      c.grid.radius_m = target.grid.radius_m * scale;
    } else {
      if (unit) fail(unit, "grid.unit_m", "the Kalibr target " + c.grid_file + " is in metres (spacingMeters); unit_m does not apply");
      if (spacing) fail(spacing, "grid.spacing_m", "the Kalibr target " + c.grid_file + " gives the spacing (spacingMeters)");
      if (!radius)
        fail(grid, "grid.radius_m", "the Kalibr target " + c.grid_file + " gives no dot size: set radius_m (the dot radius in metres)");
      c.grid.radius_m = get_positive(radius, "grid.radius_m");
    }
  }

  static std::string format_number(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  }

  void parse_fix(const YAML::Node& fix, CameraModel model, CalibrationOptions& opt, const std::string& fix_key) const {
    if (!fix.IsSequence()) fail(fix, fix_key, "expected a list of parameter names, got " + describe(fix));
    // Distortion names in camera_models.hpp order, per model; index = 4 + position.
    const LensModelInfo& info = lens_model_info(model);
    const std::vector<std::string> dist(info.param_names.begin() + 4, info.param_names.end());
    const std::vector<std::string> all = {"principal_point", "aspect_ratio", "tangential", "k1", "k2", "k3",
                                          "k4", "k5", "k6", "p1", "p2"};
    const std::string model_name = to_string(model);
    auto index_of = [&](const std::string& name) {
      return static_cast<int>(std::find(dist.begin(), dist.end(), name) - dist.begin());
    };
    auto add = [&](int i) {
      if (std::find(opt.fixed_params.begin(), opt.fixed_params.end(), i) == opt.fixed_params.end()) opt.fixed_params.push_back(i);
    };
    for (std::size_t i = 0; i < fix.size(); ++i) {
      const std::string key = fix_key + "[" + std::to_string(i) + "]";
      const std::string name = get_choice(fix[i], key, all);
      if (name == "principal_point") {
        opt.fix_principal_point = true;
      } else if (name == "aspect_ratio") {
        opt.fix_aspect_ratio = true;
      } else if (name == "tangential") {
        if (index_of("p1") == static_cast<int>(dist.size()))
          fail(fix[i], key, "model '" + model_name + "' has no tangential coefficients (p1, p2)");
        add(4 + index_of("p1"));
        add(4 + index_of("p2"));
      } else if (info.fix_k3_param >= 0 && info.param_index(name) == info.fix_k3_param) {
        opt.fix_k3 = true;
      } else {
        const int j = index_of(name);
        if (j == static_cast<int>(dist.size()))
          fail(fix[i], key, "model '" + model_name + "' has no parameter '" + name + "'" +
                                (dist.empty() ? "" : " (it has " + join(dist) + ")"));
        add(4 + j);
      }
    }
    std::sort(opt.fixed_params.begin(), opt.fixed_params.end());
  }

  std::string file_;
};

}  // namespace

RunConfig parse_config(const std::string& yaml_text, const std::string& path_for_messages) {
  return Parser(path_for_messages).parse(yaml_text);
}

RunConfig load_config(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open config file");
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw Error(path + ": cannot read config file");
  return parse_config(s.str(), path);
}

namespace {

// glob(3) over `patterns`: all matches, sorted, duplicates removed. `where` and `key` name
// the config's place for the error.
std::vector<std::string> expand_globs(const std::vector<std::string>& patterns, const std::string& where,
                                      const std::string& key) {
  std::vector<std::string> files;
  for (const std::string& pattern : patterns) {
    glob_t g{};
    const int rc = glob(pattern.c_str(), 0, nullptr, &g);
    if (rc == 0) {
      for (std::size_t i = 0; i < g.gl_pathc; ++i) files.emplace_back(g.gl_pathv[i]);
    }
    globfree(&g);
    if (rc == GLOB_NOMATCH) throw Error(where + ": " + key + ": pattern '" + pattern + "' matches no file");
    if (rc != 0) throw Error(where + ": " + key + ": cannot expand pattern '" + pattern + "' (read error or out of memory)");
  }
  std::sort(files.begin(), files.end());
  files.erase(std::unique(files.begin(), files.end()), files.end());
  return files;
}

}  // namespace

std::vector<std::string> expand_image_globs(const RunConfig& config) {
  if (config.is_rig())
    throw Error(config.source + ": lists cameras (a rig): its images are per camera (pair_rig_images(); "
                "calib_circles calibrate runs a rig, docs/rigs.md)");
  return expand_globs(config.images, config.source, "images");
}

bool is_usable_camera_name(const std::string& name) {
  return !name.empty() && name.size() <= 64 && name.front() != '.' &&
         std::all_of(name.begin(), name.end(), [](char ch) {
           return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' || ch == '.';
         });
}

std::string rig_stem_key(const std::string& path, const std::string& camera_name) {
  std::string stem = fs::path(path).filename().string();
  if (const std::size_t dot = stem.rfind('.'); dot != std::string::npos && dot > 0) stem.erase(dot);
  const std::size_t at = camera_name.empty() ? std::string::npos : stem.find(camera_name);
  if (at == std::string::npos) return stem;
  auto separator = [&](std::size_t i) { return i < stem.size() && std::string("_-. ").find(stem[i]) != std::string::npos; };
  std::size_t begin = at, end = at + camera_name.size();
  if (separator(end)) ++end;
  else if (begin > 0 && separator(begin - 1)) --begin;
  return stem.erase(begin, end - begin);
}

RigImages pair_rig_images(const RunConfig& config) {
  const std::size_t n = config.cameras.size();
  std::vector<std::vector<std::string>> files(n);
  auto key_of = [](std::size_t c) { return "cameras[" + std::to_string(c) + "].images"; };
  for (std::size_t c = 0; c < n; ++c) files[c] = expand_globs(config.cameras[c].images, config.cameras[c].images_at, key_of(c));
  RigImages out;
  out.paths.resize(n);
  if (config.pair_by == RigPairing::order) {
    for (std::size_t c = 1; c < n; ++c)
      if (files[c].size() != files[0].size())
        throw Error(config.cameras[c].images_at + ": " + key_of(c) + ": " + std::to_string(files[c].size()) +
                    " images for camera '" + config.cameras[c].name + "', but camera '" + config.cameras[0].name +
                    "' (cameras[0]) has " + std::to_string(files[0].size()) +
                    "; with pair_by: order the i-th images (sorted) of every camera are one instant, so the counts "
                    "must agree (pair_by: stem pairs them by file name instead)");
    for (std::size_t i = 0; i < files[0].size(); ++i) out.instants.push_back(std::to_string(i));
    out.paths = files;
    return out;
  }
  std::map<std::string, std::vector<std::string>> by_key;  // stem key -> per camera: its image or ""
  for (std::size_t c = 0; c < n; ++c) {
    for (const std::string& f : files[c]) {
      const std::string key = rig_stem_key(f, config.cameras[c].name);
      std::vector<std::string>& slot = by_key[key];
      slot.resize(n);
      if (!slot[c].empty())
        throw Error(config.cameras[c].images_at + ": " + key_of(c) + ": '" + slot[c] + "' and '" + f +
                    "' have the same stem key '" + key + "' (pair_by: stem pairs the images of the cameras by the "
                    "file name without the camera's name); one camera has one image per instant");
      slot[c] = f;
    }
  }
  for (const auto& [key, slot] : by_key) {
    out.instants.push_back(key);
    for (std::size_t c = 0; c < n; ++c) out.paths[c].push_back(slot[c]);
  }
  return out;
}

}  // namespace circlecal
