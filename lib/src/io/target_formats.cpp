// BoofCV and Kalibr target files -> GridSpec (docs/conventions.md, "Target files of other
// tools"). Unknown keys are ignored: these files belong to other tools, whose versions add
// fields; the keys we need are checked strictly.

#include <circlecal/target_formats.hpp>

#include <circlecal/error.hpp>

#include "io/yaml_located.hpp"

#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace circlecal {
namespace {

const char* const kBoofcvKey = "boofcv.alg.fiducial.calib.ConfigCalibrationTarget";
constexpr std::uintmax_t kMaxTargetFileBytes = 1 << 20;

class TargetParser {
 public:
  explicit TargetParser(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const YAML::Mark& mark, const std::string& key, const std::string& what) const {
    io_detail::throw_at(file_, mark, key, what);
  }

  // n[key], failing at `parent` when it is missing.
  YAML::Node require(const YAML::Node& parent, const std::string& key, const std::string& path) const {
    const YAML::Node n = parent[key];
    if (!n) fail(parent.Mark(), path, "missing required key");
    return n;
  }

  int get_int(const YAML::Node& n, const std::string& key, int min) const {
    int v = 0;
    if (!n.IsScalar() || !YAML::convert<int>::decode(n, v) || v < min)
      fail(n.Mark(), key, "expected an integer >= " + std::to_string(min) + ", got " + io_detail::describe(n));
    return v;
  }

  double get_positive(const YAML::Node& n, const std::string& key) const {
    double v = 0.0;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v) || !(v > 0.0))
      fail(n.Mark(), key, "expected a positive number, got " + io_detail::describe(n));
    return v;
  }


  TargetFile parse(const std::string& text) const {
    YAML::Node root;
    try {
      root = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      fail(e.mark, "", "YAML syntax error: " + e.msg);
    }
    if (!root.IsMap())
      fail(root.Mark(), "", "expected a BoofCV calibration_target.yaml or a Kalibr target YAML (a mapping), got " + io_detail::describe(root));
    if (root[kBoofcvKey]) return parse_boofcv(root[kBoofcvKey]);
    if (root["target_type"]) return parse_kalibr(root);
    fail(root.Mark(), "",
         std::string("not a target file circlecal knows: expected BoofCV's key '") + kBoofcvKey +
             "' or Kalibr's key 'target_type'");
  }

 private:
  TargetFile parse_boofcv(const YAML::Node& cfg) const {
    const std::string base = kBoofcvKey;
    if (!cfg.IsMap()) fail(cfg.Mark(), base, "expected a mapping, got " + io_detail::describe(cfg));
    const YAML::Node type = require(cfg, "type", base + ".type");
    const YAML::Node grid = require(cfg, "grid", base + ".grid");
    if (!grid.IsMap()) fail(grid.Mark(), base + ".grid", "expected a mapping, got " + io_detail::describe(grid));
    const std::string t = type.IsScalar() ? type.Scalar() : "";
    if (t != "CIRCLE_GRID" && t != "CIRCLE_HEXAGONAL")
      fail(type.Mark(), base + ".type",
           "expected CIRCLE_GRID or CIRCLE_HEXAGONAL (the circle targets circlecal reads), got " + io_detail::describe(type));
    const std::string g = base + ".grid.";
    const int num_rows = get_int(require(grid, "numRows", g + "numRows"), g + "numRows", 2);
    const int num_cols = get_int(require(grid, "numCols", g + "numCols"), g + "numCols", 2);
    // ConfigGridDimen (BoofCV >= 0.38) writes shapeDistance/shapeSize; the older
    // ConfigCircle*Grid classes centerDistance/circleDiameter.
    auto either = [&](const char* now, const char* old) {
      if (grid[now]) return std::make_pair(grid[now], g + now);
      if (grid[old]) return std::make_pair(grid[old], g + old);
      fail(grid.Mark(), g + now, std::string("missing required key (or the older '") + old + "')");
    };
    const auto [distance_node, distance_key] = either("shapeDistance", "centerDistance");
    const auto [size_node, size_key] = either("shapeSize", "circleDiameter");
    const double distance = get_positive(distance_node, distance_key);
    const double diameter = get_positive(size_node, size_key);

    TargetFile out;
    out.format = TargetFormat::boofcv;
    out.summary = "BoofCV " + t + " numRows " + std::to_string(num_rows) + " numCols " + std::to_string(num_cols);
    if (t == "CIRCLE_GRID") {
      out.grid.kind = GridKind::symmetric;
      out.grid.cols = num_cols;
      out.grid.rows = num_rows;
    } else {
      std::string why;
      const auto hex = boofcv_hexagonal_grid(num_rows, num_cols, &why);
      if (!hex) fail(grid.Mark(), base + ".grid", why);
      out.grid = *hex;
    }
    out.grid.spacing_m = distance;
    out.grid.radius_m = diameter / 2.0;
    if (!(diameter < distance))
      fail(size_node.Mark(), size_key, "dot diameter " + size_node.Scalar() + " is not below the centre distance " +
                                           distance_node.Scalar() + ": dots would touch");
    std::string why;
    if (!out.grid.IsValid(&why)) fail(grid.Mark(), base + ".grid", why);
    return out;
  }

  TargetFile parse_kalibr(const YAML::Node& root) const {
    const YAML::Node type = root["target_type"];
    if (!type.IsScalar() || type.Scalar() != "circlegrid")
      fail(type.Mark(), "target_type",
           "expected 'circlegrid' (the Kalibr target circlecal reads; aprilgrid and checkerboard are not circle grids), got " +
               io_detail::describe(type));
    TargetFile out;
    out.format = TargetFormat::kalibr;
    out.metric = true;
    const int rows = get_int(require(root, "targetRows", "targetRows"), "targetRows", 2);
    const int cols = get_int(require(root, "targetCols", "targetCols"), "targetCols", 2);
    const double spacing = get_positive(require(root, "spacingMeters", "spacingMeters"), "spacingMeters");
    bool asymmetric = false;
    if (const YAML::Node a = root["asymmetricGrid"]; a && !a.IsNull()) {
      if (!a.IsScalar() || !YAML::convert<bool>::decode(a, asymmetric))
        fail(a.Mark(), "asymmetricGrid", "expected True or False, got " + io_detail::describe(a));
    }
    out.grid.kind = asymmetric ? GridKind::asymmetric : GridKind::symmetric;
    out.grid.cols = cols;
    out.grid.rows = rows;
    out.grid.spacing_m = spacing;
    out.grid.radius_m = 0.0;
    if (std::string why; !out.grid.GridPattern::IsValid(&why)) fail(root.Mark(), "", why);
    out.summary = std::string("Kalibr circlegrid targetCols ") + std::to_string(cols) + " targetRows " +
                  std::to_string(rows) + (asymmetric ? " asymmetricGrid True" : " asymmetricGrid False");
    return out;
  }

  std::string file_;
};

