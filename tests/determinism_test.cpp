// Determinism: detection and calibration give bit-identical results across runs and thread
// counts, in the library and in calib_circles' output files.
#include <circlecal/batch.hpp>
#include <circlecal/grid.hpp>
#include <circlecal/grid_detect.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

using namespace circlecal;
using circlecal::test::run_app;
using circlecal::test::TempDir;

namespace {

const std::string kDemo = std::string(CIRCLECAL_SOURCE_DIR) + "/data/demo";

std::vector<std::string> demo_images() {
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(kDemo))
    if (e.path().extension() == ".png") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

GridSpec demo_grid() { return {GridKind::symmetric, 10, 8, 0.025, 0.0075}; }  // kind, cols, rows, spacing, radius

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << path;
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Every number of every detection, as bytes: equal strings are bit-identical results.
std::string fingerprint(const std::vector<ImageDetection>& detections) {
  std::string s;
  auto add = [&](double v) { s.append(reinterpret_cast<const char*>(&v), sizeof v); };
  for (const ImageDetection& d : detections) {
    s += d.path + "|" + std::to_string(d.read_ok) + "|" + to_string(d.observation.status) + "|" + d.observation.message + "|";
    for (const auto& p : d.observation.points_px) add(p.x()), add(p.y());
    for (const auto& r : d.observation.located) {
      add(r.center_px.x()), add(r.center_px.y()), add(r.radius_px), add(r.ellipse.semi_axis_a_px),
          add(r.ellipse.semi_axis_b_px), add(r.ellipse.angle_rad), add(r.contrast), add(r.psf_sigma_px);
      s += std::to_string(r.edge_points);
    }
    for (const auto& c : d.observation.dots) add(c.hint.center_px.x()), add(c.hint.center_px.y()), add(c.hint.radius_px);
    s += std::to_string(d.observation.candidates) + "," + std::to_string(d.observation.fallback_dots) + ";";
  }
  return s;
}

}  // namespace

TEST(Determinism, DetectionIsBitIdenticalAcrossRunsAndThreadCounts) {
  const std::vector<std::string> files = demo_images();
  ASSERT_GE(files.size(), 3u);
  GridDetectOptions options;
  BatchOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const auto a = detect_grids_in_files(files, demo_grid(), options, one);
  const auto b = detect_grids_in_files(files, demo_grid(), options, two);
  const auto c = detect_grids_in_files(files, demo_grid(), options, two);
  int found = 0;
  for (const ImageDetection& d : a) found += d.observation.found();
  EXPECT_EQ(found, static_cast<int>(files.size())) << "the demo set is found whole";
  const std::string fa = fingerprint(a);
  EXPECT_TRUE(fa == fingerprint(b)) << "1 thread vs 2 threads";
  EXPECT_TRUE(fingerprint(b) == fingerprint(c)) << "two runs with 2 threads";
  // Every locator, not only the default one.
  for (const char* locator : {"spatial_moment", "centroid", "blob"}) {
    const GridLocators loc = make_grid_locators(locator);
    const std::vector<std::string> some(files.begin(), files.begin() + 3);
    EXPECT_TRUE(fingerprint(detect_grids_in_files(some, demo_grid(), options, *loc.locator, loc.fallback.get(), one)) ==
                fingerprint(detect_grids_in_files(some, demo_grid(), options, *loc.locator, loc.fallback.get(), two)))
        << locator;
  }
}

TEST(Determinism, DetectCommandOutputIsIdenticalAcrossThreadCounts) {
  std::string images;
  for (const std::string& f : demo_images()) images += " '" + f + "'";
  const auto a = run_app("detect --grid symmetric:10x8 --threads 1" + images);
  const auto b = run_app("detect --grid symmetric:10x8 --threads 2" + images);
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_GT(a.out.size(), 1000u);
  EXPECT_TRUE(a.out == b.out) << "detect --threads 1 and --threads 2 differ";
}

// calibrate with `threads: 1` twice and `threads: 2` once: detections.vnl, camera.yaml and
// camera.cameramodel byte for byte, report.json in everything but its timings and versions.
TEST(Determinism, CalibrateOutputsAreIdenticalAcrossRunsAndThreadCounts) {
  TempDir dir;
  auto config = [&](int threads) {
    const std::string path = dir.file("threads" + std::to_string(threads) + ".yaml");
    std::ofstream(path) << "images: [\"" << kDemo << "/view_*.png\"]\n"
                        << "grid: {kind: symmetric, cols: 10, rows: 8, spacing_m: 0.025, radius_m: 0.0075}\n"
                        << "camera: {model: opencv5}\n"
                        << "output: out/\n"
                        << "threads: " << threads << "\n"
                        << "outliers: {k_sigma: 3, max_rounds: 5}\n"
                        << "loss: {kind: huber, scale_px: 1.0}\n";
    return path;
  };
  const std::string c1 = config(1), c2 = config(2);
  struct Run {
    std::string cfg, out;
  };
  const std::vector<Run> runs = {{c1, dir.file("r1")}, {c1, dir.file("r2")}, {c2, dir.file("r3")}};
  for (const Run& r : runs) {
    const auto res = run_app("calibrate --config '" + r.cfg + "' --out '" + r.out + "'");
    ASSERT_EQ(res.exit_code, 0) << res.out << res.err;
  }
  for (const char* name : {"detections.vnl", "camera.yaml", "camera.cameramodel"}) {
    const std::string first = slurp(runs[0].out + "/" + name);
    EXPECT_FALSE(first.empty()) << name;
    for (std::size_t i = 1; i < runs.size(); ++i)
      EXPECT_TRUE(first == slurp(runs[i].out + "/" + name)) << name << ": run 1 vs run " << i + 1;
  }
  auto report = [&](const Run& r) {
    nlohmann::json j = nlohmann::json::parse(slurp(r.out + "/report.json"));
    EXPECT_TRUE(j.contains("parameters"));
    j.erase("timings_s");
    j.erase("versions");
    return j.dump();  // numbers printed with round-trip precision
  };
  const std::string first = report(runs[0]);
  for (std::size_t i = 1; i < runs.size(); ++i) EXPECT_TRUE(first == report(runs[i])) << "report.json: run 1 vs run " << i + 1;
}
