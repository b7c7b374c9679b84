// Run configuration files: parsing, validation messages with file:line:col, paths, globs.

#include <circlecal/config.hpp>
#include <circlecal/error.hpp>
#include <circlecal/locate.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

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

}  // namespace
}  // namespace circlecal
