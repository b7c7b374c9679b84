// Robustness under bad input (docs/errors.md): numerical guards of every locator, the
// candidate finder and grid detection on degenerate images, a flood of tiny blobs, and the
// bad-input rows of the matrix that no other test covers.
#include <circlecal/config.hpp>
#include <circlecal/dots.hpp>
#include <circlecal/error.hpp>
#include <circlecal/grid.hpp>
#include <circlecal/grid_detect.hpp>
#include <circlecal/image_io.hpp>
#include <circlecal/locate.hpp>
#include <circlecal/synth.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <iterator>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

using namespace circlecal;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

GrayImage disk(int w, int h, double cx, double cy, double r, double dot, double background) {
  DiskRenderOptions o;
  o.width = w;
  o.height = h;
  o.center_px = {cx, cy};
  o.radius_px = r;
  o.dot_grey = dot;
  o.background_grey = background;
  return render_disk(o);
}

// The promise of locate.hpp: never throws, and an ok result is finite and has a polarity.
// Returns the number of ok results.
int expect_sane(const std::string& what, const GrayImage& image, const DotHint& hint) {
  int ok = 0;
  for (const std::string& name : locator_names()) {
    const auto locator = make_locator(name);
    LocateResult r;
    EXPECT_NO_THROW(r = locator->locate(image, hint)) << name << " on " << what;
    if (!r.ok()) {
      EXPECT_FALSE(r.message.empty()) << name << " on " << what << ": a failure without a message ("
                                      << to_string(r.status) << ")";
      continue;
    }
    ++ok;
    EXPECT_TRUE(std::isfinite(r.center_px.x()) && std::isfinite(r.center_px.y())) << name << " on " << what;
    EXPECT_TRUE(std::isfinite(r.radius_px)) << name << " on " << what;
    EXPECT_TRUE(std::isfinite(r.ellipse.semi_axis_a_px) && std::isfinite(r.ellipse.semi_axis_b_px) &&
                std::isfinite(r.ellipse.angle_rad))
        << name << " on " << what;
    EXPECT_TRUE(std::isfinite(r.contrast)) << name << " on " << what;
    EXPECT_NE(r.polarity, Polarity::automatic) << name << " on " << what;
    EXPECT_TRUE(image.contains(static_cast<int>(std::lround(r.center_px.x())), static_cast<int>(std::lround(r.center_px.y()))))
        << name << " on " << what << ": centre " << r.center_px.transpose() << " outside the image";
  }
  return ok;
}

DotHint hint_at(double x, double y, double r, Polarity p = Polarity::automatic) {
  DotHint h;
  h.center_px = {x, y};
  h.radius_px = r;
  h.polarity = p;
  return h;
}

GridSpec grid(GridKind kind, int cols, int rows) { return {kind, cols, rows, 0.02, 0.005}; }

}  // namespace

TEST(LocatorGuards, ConstantAndSaturatedImagesAreNeverOkWithNonFiniteValues) {
  for (float level : {0.0f, 128.0f, 255.0f, 1e30f, -1e30f}) {
    const GrayImage flat(64, 64, level);
    for (Polarity p : {Polarity::dark, Polarity::light, Polarity::automatic})
      EXPECT_EQ(expect_sane("constant " + std::to_string(level), flat, hint_at(31.5, 31.5, 10, p)), 0)
          << "a constant image has no dot";
  }
  // Saturated: a hard 0/255 disk, and the same clipped to a 2-level image with one dot pixel.
  const GrayImage hard = disk(64, 64, 31.3, 32.1, 12, 0, 255);
  EXPECT_GT(expect_sane("saturated disk", hard, hint_at(31, 32, 12, Polarity::dark)), 0);
  GrayImage one(64, 64, 255.0f);
  one.at(32, 32) = 0.0f;
  expect_sane("single dark pixel", one, hint_at(32, 32, 1));
  expect_sane("single dark pixel, big hint", one, hint_at(32, 32, 20));
}

