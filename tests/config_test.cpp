// Run configuration files: parsing, validation messages with file:line:col, paths, globs.

#include <circlecal/config.hpp>
#include <circlecal/error.hpp>
#include <circlecal/batch.hpp>
#include <circlecal/locate.hpp>
#include <circlecal/target_formats.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace circlecal {
namespace {

const char* const kFile = "/cfg/run.yaml";

// A valid config; line numbers matter for the tests below.
const char* const kValid =
    "images: [\"imgs/*.png\"]\n"                                                   // 1
    "grid: {kind: symmetric, cols: 12, rows: 9, spacing_m: 0.02, radius_m: 0.006}\n"  // 2
    "polarity: dark\n"                                                              // 3
    "locator: model_fit\n"                                                          // 4
    "camera: {model: opencv5, fix: [k3, principal_point, aspect_ratio, tangential]}\n"  // 5
    "output: out/\n"                                                                // 6
    "truth: ../data/truth.json\n"                                                   // 7
    "threads: 2\n"                                                                  // 8
    "outliers: {k_sigma: 3, max_rounds: 5}\n"                                       // 9
    "loss: {kind: huber, scale_px: 1.5}\n"                                          // 10
    "bias: model\n";                                                                // 11

// The error message of parsing `text`, or "" when it parses.
std::string error_of(const std::string& text) {
  try {
    parse_config(text, kFile);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// kValid with line `line` (1-based) replaced.
std::string with_line(int line, const std::string& replacement) {
  std::string text = kValid, out;
  std::size_t start = 0;
  for (int i = 1; start < text.size(); ++i) {
    const std::size_t end = text.find('\n', start);
    out += (i == line ? replacement : text.substr(start, end - start)) + "\n";
    start = end + 1;
  }
  return out;
}

#define EXPECT_ERROR_HAS(text, substring)                   \
  do {                                                      \
    const std::string msg_ = error_of(text);                \
    EXPECT_NE(msg_.find(substring), std::string::npos)      \
        << "message: '" << msg_ << "'\nexpected: " << (substring); \
  } while (0)

TEST(Config, ParsesEveryKey) {
  const RunConfig c = parse_config(kValid, kFile);
  ASSERT_EQ(c.images.size(), 1u);
  EXPECT_EQ(c.images[0], "/cfg/imgs/*.png");
  EXPECT_EQ(c.grid.kind, GridKind::symmetric);
  EXPECT_EQ(c.grid.cols, 12);
  EXPECT_EQ(c.grid.rows, 9);
  EXPECT_DOUBLE_EQ(c.grid.spacing_m, 0.02);
  EXPECT_DOUBLE_EQ(c.grid.radius_m, 0.006);
  EXPECT_EQ(c.polarity, Polarity::dark);
  EXPECT_EQ(c.locators, std::vector<std::string>{"model_fit"});
  EXPECT_EQ(c.calibration.model, CameraModel::opencv5);
  EXPECT_TRUE(c.calibration.fix_k3);
  EXPECT_TRUE(c.calibration.fix_principal_point);
  EXPECT_TRUE(c.calibration.fix_aspect_ratio);
  EXPECT_EQ(c.calibration.fixed_params, (std::vector<int>{6, 7}));  // p1 p2
  EXPECT_EQ(c.output_dir, "/cfg/out");
  EXPECT_EQ(c.truth_path, "/data/truth.json");
  EXPECT_EQ(c.threads, 2);
  EXPECT_DOUBLE_EQ(c.calibration.outlier_k_sigma, 3.0);
  EXPECT_EQ(c.calibration.max_outlier_rounds, 5);
  EXPECT_EQ(c.calibration.loss, RobustLoss::huber);
  EXPECT_DOUBLE_EQ(c.calibration.loss_scale_px, 1.5);
  EXPECT_EQ(c.calibration.bias, BiasCorrection::model);
}

TEST(Config, OptionalKeysDefault) {
  const RunConfig c = parse_config(
      "images: a.png\ngrid: {kind: hexagonal, cols: 3, rows: 4, spacing_m: 1, radius_m: 0.2}\n"
      "camera: {model: pinhole}\noutput: o\n",
      "rel/dir/c.yaml");
  EXPECT_EQ(c.images.size(), 1u);
  EXPECT_EQ(c.locators, std::vector<std::string>{default_locator_name()});
  EXPECT_EQ(c.polarity, Polarity::automatic);
  EXPECT_TRUE(c.truth_path.empty());
  EXPECT_EQ(c.threads, 0);
  EXPECT_EQ(c.calibration.bias, BiasCorrection::model);
  EXPECT_EQ(c.calibration.loss, RobustLoss::none);
  EXPECT_EQ(c.calibration.outlier_k_sigma, 0.0);
  // A relative config path resolves against the current directory.
  const std::string dir = (std::filesystem::current_path() / "rel/dir").lexically_normal().string();
  EXPECT_EQ(c.config_dir, dir);
  EXPECT_EQ(c.images[0], dir + "/a.png");
  EXPECT_EQ(c.output_dir, dir + "/o");
}

TEST(Config, LocatorsListForComparison) {
  const RunConfig c = parse_config(with_line(4, "locators: [model_fit, centroid]"), kFile);
  EXPECT_EQ(c.locators, (std::vector<std::string>{"model_fit", "centroid"}));
  EXPECT_ERROR_HAS(with_line(4, "locators: [model_fit, nope]"), "/cfg/run.yaml:4:23: locators[1]: expected one of");
  EXPECT_ERROR_HAS(with_line(4, "locators: []"), "/cfg/run.yaml:4:11: locators:");
  EXPECT_ERROR_HAS(with_line(3, "locators: [centroid]"), "locators: give either");
}

TEST(Config, WrongTypesAndValuesNameKeyAndLine) {
  EXPECT_ERROR_HAS(with_line(2, "grid:\n  kind: symmetric\n  cols: twelve\n  rows: 9\n  spacing_m: 0.02\n  radius_m: 0.006"),
                   "/cfg/run.yaml:4:9: grid.cols: expected an integer >= 2, got 'twelve'");
  EXPECT_ERROR_HAS(with_line(2, "grid: {kind: symmetric, cols: 1, rows: 9, spacing_m: 0.02, radius_m: 0.006}"),
                   "/cfg/run.yaml:2:31: grid.cols: expected an integer >= 2, got 1");
  EXPECT_ERROR_HAS(with_line(2, "grid: {kind: symmetric, cols: 3.5, rows: 9, spacing_m: 0.02, radius_m: 0.006}"),
                   "/cfg/run.yaml:2:31: grid.cols: expected an integer");
  EXPECT_ERROR_HAS(with_line(2, "grid: {kind: symmetric, cols: 4, rows: 9, spacing_m: 0, radius_m: 0.006}"),
                   "/cfg/run.yaml:2:54: grid.spacing_m: expected a positive number");
  EXPECT_ERROR_HAS(with_line(2, "grid: {kind: symmetric, cols: 4, rows: 9, spacing_m: 0.02, radius_m: 0.01}"),
                   "/cfg/run.yaml:2:70: grid.radius_m: expected a radius below half");
  EXPECT_ERROR_HAS(with_line(2, "grid: {kind: square, cols: 4, rows: 9, spacing_m: 0.02, radius_m: 0.006}"),
                   "/cfg/run.yaml:2:14: grid.kind: expected one of symmetric, asymmetric, hexagonal, got 'square'");
  EXPECT_ERROR_HAS(with_line(2, "grid: symmetric"), "/cfg/run.yaml:2:7: grid: expected a mapping, got 'symmetric'");
  EXPECT_ERROR_HAS(with_line(3, "polarity: bright"), "/cfg/run.yaml:3:11: polarity: expected one of dark, light, auto");
  EXPECT_ERROR_HAS(with_line(4, "locator: model_fitt"), "/cfg/run.yaml:4:10: locator: expected one of");
  EXPECT_ERROR_HAS(with_line(4, "locator: model_fitt"), "did you mean 'model_fit'?");
  EXPECT_ERROR_HAS(with_line(5, "camera: {model: opencv6}"), "/cfg/run.yaml:5:17: camera.model: expected one of");
  EXPECT_ERROR_HAS(with_line(5, "camera: {model: opencv5, fix: [skew]}"), "/cfg/run.yaml:5:32: camera.fix[0]: expected one of");
  EXPECT_ERROR_HAS(with_line(5, "camera: {model: pinhole, fix: [aspect_ratio, k1]}"),
                   "/cfg/run.yaml:5:46: camera.fix[1]: model 'pinhole' has no parameter 'k1'");
  EXPECT_ERROR_HAS(with_line(5, "camera: {model: fisheye4, fix: [tangential]}"),
                   "/cfg/run.yaml:5:33: camera.fix[0]: model 'fisheye4' has no tangential");
  EXPECT_ERROR_HAS(with_line(5, "camera: {model: opencv5, fix: k3}"), "/cfg/run.yaml:5:31: camera.fix: expected a list");
  EXPECT_ERROR_HAS(with_line(6, "output: [a, b]"), "/cfg/run.yaml:6:9: output: expected a non-empty string, got a list");
  EXPECT_ERROR_HAS(with_line(8, "threads: -1"), "/cfg/run.yaml:8:10: threads: expected an integer >= 0, got -1");
  EXPECT_ERROR_HAS(with_line(9, "outliers: {k_sigma: 0, max_rounds: 5}"), "/cfg/run.yaml:9:21: outliers.k_sigma: expected a number >= 1");
  EXPECT_ERROR_HAS(with_line(9, "outliers: {k_sigma: 3, max_rounds: 0}"), "/cfg/run.yaml:9:36: outliers.max_rounds: expected an integer >= 1");
  EXPECT_ERROR_HAS(with_line(10, "loss: {kind: l1}"), "/cfg/run.yaml:10:14: loss.kind: expected one of none, huber, cauchy");
  EXPECT_ERROR_HAS(with_line(10, "loss: {kind: huber, scale_px: -1}"), "/cfg/run.yaml:10:31: loss.scale_px: expected a positive number");
  EXPECT_ERROR_HAS(with_line(11, "bias: yes"), "/cfg/run.yaml:11:7: bias: expected one of none, model");
  EXPECT_ERROR_HAS(with_line(1, "images: []"), "/cfg/run.yaml:1:9: images: expected at least one");
  EXPECT_ERROR_HAS(with_line(1, "images: [a.png, {x: 1}]"), "/cfg/run.yaml:1:17: images[1]: expected a non-empty string");
}

TEST(Config, UnknownKeysAreErrorsWithSuggestion) {
  const std::string msg = error_of(with_line(4, "locater: model_fit"));
  EXPECT_NE(msg.find("/cfg/run.yaml:4:1: locater: unknown key (did you mean 'locator'?)"), std::string::npos) << msg;
  EXPECT_ERROR_HAS(with_line(2, "grid: {kind: symmetric, cols: 4, rows: 9, spacing_m: 0.02, radius_m: 0.006, radios_m: 1}"),
                   "/cfg/run.yaml:2:77: grid.radios_m: unknown key (did you mean 'radius_m'?)");
  EXPECT_ERROR_HAS(with_line(5, "camera: {model: opencv5, fixx: [k3]}"), "/cfg/run.yaml:5:26: camera.fixx: unknown key (did you mean 'fix'?)");
}

TEST(Config, MissingRequiredKeys) {
  EXPECT_ERROR_HAS(with_line(6, "# no output"), "/cfg/run.yaml:1:1: output: missing required key");
  EXPECT_ERROR_HAS(with_line(1, ""), "/cfg/run.yaml:2:1: images: missing required key");
  EXPECT_ERROR_HAS(with_line(2, "grid: {kind: symmetric, cols: 4, spacing_m: 0.02, radius_m: 0.006}"),
                   "/cfg/run.yaml:2:7: grid.rows: missing required key");
  EXPECT_ERROR_HAS(with_line(5, "camera: {fix: [k3]}"), "/cfg/run.yaml:5:9: camera.model: missing required key");
  EXPECT_NE(error_of("").find("/cfg/run.yaml: empty config"), std::string::npos);
  EXPECT_ERROR_HAS("- a\n- b\n", "/cfg/run.yaml:1:1: (top level): expected a mapping, got a list");
}

TEST(Config, DuplicatedKeysAreErrors) {
  EXPECT_ERROR_HAS(std::string(kValid) + "threads: 4\n", "/cfg/run.yaml:12:1: threads: duplicated key");
  EXPECT_ERROR_HAS(with_line(2, "grid: {kind: symmetric, cols: 4, rows: 9, cols: 5, spacing_m: 0.02, radius_m: 0.006}"),
                   "/cfg/run.yaml:2:43: grid.cols: duplicated key");
}

TEST(Config, SyntaxErrorsCarryTheMark) {
  const std::string msg = error_of("images: [a.png\ngrid: {kind: symmetric\n");
  EXPECT_EQ(msg.rfind("/cfg/run.yaml:", 0), 0u) << msg;
  EXPECT_NE(msg.find("YAML syntax error"), std::string::npos) << msg;
  const std::string msg2 = error_of("images: a.png\ngrid:\n  kind: symmetric\n    cols: 3\n");
  EXPECT_NE(msg2.find("/cfg/run.yaml:4:9: YAML syntax error"), std::string::npos) << msg2;
}

TEST(Config, ExamplesLoad) {
  for (const char* name : {"demo.yaml", "symmetric.yaml", "asymmetric.yaml", "hexagonal.yaml"}) {
    const std::string path = std::string(CIRCLECAL_SOURCE_DIR) + "/config/" + name;
    RunConfig c;
    ASSERT_NO_THROW(c = load_config(path)) << path;
    EXPECT_FALSE(c.images.empty()) << name;
    EXPECT_FALSE(c.locators.empty()) << name;
    std::string why;
    EXPECT_TRUE(c.grid.IsValid(&why)) << name << ": " << why;
    EXPECT_TRUE(c.calibration.IsValid(&why)) << name << ": " << why;
  }
  // The demo config names the rendered demo set, which is in the repository.
  const RunConfig demo = load_config(std::string(CIRCLECAL_SOURCE_DIR) + "/config/demo.yaml");
  const std::filesystem::path source = std::filesystem::path(CIRCLECAL_SOURCE_DIR).lexically_normal();
  EXPECT_EQ(demo.truth_path, (source / "data/demo/truth.json").string());
  EXPECT_TRUE(std::filesystem::exists(demo.truth_path));
  EXPECT_GE(expand_image_globs(demo).size(), 3u);
}

TEST(Config, LoadResolvesAgainstConfigDirAndExpandsGlobs) {
  test::TempDir dir;
  std::filesystem::create_directories(dir.path() / "sub/imgs");
  for (const char* f : {"sub/imgs/b.png", "sub/imgs/a.png", "sub/imgs/c.txt", "sub/one.png"}) std::ofstream(dir.path() / f) << "x";
  const std::string path = dir.file("sub/run.yaml");
  std::ofstream(path) << "images: [\"imgs/*.png\", one.png, ./imgs/a.png]\n"
                         "grid: {kind: asymmetric, cols: 4, rows: 11, spacing_m: 0.02, radius_m: 0.0135}\n"
                         "camera: {model: opencv8, fix: [k1, k6]}\n"
                         "output: ../results/\n";
  const RunConfig c = load_config(path);
  const std::string sub = (dir.path() / "sub").lexically_normal().string();
  EXPECT_EQ(c.config_dir, sub);
  EXPECT_EQ(c.images, (std::vector<std::string>{sub + "/imgs/*.png", sub + "/one.png", sub + "/imgs/a.png"}));
  EXPECT_EQ(c.output_dir, (dir.path() / "results").lexically_normal().string());
  EXPECT_EQ(c.calibration.fixed_params, (std::vector<int>{4, 11}));
  EXPECT_EQ(expand_image_globs(c),
            (std::vector<std::string>{sub + "/imgs/a.png", sub + "/imgs/b.png", sub + "/one.png"}));

  RunConfig missing = c;
  missing.images.push_back(sub + "/imgs/*.jpg");
  try {
    expand_image_globs(missing);
    ADD_FAILURE() << "no error for a pattern without matches";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find("'" + sub + "/imgs/*.jpg' matches no file"), std::string::npos) << msg;
  }
}

TEST(Config, LoadOfMissingFileThrows) {
  test::TempDir dir;
  try {
    load_config(dir.file("absent.yaml"));
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(dir.file("absent.yaml") + ": cannot open"), std::string::npos);
  }
}


// ---- grid: {from: FILE}: BoofCV and Kalibr target files (docs/conventions.md) ----------

void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// A config in `dir` whose grid line is `grid_line`.
std::string config_with_grid(const std::string& grid_line) {
  return "images: a.png\n" + grid_line + "\ncamera: {model: opencv5}\noutput: out\n";
}

std::string boofcv_target(const std::string& type, int rows, int cols, double distance, double size) {
  std::ostringstream s;
  s << "# Serialized boofcv.alg.fiducial.calib.ConfigCalibrationTarget\n"
       "BoofCV.GIT_SHA: a9ab9041d1703a9c09c31999043382e870554729\n"
       "boofcv.alg.fiducial.calib.ConfigCalibrationTarget:\n"
       "  grid:\n"
    << "    numRows: " << rows << "\n    shapeDistance: " << distance << "\n    shapeSize: " << size
    << "\n    numCols: " << cols << "\n  type: " << type << "\nBoofCV.Version: 0.39-SNAPSHOT\n";
  return s.str();
}

std::string error_of_file(const std::string& path) {
  try {
    load_config(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(ConfigTargetFile, BoofcvHexagonalAsBoofcvWritesIt) {
  test::TempDir dir;
  std::filesystem::create_directories(dir.path() / "targets");
  write_text(dir.file("targets/calibration_target.yaml"), boofcv_target("CIRCLE_HEXAGONAL", 24, 28, 1.2, 1.0));
  write_text(dir.file("run.yaml"), config_with_grid("grid: {from: targets/calibration_target.yaml, unit_m: 0.01}"));
  const RunConfig c = load_config(dir.file("run.yaml"));
  EXPECT_EQ(c.grid.kind, GridKind::hexagonal);
  EXPECT_EQ(c.grid.cols, 12);  // numRows 24 / 2 dots per column of BoofCV's = per row of ours
  EXPECT_EQ(c.grid.rows, 28);  // numCols
  EXPECT_NEAR(c.grid.spacing_m, 0.012, 1e-15);
  EXPECT_NEAR(c.grid.radius_m, 0.005, 1e-15);
  EXPECT_EQ(c.grid_file, dir.file("targets/calibration_target.yaml"));
}

TEST(ConfigTargetFile, BoofcvCircleGridScaledBySpacing) {
  test::TempDir dir;
  write_text(dir.file("t.yaml"), boofcv_target("CIRCLE_GRID", 8, 10, 2.5, 1.5));
  write_text(dir.file("run.yaml"), config_with_grid("grid: {from: t.yaml, spacing_m: 0.05}"));
  const RunConfig c = load_config(dir.file("run.yaml"));
  EXPECT_EQ(c.grid.kind, GridKind::symmetric);
  EXPECT_EQ(c.grid.cols, 10);
  EXPECT_EQ(c.grid.rows, 8);
  EXPECT_NEAR(c.grid.spacing_m, 0.05, 1e-15);
  EXPECT_NEAR(c.grid.radius_m, 0.015, 1e-15);  // diameter 1.5 of 2.5, scaled with the spacing
}

TEST(ConfigTargetFile, BoofcvOlderKeyNames) {
  const TargetFile t = parse_target_file(
      "boofcv.alg.fiducial.calib.ConfigCalibrationTarget:\n"
      "  type: CIRCLE_GRID\n  grid: {numRows: 5, numCols: 7, centerDistance: 3, circleDiameter: 1}\n",
      "old.yaml");
  EXPECT_EQ(t.grid.cols, 7);
  EXPECT_EQ(t.grid.rows, 5);
  EXPECT_DOUBLE_EQ(t.grid.spacing_m, 3.0);
  EXPECT_DOUBLE_EQ(t.grid.radius_m, 0.5);
}

TEST(ConfigTargetFile, KalibrSymmetricAndAsymmetric) {
  test::TempDir dir;
  write_text(dir.file("sym.yaml"),
             "target_type: 'circlegrid'\ntargetCols: 6\ntargetRows: 7\nspacingMeters: 0.02\nasymmetricGrid: False\n");
  write_text(dir.file("asym.yaml"),
             "target_type: 'circlegrid'\ntargetCols: 4\ntargetRows: 11\nspacingMeters: 0.015\nasymmetricGrid: True\n");
  write_text(dir.file("a.yaml"), config_with_grid("grid: {from: sym.yaml, radius_m: 0.005}"));
  write_text(dir.file("b.yaml"), config_with_grid("grid: {from: asym.yaml, radius_m: 0.004}"));
  const RunConfig a = load_config(dir.file("a.yaml"));
  EXPECT_EQ(a.grid.kind, GridKind::symmetric);
  EXPECT_EQ(a.grid.cols, 6);
  EXPECT_EQ(a.grid.rows, 7);
  EXPECT_DOUBLE_EQ(a.grid.spacing_m, 0.02);
  EXPECT_DOUBLE_EQ(a.grid.radius_m, 0.005);
  const RunConfig b = load_config(dir.file("b.yaml"));
  EXPECT_EQ(b.grid.kind, GridKind::asymmetric);
  EXPECT_EQ(b.grid.cols, 4);
  EXPECT_EQ(b.grid.rows, 11);
  EXPECT_DOUBLE_EQ(b.grid.spacing_m, 0.015);
}

TEST(ConfigTargetFile, ErrorsNameTheFileLineAndKey) {
  test::TempDir dir;
  const std::string boof = dir.file("boof.yaml"), kal = dir.file("kal.yaml"), cfg = dir.file("run.yaml");
  write_text(boof, boofcv_target("CIRCLE_HEXAGONAL", 24, 28, 1.2, 1.0));
  write_text(kal, "target_type: 'circlegrid'\ntargetCols: 6\ntargetRows: 7\nspacingMeters: 0.02\n");
  auto with_grid = [&](const std::string& line) {
    write_text(cfg, config_with_grid(line));
    return error_of_file(cfg);
  };
  // The scale is the user's: BoofCV's units are arbitrary.
  EXPECT_NE(with_grid("grid: {from: boof.yaml}").find(cfg + ":2:7: grid.unit_m: the BoofCV target " + boof), std::string::npos);
  EXPECT_NE(with_grid("grid: {from: boof.yaml, unit_m: 0.01, spacing_m: 0.012}").find("grid.spacing_m: give either unit_m or spacing_m"),
            std::string::npos);
  EXPECT_NE(with_grid("grid: {from: boof.yaml, unit_m: -1}").find(cfg + ":2:33: grid.unit_m: expected a positive number"),
            std::string::npos);
  EXPECT_NE(with_grid("grid: {from: kal.yaml}").find("grid.radius_m: the Kalibr target " + kal + " gives no dot size"),
            std::string::npos);
  EXPECT_NE(with_grid("grid: {from: kal.yaml, radius_m: 0.005, kind: symmetric}").find("grid.kind: unknown key"),
            std::string::npos);
  // A missing target file: named, with the config line that names it.
  const std::string missing = with_grid("grid: {from: nothere.yaml, unit_m: 0.01}");
  EXPECT_EQ(missing.rfind(cfg + ":2:", 0), 0u) << missing;
  EXPECT_NE(missing.find(": grid.from: " + dir.file("nothere.yaml") + ": cannot open target file"), std::string::npos)
      << missing;
  // Not a regular file (a config could name /dev/zero): refused before reading.
  EXPECT_NE(with_grid("grid: {from: /dev/zero, unit_m: 0.01}").find("/dev/zero: cannot read target file: not a regular file"),
            std::string::npos);
  // Mistakes inside the target file: its own line and key.
  write_text(boof, boofcv_target("CIRCLE_HEXAGONAL", 23, 28, 1.2, 1.0));
  const std::string odd = with_grid("grid: {from: boof.yaml, unit_m: 0.01}");
  EXPECT_NE(odd.find(boof + ":5:5: boofcv.alg.fiducial.calib.ConfigCalibrationTarget.grid: BoofCV CIRCLE_HEXAGONAL with an odd numRows (23)"),
            std::string::npos) << odd;
  write_text(boof, boofcv_target("CHESSBOARD", 24, 28, 1.2, 1.0));
  EXPECT_NE(with_grid("grid: {from: boof.yaml, unit_m: 0.01}").find(boof + ":9:9: boofcv.alg.fiducial.calib.ConfigCalibrationTarget.type: expected CIRCLE_GRID or CIRCLE_HEXAGONAL"),
            std::string::npos);
  write_text(boof, boofcv_target("CIRCLE_GRID", 8, 10, 1.2, 1.5));
  EXPECT_NE(with_grid("grid: {from: boof.yaml, unit_m: 0.01}").find(boof + ":7:16: boofcv.alg.fiducial.calib.ConfigCalibrationTarget.grid.shapeSize: dot diameter 1.5 is not below"),
            std::string::npos);
  write_text(kal, "target_type: 'circlegrid'\ntargetCols: six\ntargetRows: 7\nspacingMeters: 0.02\n");
  EXPECT_NE(with_grid("grid: {from: kal.yaml, radius_m: 0.005}").find(kal + ":2:13: targetCols: expected an integer >= 2, got 'six'"),
            std::string::npos);
  write_text(kal, "target_type: 'aprilgrid'\ntagCols: 6\n");
  EXPECT_NE(with_grid("grid: {from: kal.yaml, radius_m: 0.005}").find(kal + ":1:14: target_type: expected 'circlegrid'"),
            std::string::npos);
  write_text(kal, "camera: {model: opencv5}\n");
  EXPECT_NE(with_grid("grid: {from: kal.yaml, radius_m: 0.005}").find("not a target file circlecal knows"), std::string::npos);
  write_text(kal, "target_type: [circlegrid\n");
  EXPECT_NE(with_grid("grid: {from: kal.yaml, radius_m: 0.005}").find(kal + ":2:1: YAML syntax error"), std::string::npos);
}

// BoofCV's CIRCLE_HEXAGONAL layout (CalibrationDetectorCircleHexagonalGrid.createLayout):
// row r of numRows is r*d*sin(60) along y, its dots at the columns c = r%2, r%2+2, ... of
// numCols, c*d/2 along x; returned row by row. The mapping documented in conventions.md:
// BoofCV (row r, column c) is our row i = c, dot j = r/2 (integer division). Under that
// mapping every pairwise distance between the two point sets must agree: the same board.
TEST(ConfigTargetFile, BoofcvHexagonalObjectPointsAreOursUnderTheDocumentedMapping) {
  const int num_rows = 24, num_cols = 28;
  const double d = 1.2;
  std::string why;
  GridSpec g = *boofcv_hexagonal_grid(num_rows, num_cols, &why);
  g.spacing_m = d;
  g.radius_m = 0.5;
  const auto ours = grid_object_points(g);
  std::vector<Eigen::Vector2d> boof(ours.size(), Eigen::Vector2d::Constant(std::nan("")));
  int n = 0;
  for (int r = 0; r < num_rows; ++r) {
    for (int c = r % 2; c < num_cols; c += 2, ++n) {
      const int ours_index = c * g.cols + r / 2;
      ASSERT_LT(ours_index, g.num_points());
      boof[static_cast<std::size_t>(ours_index)] = {c * d / 2.0, r * d * std::sin(M_PI / 3.0)};
    }
  }
  ASSERT_EQ(n, g.num_points());
  double worst = 0.0;
  for (std::size_t a = 0; a < ours.size(); ++a)
    for (std::size_t b = a + 1; b < ours.size(); ++b)
      worst = std::max(worst, std::abs((ours[a] - ours[b]).head<2>().norm() - (boof[a] - boof[b]).norm()));
  EXPECT_LT(worst, 1e-12);
}

// Kalibr's circlegrid points (GridCalibrationTargetCirclegrid::createGridPoints), index
// r*cols + c: symmetric (s*r, s*c), asymmetric ((2c + r%2)*s, r*s). Same index = same dot.
TEST(ConfigTargetFile, KalibrObjectPointsAreOursIndexForIndex) {
  for (const bool asymmetric : {false, true}) {
    const TargetFile t = parse_target_file(std::string("target_type: 'circlegrid'\ntargetCols: 4\ntargetRows: 5\n"
                                                       "spacingMeters: 0.03\nasymmetricGrid: ") +
                                               (asymmetric ? "True\n" : "False\n"),
                                           "k.yaml");
    GridSpec g = t.grid;
    g.radius_m = 0.005;
    const auto ours = grid_object_points(g);
    std::vector<Eigen::Vector2d> kalibr;
    const double s = 0.03;
    for (int r = 0; r < 5; ++r)
      for (int c = 0; c < 4; ++c)
        kalibr.push_back(asymmetric ? Eigen::Vector2d((2 * c + r % 2) * s, r * s) : Eigen::Vector2d(s * r, s * c));
    ASSERT_EQ(ours.size(), kalibr.size());
    double worst = 0.0;
    for (std::size_t a = 0; a < ours.size(); ++a)
      for (std::size_t b = a + 1; b < ours.size(); ++b)
        worst = std::max(worst, std::abs((ours[a] - ours[b]).head<2>().norm() - (kalibr[a] - kalibr[b]).norm()));
    EXPECT_LT(worst, 1e-12) << (asymmetric ? "asymmetric" : "symmetric");
  }
}

TEST(ConfigTargetFile, BoofcvNotationInGridText) {
  std::string why;
  const auto hex = parse_grid_notation("boofcv-hexagonal:24x28", &why);
  ASSERT_TRUE(hex) << why;
  EXPECT_EQ(hex->kind, GridKind::hexagonal);
  EXPECT_EQ(hex->cols, 12);
  EXPECT_EQ(hex->rows, 28);
  const auto reg = parse_grid_notation("boofcv-grid:8x10", &why);
  ASSERT_TRUE(reg) << why;
  EXPECT_EQ(reg->kind, GridKind::symmetric);
  EXPECT_EQ(reg->cols, 10);
  EXPECT_EQ(reg->rows, 8);
  const auto ours = parse_grid_notation("hexagonal:12x28", &why);
  ASSERT_TRUE(ours);
  EXPECT_EQ(ours->cols, 12);
  EXPECT_FALSE(parse_grid_notation("boofcv-hexagonal:23x28", &why));
  EXPECT_NE(why.find("odd numRows (23)"), std::string::npos) << why;
  EXPECT_FALSE(parse_grid_notation("boofcv-grid:8by10", &why));
  EXPECT_NE(why.find("numRowsxnumCols"), std::string::npos) << why;
  EXPECT_FALSE(parse_grid_notation("square:3x3", &why));
  EXPECT_NE(why.find("boofcv-hexagonal:ROWSxCOLS"), std::string::npos) << why;
}

// The real BoofCV files beside the project, used as they are: every photograph of each set
// shows the complete grid the file describes.
TEST(ConfigTargetFile, RealBoofcvTargetsDetectEveryPhotograph) {
  CIRCLECAL_SKIP_WITHOUT_REAL_DATA();
  const std::string sony = *test::real_data_dir() + "boofcv-sony-hx5v";
  struct Set {
    const char* dir;
    GridKind kind;
    int cols, rows, images;
  };
  for (const Set& set : {Set{"circle_regular", GridKind::symmetric, 10, 8, 6}, Set{"circle_hexagonal", GridKind::hexagonal, 12, 28, 7}}) {
    test::TempDir dir;
    const std::string target = sony + "/" + set.dir + "/calibration_target.yaml";
    write_text(dir.file("run.yaml"), "images: [\"" + sony + "/" + set.dir + "/*.jpg\"]\ngrid: {from: \"" + target +
                                         "\", unit_m: 0.01}\npolarity: dark\ncamera: {model: opencv5}\noutput: out\n");
    const RunConfig c = load_config(dir.file("run.yaml"));
    EXPECT_EQ(c.grid.kind, set.kind);
    EXPECT_EQ(c.grid.cols, set.cols);
    EXPECT_EQ(c.grid.rows, set.rows);
    GridDetectOptions detect;
    detect.candidates.polarity = c.polarity;
    BatchOptions batch;
    batch.threads = 2;
    const auto dets = detect_grids_in_files(expand_image_globs(c), c.grid, detect, batch);
    ASSERT_EQ(static_cast<int>(dets.size()), set.images) << set.dir;
    for (const ImageDetection& d : dets)
      EXPECT_TRUE(d.observation.found()) << d.path << ": " << d.observation.message;
  }
}

// Rig configs (cameras:, pair_by; docs/rigs.md): parsing, errors, pairing images into instants.

const char* const kRig =
    "cameras:\n"                                                                     // 1
    "  - name: left\n"                                                               // 2
    "    images: \"left/*.png\"\n"                                                   // 3
    "    camera: {model: opencv5, fix: [k3]}\n"                                      // 4
    "    polarity: light\n"                                                          // 5
    "  - {name: right, images: [\"right/*.png\"], camera: {model: fisheye4}}\n"     // 6
    "grid: {kind: symmetric, cols: 7, rows: 5, spacing_m: 0.02, radius_m: 0.006}\n"  // 7
    "polarity: dark\n"                                                               // 8
    "output: out\n"                                                                  // 9
    "loss: {kind: huber, scale_px: 1.5}\n"                                           // 10
    "max_iterations: 40\n"                                                           // 11
    "pair_by: stem\n";                                                               // 12

std::string replaced(const std::string& from, const std::string& to) {
  std::string s = kRig;
  const std::size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

TEST(RigConfig, ParsesCamerasAndSharesTheRest) {
  const RunConfig c = parse_config(kRig, kFile);
  ASSERT_TRUE(c.is_rig());
  EXPECT_TRUE(c.images.empty());
  ASSERT_EQ(c.cameras.size(), 2u);
  EXPECT_EQ(c.cameras[0].name, "left");
  EXPECT_EQ(c.cameras[0].images, std::vector<std::string>{"/cfg/left/*.png"});
  EXPECT_EQ(c.cameras[0].images_at, "/cfg/run.yaml:3:13");
  EXPECT_EQ(c.cameras[0].polarity, Polarity::light);      // its own
  EXPECT_EQ(c.cameras[1].polarity, Polarity::dark);       // the top level's
  EXPECT_EQ(c.cameras[0].calibration.model, CameraModel::opencv5);
  EXPECT_TRUE(c.cameras[0].calibration.fix_k3);
  EXPECT_EQ(c.cameras[1].calibration.model, CameraModel::fisheye4);
  EXPECT_FALSE(c.cameras[1].calibration.fix_k3);
  for (const RigCameraConfig& cam : c.cameras) {
    EXPECT_EQ(cam.calibration.loss, RobustLoss::huber);  // shared
    EXPECT_DOUBLE_EQ(cam.calibration.loss_scale_px, 1.5);
  }
  EXPECT_EQ(c.calibration.max_iterations, 40);
  EXPECT_EQ(c.pair_by, RigPairing::stem);
  EXPECT_EQ(c.grid.cols, 7);
  EXPECT_EQ(c.output_dir, "/cfg/out");
  // pair_by defaults to order.
  EXPECT_EQ(parse_config(replaced("pair_by: stem\n", ""), kFile).pair_by, RigPairing::order);
}

TEST(RigConfig, ErrorsNameTheLineAndKey) {
  // images or camera beside cameras
  EXPECT_ERROR_HAS(std::string(kRig) + "images: a.png\n", "/cfg/run.yaml:13:9: images: a rig config gives its images");
  EXPECT_ERROR_HAS(std::string(kRig) + "camera: {model: opencv5}\n", "/cfg/run.yaml:13:9: camera: a rig config");
  // one camera only
  EXPECT_ERROR_HAS(replaced("  - {name: right, images: [\"right/*.png\"], camera: {model: fisheye4}}\n", ""),
                   "/cfg/run.yaml:2:3: cameras: expected a list of at least 2 cameras");
  // duplicate names
  EXPECT_ERROR_HAS(replaced("name: right", "name: left"),
                   "/cfg/run.yaml:6:12: cameras[1].name: camera name 'left' is already used by cameras[0]");
  // names unusable in file names
  EXPECT_ERROR_HAS(replaced("name: right", "name: \"a/b\""), "/cfg/run.yaml:6:12: cameras[1].name: expected a name usable");
  EXPECT_ERROR_HAS(replaced("name: right", "name: .hidden"), "cameras[1].name: expected a name usable");
  // bad pair_by
  EXPECT_ERROR_HAS(replaced("pair_by: stem", "pair_by: name"),
                   "/cfg/run.yaml:12:10: pair_by: expected one of order, stem, got 'name'");
  // a missing key of a camera, an unknown one
  EXPECT_ERROR_HAS(replaced(", camera: {model: fisheye4}", ""), "/cfg/run.yaml:6:5: cameras[1].camera: missing required key");
  EXPECT_ERROR_HAS(replaced("polarity: light", "polarty: light"), "/cfg/run.yaml:5:5: cameras[0].polarty: unknown key");
  // its lens keys are located under cameras[i].camera
  EXPECT_ERROR_HAS(replaced("fix: [k3]", "fix: [k9]"), "/cfg/run.yaml:4:36: cameras[0].camera.fix[0]: expected one of");
  EXPECT_ERROR_HAS(replaced("model: fisheye4", "model: fisheye5"), "/cfg/run.yaml:6:60: cameras[1].camera.model");
  EXPECT_ERROR_HAS(replaced("fix: [k3]", "max_iterations: 5"),
                   "cameras[0].camera.max_iterations: a rig is solved as one problem");
  EXPECT_ERROR_HAS(replaced("polarity: light", "polarity: grey"), "/cfg/run.yaml:5:15: cameras[0].polarity: expected one of");
  // rig-only keys in a one-camera config
  EXPECT_ERROR_HAS("images: a.png\ngrid: {kind: symmetric, cols: 3, rows: 3, spacing_m: 1, radius_m: 0.2}\n"
                   "camera: {model: pinhole}\noutput: o\npair_by: stem\n",
                   "/cfg/run.yaml:5:10: pair_by: only for a rig");
  // cameras not a list
  EXPECT_ERROR_HAS("cameras: left\ngrid: {kind: symmetric, cols: 3, rows: 3, spacing_m: 1, radius_m: 0.2}\noutput: o\n",
                   "/cfg/run.yaml:1:10: cameras: expected a list of at least 2 cameras");
}

TEST(RigConfig, StemKeys) {
  EXPECT_EQ(rig_stem_key("/a/left_0007.png", "left"), "0007");
  EXPECT_EQ(rig_stem_key("/a/0007-left.png", "left"), "0007");
  EXPECT_EQ(rig_stem_key("/a/img_left_07.png", "left"), "img_07");
  EXPECT_EQ(rig_stem_key("/a/left/0007.png", "left"), "0007");     // the folder is not the stem
  EXPECT_EQ(rig_stem_key("/a/img-right.png", "right"), "img");         // none after: the one before
  EXPECT_EQ(rig_stem_key("/a/right.v2_07.png", "right"), "v2_07");     // the last dot starts the extension
  EXPECT_EQ(rig_stem_key("/a/cam1_cam1_3.png", "cam1"), "cam1_3");  // the first occurrence only
  EXPECT_EQ(rig_stem_key("/a/Left_3.png", "left"), "Left_3");       // case-sensitive
}

class RigImagePairing : public ::testing::Test {
 protected:
  void touch(const std::string& rel) {
    std::filesystem::create_directories((dir_.path() / rel).parent_path());
    std::ofstream(dir_.file(rel)) << "x";
  }
  RunConfig config(const std::string& pair_by) {
    return parse_config("cameras:\n"
                        "  - {name: left, images: \"left/*.png\", camera: {model: opencv5}}\n"
                        "  - {name: right, images: \"right/*.png\", camera: {model: opencv5}}\n"
                        "grid: {kind: symmetric, cols: 7, rows: 5, spacing_m: 0.02, radius_m: 0.006}\n"
                        "output: out\npair_by: " + pair_by + "\n",
                        dir_.file("rig.yaml"));
  }
  std::string error_of_pairing(const RunConfig& c) {
    try {
      pair_rig_images(c);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }
  test::TempDir dir_;
};

TEST_F(RigImagePairing, ByOrderNeedsEqualCounts) {
  for (const char* f : {"left/a1.png", "left/a2.png", "right/b1.png", "right/b2.png"}) touch(f);
  const RigImages ok = pair_rig_images(config("order"));
  ASSERT_EQ(ok.instants.size(), 2u);
  EXPECT_EQ(ok.paths[0][1], dir_.file("left/a2.png"));
  EXPECT_EQ(ok.paths[1][1], dir_.file("right/b2.png"));
  touch("right/b3.png");
  const std::string msg = error_of_pairing(config("order"));
  EXPECT_NE(msg.find(dir_.file("rig.yaml") + ":3:27: cameras[1].images: 3 images for camera 'right', but camera 'left' "
                     "(cameras[0]) has 2"),
            std::string::npos)
      << msg;
}

TEST_F(RigImagePairing, ByStemLeavesMissingPartnersEmpty) {
  for (const char* f : {"left/left_01.png", "left/left_02.png", "left/left_04.png", "right/right_01.png",
                        "right/right_03.png", "right/right_04.png"})
    touch(f);
  const RigImages r = pair_rig_images(config("stem"));
  EXPECT_EQ(r.instants, (std::vector<std::string>{"01", "02", "03", "04"}));
  EXPECT_EQ(r.paths[0], (std::vector<std::string>{dir_.file("left/left_01.png"), dir_.file("left/left_02.png"), "",
                                                  dir_.file("left/left_04.png")}));
  EXPECT_EQ(r.paths[1], (std::vector<std::string>{dir_.file("right/right_01.png"), "", dir_.file("right/right_03.png"),
                                                  dir_.file("right/right_04.png")}));
  // Two images of one camera with the same key: an error naming both.
  touch("left/01_left.png");
  const std::string msg = error_of_pairing(config("stem"));
  EXPECT_NE(msg.find("cameras[0].images: '"), std::string::npos) << msg;
  EXPECT_NE(msg.find("have the same stem key '01'"), std::string::npos) << msg;
  // A camera whose pattern matches nothing.
  std::filesystem::remove_all(dir_.path() / "right");
  const std::string none = error_of_pairing(config("stem"));
  EXPECT_NE(none.find(":3:27: cameras[1].images: pattern '" + dir_.file("right/*.png") + "' matches no file"),
            std::string::npos)
      << none;
}

}  // namespace
}  // namespace circlecal