bool parse_pair(std::string_view s, int* a, int* b) {
  const auto x = s.find('x');
  if (x == std::string_view::npos) return false;
  auto one = [](std::string_view t, int* out) {
    const auto r = std::from_chars(t.data(), t.data() + t.size(), *out);
    return !t.empty() && r.ec == std::errc() && r.ptr == t.data() + t.size();
  };
  return one(s.substr(0, x), a) && one(s.substr(x + 1), b);
}

}  // namespace

TargetFile parse_target_file(const std::string& yaml_text, const std::string& path_for_messages) {
  return TargetParser(path_for_messages).parse(yaml_text);
}

TargetFile read_target_file(const std::string& path) {
  // Only a regular file of sane size: a config (or a fuzzer) may name /dev/zero or a FIFO.
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    if (std::filesystem::exists(path, ec)) throw Error(path + ": cannot read target file: not a regular file");
    throw Error(path + ": cannot open target file");
  }
  if (std::filesystem::file_size(path, ec) > kMaxTargetFileBytes)
    throw Error(path + ": cannot read target file: larger than 1 MiB, not a target description");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open target file");
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw Error(path + ": cannot read target file");
  return parse_target_file(s.str(), path);
}

std::optional<GridSpec> boofcv_hexagonal_grid(int num_rows, int num_cols, std::string* error) {
  auto fail = [&](const std::string& m) -> std::optional<GridSpec> {
    if (error) *error = m;
    return std::nullopt;
  };
  if (num_rows < 4 || num_cols < 2)
    return fail("BoofCV CIRCLE_HEXAGONAL numRows " + std::to_string(num_rows) + " numCols " + std::to_string(num_cols) +
                ": needs numRows >= 4 and numCols >= 2");
  if (num_rows % 2 != 0)
    return fail("BoofCV CIRCLE_HEXAGONAL with an odd numRows (" + std::to_string(num_rows) +
                ") has columns of alternating length; circlecal's hexagonal grids need an even numRows");
  GridSpec g;
  g.kind = GridKind::hexagonal;
  g.cols = num_rows / 2;
  g.rows = num_cols;
  if (std::string why; !g.GridPattern::IsValid(&why)) return fail(why);
  return g;
}

std::optional<GridPattern> parse_grid_notation(std::string_view text, std::string* error) {
  auto fail = [&](const std::string& m) -> std::optional<GridPattern> {
    if (error) *error = m;
    return std::nullopt;
  };
  for (const std::string_view prefix : {std::string_view("boofcv-grid:"), std::string_view("boofcv-hexagonal:")}) {
    if (text.substr(0, prefix.size()) != prefix) continue;
    const std::string_view size = text.substr(prefix.size());
    int num_rows = 0, num_cols = 0;
    if (!parse_pair(size, &num_rows, &num_cols))
      return fail("expected BoofCV's numRowsxnumCols after '" + std::string(prefix) + "', e.g. " + std::string(prefix) +
                  (prefix == "boofcv-grid:" ? "8x10" : "24x28") + "; got '" + std::string(size) + "'");
    if (prefix == "boofcv-hexagonal:") return boofcv_hexagonal_grid(num_rows, num_cols, error);
    GridPattern g;
    g.kind = GridKind::symmetric;
    g.cols = num_cols;
    g.rows = num_rows;
    if (std::string why; !g.IsValid(&why)) return fail(why);
    return g;
  }
  auto g = parse_grid_size(text, error);
  if (!g && error && text.find("boofcv") == std::string_view::npos)
    *error += "; or BoofCV's boofcv-grid:ROWSxCOLS, boofcv-hexagonal:ROWSxCOLS";
  return g;
}

}  // namespace circlecal