TEST(LocatorGuards, TinyWindowsTinyImagesAndAbsurdHints) {
  const GrayImage img = disk(64, 64, 31.3, 32.1, 12, 40, 200);
  for (double r : {0.0, 1e-9, 0.5, 1.0, 1.5, 2.0, 100.0, 1e9})
    expect_sane("radius " + std::to_string(r), img, hint_at(31, 32, r));
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(expect_sane("NaN centre", img, hint_at(nan, 32, 12)), 0);
  EXPECT_EQ(expect_sane("infinite centre", img, hint_at(31, inf, 12)), 0);
  EXPECT_EQ(expect_sane("NaN radius", img, hint_at(31, 32, nan)), 0);
  EXPECT_EQ(expect_sane("infinite radius", img, hint_at(31, 32, inf)), 0);
  EXPECT_EQ(expect_sane("negative radius", img, hint_at(31, 32, -5)), 0);
  for (const auto& c : {Eigen::Vector2d(-1e12, 5), Eigen::Vector2d(-1, -1), Eigen::Vector2d(64, 64), Eigen::Vector2d(0, 0),
                        Eigen::Vector2d(63.4, 10), Eigen::Vector2d(1e12, 1e12)})
    expect_sane("centre " + std::to_string(c.x()) + "," + std::to_string(c.y()), img, hint_at(c.x(), c.y(), 12));
  for (int size : {0, 1, 2, 3, 5}) {
    const GrayImage tiny(size, size, 100.0f);
    EXPECT_EQ(expect_sane("image " + std::to_string(size), tiny, hint_at(size / 2.0, size / 2.0, 1)), 0);
  }
  EXPECT_EQ(expect_sane("2x3 image", GrayImage(2, 3, 9.0f), hint_at(1, 1, 1)), 0);
}

TEST(LocatorGuards, NonFinitePixelsAreRefusedOrIgnored) {
  for (float bad : {kNaN, kInf, -kInf}) {
    GrayImage img = disk(64, 64, 31.3, 32.1, 12, 40, 200);
    img.at(31, 32) = bad;  // inside the dot
    img.at(5, 5) = bad;    // outside the window
    expect_sane("non-finite pixel in the dot", img, hint_at(31, 32, 12));
    GrayImage all(64, 64, bad);
    EXPECT_EQ(expect_sane("all non-finite", all, hint_at(31, 32, 12)), 0);
    GrayImage edge = disk(64, 64, 31.3, 32.1, 12, 40, 200);
    for (int y = 0; y < 64; ++y) edge.at(43, y) = bad;  // a column through the edge
    expect_sane("non-finite column on the edge", edge, hint_at(31, 32, 12));
  }
}

TEST(CandidateGuards, DegenerateImagesGiveNoCandidatesOrFiniteOnes) {
  std::vector<std::pair<std::string, GrayImage>> images;
  images.emplace_back("empty", GrayImage());
  images.emplace_back("1x1", GrayImage(1, 1, 7.0f));
  images.emplace_back("1x500", GrayImage(1, 500, 7.0f));
  images.emplace_back("500x1", GrayImage(500, 1, 7.0f));
  images.emplace_back("flat", GrayImage(100, 80, 128.0f));
  images.emplace_back("all NaN", GrayImage(100, 80, kNaN));
  GrayImage noisy(120, 90, 128.0f);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 255.0f);
  for (float& v : noisy.pixels) v = u(rng);
  images.emplace_back("uniform noise", noisy);
  GrayImage nan_disks = disk(100, 100, 50, 50, 10, 30, 220);
  for (int i = 0; i < 100; i += 3) nan_disks.at(i, i) = kNaN;
  images.emplace_back("disk with NaN", nan_disks);
  for (const auto& [name, img] : images) {
    DotCandidateResult r;
    EXPECT_NO_THROW(r = find_dot_candidates(img, DotCandidateOptions{})) << name;
    for (const DotCandidate& c : r.dots) {
      EXPECT_TRUE(std::isfinite(c.hint.center_px.x()) && std::isfinite(c.hint.center_px.y())) << name;
      EXPECT_TRUE(std::isfinite(c.hint.radius_px) && c.hint.radius_px > 0) << name;
    }
    GridObservation obs;
    EXPECT_NO_THROW(obs = detect_grid(img, grid(GridKind::symmetric, 4, 3), GridDetectOptions{})) << name;
    EXPECT_FALSE(obs.found()) << name;
    EXPECT_FALSE(obs.message.empty()) << name << ": " << to_string(obs.status);
  }
  EXPECT_EQ(detect_grid(GrayImage(), grid(GridKind::symmetric, 4, 3), GridDetectOptions{}).status, GridStatus::invalid_input);
}

