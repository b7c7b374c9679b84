#pragma once
// Small helpers shared by the tests: temporary directories, running the CLI, and where the
// real photographs are.

#include <circlecal/calibrate.hpp>
#include <circlecal/camera.hpp>
#include <circlecal/grid.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <random>
#include <string>
#include <sys/wait.h>

namespace circlecal::test {

// The folder that holds the real photographs (`real/`, i.e. ../shared/data/real): the
// environment variable CIRCLECAL_DATA_DIR names its parent (what ../shared/data is) at run
// time; unset or empty, the compile-time CIRCLECAL_SHARED_DIR/data. Returns DIR/real/ (with
// the trailing slash), or nullopt when that is not a directory; CIRCLECAL_DATA_DIR set to a
// missing folder does not fall back to the default.
inline std::optional<std::string> real_data_dir() {
  const char* env = std::getenv("CIRCLECAL_DATA_DIR");
  const std::filesystem::path data =
      env && *env ? std::filesystem::path(env) : std::filesystem::path(CIRCLECAL_SHARED_DIR) / "data";
  std::error_code ec;
  if (!std::filesystem::is_directory(data / "real", ec)) return std::nullopt;
  return (data / "real").string() + "/";
}

// real_data_dir(), or "" when absent: for paths built before a test can skip.
inline std::string real_data_dir_or_empty() { return real_data_dir().value_or(""); }

inline constexpr const char* kNoRealData = "../shared/data/real not found (set CIRCLECAL_DATA_DIR): skipping";

// First statement of a test that reads the real photographs: skips it with one clear
// message when they are absent.
#define CIRCLECAL_SKIP_WITHOUT_REAL_DATA()                                              \
  do {                                                                                  \
    if (!::circlecal::test::real_data_dir()) GTEST_SKIP() << ::circlecal::test::kNoRealData; \
  } while (0)

// The projections of board points `object` in each pose, plus N(0, noise_px^2) per
// coordinate; empty when a point does not project. The y noise is drawn before the x noise,
// by name, so that the data is the same on every compiler (as gcc evaluated the former
// `Vector2d(noise(rng), noise(rng))`).
inline std::vector<ViewObservation> project_views(const CameraIntrinsics& camera,
                                                  const std::vector<Eigen::Vector3d>& object,
                                                  const std::vector<Pose>& poses, double noise_px,
                                                  std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::vector<ViewObservation> views;
  for (const Pose& pose : poses) {
    ViewObservation v;
    for (const auto& p : object) {
      const auto uv = project(camera, transform(pose, p));
      if (!uv) return {};
      const double ny = noise(rng);
      const double nx = noise(rng);
      v.points_px.push_back(*uv + Eigen::Vector2d(nx, ny));
    }
    views.push_back(v);
  }
  return views;
}

// The same for the grid's true centres.
inline std::vector<ViewObservation> project_views(const CameraIntrinsics& camera, const GridSpec& grid,
                                                  const std::vector<Pose>& poses, double noise_px,
                                                  std::uint64_t seed) {
  return project_views(camera, grid_object_points(grid), poses, noise_px, seed);
}

// A fresh directory under the system temp dir, removed when the object goes away.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() / ("circlecal_test_" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

struct CommandResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs `calib_circles ARGS` through the shell, capturing stdout and stderr.
inline CommandResult run_app(const std::string& args) {
  TempDir dir;
  const std::string out = dir.file("out"), err = dir.file("err");
  const std::string cmd = std::string("'") + CIRCLECAL_APP + "' " + args + " >'" + out + "' 2>'" + err + "'";
  const int status = std::system(cmd.c_str());
  CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  auto slurp = [](const std::string& p) {
    std::string s;
    if (FILE* f = std::fopen(p.c_str(), "rb")) {
      char buf[4096];
      std::size_t n;
      while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
      std::fclose(f);
    }
    return s;
  };
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

// The rotations that map the grid onto itself, as permutations (grid.hpp): the orders a
// detector may legitimately report for a symmetric pattern.
using ::circlecal::grid_symmetries;

}  // namespace circlecal::test