// 100,000 blobs of 1-2 px on a jittered lattice over 2000x2000 pixels: every stage
// (candidates, ordering, locators) must end with a status. Bounded by ctest's timeout,
// not by a timed assertion; with min_radius_px = 1 every blob is a candidate.
TEST(TinyBlobFlood, HundredThousandTinyBlobsEndWithAStatus) {
  const int size = 2000, pitch = 6;  // 333 x 333 = 110,889 blobs
  GrayImage img(size, size, 200.0f);
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> jitter(-1, 1), radius(0, 1);
  int blobs = 0;
  for (int gy = 3; gy + 3 < size; gy += pitch)
    for (int gx = 3; gx + 3 < size; gx += pitch) {
      const int cx = gx + jitter(rng), cy = gy + jitter(rng), r = radius(rng);  // 1x1 or 3x3 (a "2 px" blob)
      for (int y = cy - r; y <= cy + r; ++y)
        for (int x = cx - r; x <= cx + r; ++x) img.at(x, y) = 30.0f;
      ++blobs;
    }
  ASSERT_GE(blobs, 100000);

  // min_radius_px 3 (the default): no candidates; 1: tens of thousands, above the ordering's
  // limit; and with the limit lifted, ordered (linear time) into no grid.
  for (int run = 0; run < 3; ++run) {
    GridDetectOptions o;
    o.candidates.min_radius_px = run == 0 ? 3.0 : 1.0;
    o.candidates.polarity = Polarity::dark;
    if (run == 2) o.order.max_candidates = 1'000'000;
    const GridObservation obs = detect_grid(img, grid(GridKind::symmetric, 10, 8), o);
    EXPECT_FALSE(obs.found()) << "run " << run;
    EXPECT_FALSE(obs.message.empty()) << "run " << run;
    if (run == 0) {
      EXPECT_EQ(obs.status, GridStatus::no_dots) << "1-2 px blobs are below the default minimum radius";
      EXPECT_EQ(obs.candidates, 0);
    }
    if (run == 1) {
      EXPECT_GT(obs.candidates, 20000);
      EXPECT_EQ(obs.status, GridStatus::too_many_candidates) << obs.message;
      EXPECT_NE(obs.message.find("more than the limit of 20000 (GridOrderOptions::max_candidates)"), std::string::npos)
          << obs.message;
    }
    if (run == 2) {
      EXPECT_NE(obs.status, GridStatus::too_many_candidates) << obs.message;
      continue;
    }
    // Every locator on a sample of the candidates, and on the blobs themselves.
    const DotCandidateResult cands = find_dot_candidates(img, o.candidates);
    for (std::size_t i = 0; i < cands.dots.size(); i += std::max<std::size_t>(1, cands.dots.size() / 50))
      expect_sane("tiny-blob candidate", img, cands.dots[i].hint);
  }
  for (int i = 0; i < 20; ++i) expect_sane("tiny blob", img, hint_at(3 + pitch * i, 3 + pitch * i, 1.5));
}

// Config rows of docs/errors.md not in config_test.cpp: a non-UTF-8 / binary file, tabs, an
// anchor loop, a very deep document, huge numbers.
TEST(ConfigErrors, BinaryDeepAndOverflowingDocumentsAreLocatedErrors) {
  const char* const file = "/cfg/bad.yaml";
  auto message = [&](const std::string& text) {
    try {
      parse_config(text, file);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string ok_tail =
      "grid: {kind: symmetric, cols: 4, rows: 3, spacing_m: 0.02, radius_m: 0.005}\ncamera: {model: opencv5}\noutput: out/\n";
  for (const std::string& text : std::vector<std::string>{
           std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16), std::string("images: [a.png]\n\t") + ok_tail,
        std::string(200000, '['), "images: [a.png]\n" + ok_tail + "threads: 99999999999999999999\n",
        "images: [a.png]\ngrid: {kind: symmetric, cols: 4000000000, rows: 3, spacing_m: 0.02, radius_m: 0.005}\n"
        "camera: {model: opencv5}\noutput: out/\n",
        "images: [a.png]\ngrid: {kind: symmetric, cols: 4, rows: 3, spacing_m: 1e999, radius_m: 0.005}\n"
        "camera: {model: opencv5}\noutput: out/\n",
        "images: [a.png]\ngrid: {kind: symmetric, cols: 4, rows: 3, spacing_m: .nan, radius_m: 0.005}\n"
        "camera: {model: opencv5}\noutput: out/\n",
        "images: &a [*a]\n" + ok_tail}) {
    const std::string msg = message(text);
    EXPECT_EQ(msg.rfind(file, 0), 0u) << "no located error for:\n" << text.substr(0, 200) << "\ngot: " << msg;
  }
}

// Grid size that does not match the target: detect names the reason per image, and a
// calibration whose images all fail for it exits 1 naming the grid.
TEST(GridMismatch, WrongGridSizeIsReportedPerImage) {
  using test::run_app;
  test::TempDir dir;
  ASSERT_EQ(run_app("render grid --out '" + dir.file("set") +
                    "' --grid symmetric:5x4 --spacing-m 0.03 --radius-m 0.009 --views 1 --size 800x600 --seed 2")
                .exit_code,
            0);
  const std::string img = dir.file("set/view_00.png");
  const auto r = run_app("detect --grid symmetric:4x3 '" + img + "'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find(img + " - - - -"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find(img), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("size_mismatch"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("expected 4x3"), std::string::npos) << "the message says what was found: " << r.err;

  const std::string cfg = dir.file("run.yaml");
  std::ofstream(cfg) << "images: [\"set/*.png\"]\n"
                        "grid: {kind: symmetric, cols: 4, rows: 3, spacing_m: 0.03, radius_m: 0.009}\n"
                        "camera: {model: pinhole}\noutput: out/\n";
  const auto c = run_app("calibrate --config '" + cfg + "'");
  EXPECT_EQ(c.exit_code, 1) << c.out << c.err;
  EXPECT_NE(c.err.find(img), std::string::npos) << c.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("out/camera.yaml")));
}

// A full disk, simulated without root: the shell ignores SIGXFSZ and limits the size of
// any file the process writes (ulimit -f), so the first write beyond it fails with EFBIG,
// as a write to a full device fails with ENOSPC. The run must fail with exit code 1, name
// the file it could not write, and leave no output and no temporary file behind.
TEST(FullDisk, FailedWritesAreErrorsAndLeaveNothingBehind) {
  test::TempDir dir;
  const std::string cfg = dir.file("run.yaml");
  std::ofstream(cfg) << "images: [\"" << CIRCLECAL_SOURCE_DIR << "/data/demo/view_0*.png\"]\n"
                     << "grid: {kind: symmetric, cols: 10, rows: 8, spacing_m: 0.025, radius_m: 0.0075}\n"
                     << "camera: {model: opencv5}\noutput: out/\n";
  std::filesystem::create_directories(dir.file("out"));
  const std::string cmd = "trap '' XFSZ; ulimit -f 1 && '" + std::string(CIRCLECAL_APP) + "' calibrate --config '" + cfg +
                          "' >'" + dir.file("stdout") + "' 2>'" + dir.file("stderr") + "'";
  const int status = std::system(cmd.c_str());  // run by /bin/sh
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  std::ifstream in(dir.file("stderr"));
  const std::string err((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(err.find("error: "), std::string::npos) << err;
  EXPECT_NE(err.find(dir.file("out")), std::string::npos) << "names the file: " << err;
  int left = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.file("out"))) {
    ADD_FAILURE() << "left behind: " << e.path();
    ++left;
  }
  EXPECT_EQ(left, 0);
}
