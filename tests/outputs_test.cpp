// The calibrate command's outputs: every file or none. Bad inputs, an unwritable output
// directory, a failed rename and Ctrl-C each exit non-zero, name the culprit, and leave
// the output directory exactly as it was (a previous result byte-identical, no stray
// temporaries).
#include "test_util.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <csignal>
#include <fcntl.h>
#include <fstream>
#include <map>
#include <sstream>
#include <sys/stat.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace fs = std::filesystem;
using circlecal::test::run_app;
using circlecal::test::TempDir;

namespace {

const std::string kDemo = std::string(CIRCLECAL_SOURCE_DIR) + "/data/demo";
const std::vector<std::string> kAllOutputs = {"camera.yaml",    "camera_info.yaml", "camera.cameramodel", "report.json",
                                              "detections.vnl", "residuals.png",    "view_rms.png",       "coverage.png",
                                              "bias.png",       "uncertainty.png",  "report.html"};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every entry of a directory (hidden ones too) with its contents; directories as "<dir>".
std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> m;
  if (!fs::exists(dir)) return m;
  for (const auto& e : fs::directory_iterator(dir))
    m[e.path().filename().string()] = e.is_directory() ? std::string("<dir>") : slurp(e.path());
  return m;
}

std::vector<std::string> names(const std::map<std::string, std::string>& m) {
  std::vector<std::string> n;
  for (const auto& [k, v] : m) n.push_back(k);
  return n;
}

// A config for the 10x8 demo board. `images` is the YAML list's contents.
std::string write_config(const TempDir& dir, const std::string& images, const std::string& out,
                         const std::string& grid = "{kind: symmetric, cols: 10, rows: 8, spacing_m: 0.025, radius_m: 0.0075}",
                         const std::string& name = "run.yaml") {
  const std::string path = dir.file(name);
  std::ofstream(path) << "images: [" << images << "]\n"
                      << "grid: " << grid << "\n"
                      << "camera: {model: opencv5}\n"
                      << "output: '" << out << "'\n"
                      << "threads: 1\n";
  return path;
}

std::string demo_images() { return "'" + kDemo + "/view_*.png'"; }

// A previous, complete result, made once for the suite by a real run.
class Outputs : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    previous_dir_ = new TempDir;
    const std::string cfg = write_config(*previous_dir_, demo_images(), previous_dir_->file("result"));
    const auto r = run_app("calibrate --config '" + cfg + "'");
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  }
  static void TearDownTestSuite() {
    delete previous_dir_;
    previous_dir_ = nullptr;
  }
  // A copy of the previous result in `dir`/name.
  static std::string copy_previous(const TempDir& dir, const std::string& name = "out") {
    const fs::path to = dir.path() / name;
    fs::copy(previous_dir_->path() / "result", to, fs::copy_options::recursive);
    return to.string();
  }
  static TempDir* previous_dir_;
};
TempDir* Outputs::previous_dir_ = nullptr;

}  // namespace

TEST_F(Outputs, ASuccessfulRunWritesEveryFileAndNoTemporaries) {
  const auto files = names(snapshot(previous_dir_->path() / "result"));
  std::vector<std::string> expected = kAllOutputs;
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(files, expected);
  for (const char* png : {"residuals.png", "view_rms.png", "coverage.png", "bias.png", "uncertainty.png"}) {
    const cv::Mat m = cv::imread((previous_dir_->path() / "result" / png).string());
    ASSERT_FALSE(m.empty()) << png;
    if (std::string(png) != "view_rms.png") {
      EXPECT_EQ(m.cols, 960) << png;  // the demo's image size
      EXPECT_EQ(m.rows, 720) << png;
    }
  }
  const std::string report = slurp(previous_dir_->path() / "result" / "report.json");
  EXPECT_NE(report.find("\"rejected_images\""), std::string::npos);
}

TEST_F(Outputs, MissingImageIsNamedAndNothingChanges) {
  TempDir dir;
  const std::string out = copy_previous(dir);
  const auto before = snapshot(out);
  const std::string missing = dir.file("no_such_view.png");
  const auto r = run_app("calibrate --config '" + write_config(dir, "'" + missing + "'", out) + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(missing), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("images"), std::string::npos) << r.err;
  EXPECT_EQ(snapshot(out), before);
}

TEST_F(Outputs, GlobMatchingNothingIsNamedAndNothingIsWritten) {
  TempDir dir;
  fs::create_directories(dir.path() / "empty");
  const std::string pattern = dir.file("empty") + "/*.png";
  const std::string out = dir.file("fresh");
  const auto r = run_app("calibrate --config '" + write_config(dir, "'" + pattern + "'", out) + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(pattern), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("run.yaml"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(Outputs, CorruptImageIsNamedAndNothingChanges) {
  TempDir dir;
  fs::create_directories(dir.path() / "set");
  for (int i = 0; i < 4; ++i) {
    const std::string n = "view_0" + std::to_string(i) + ".png";
    fs::copy_file(kDemo + "/" + n, dir.path() / "set" / n);
  }
  const std::string bad = dir.file("set/view_02.png");
  std::ofstream(bad, std::ios::binary | std::ios::trunc) << "\x89PNG\r\n\x1a\n this is not the rest of a PNG";
  const std::string out = copy_previous(dir);
  const auto before = snapshot(out);
  const auto r = run_app("calibrate --config '" + write_config(dir, "'" + dir.file("set") + "/*.png'", out) + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(bad), std::string::npos) << r.err;
  EXPECT_EQ(snapshot(out), before);
}

TEST_F(Outputs, UnreadableImageIsNamedAndNothingChanges) {
  if (::geteuid() == 0) GTEST_SKIP() << "root reads files whatever their mode (the corrupt-file test covers this)";
  TempDir dir;
  const std::string img = dir.file("view_00.png");
  fs::copy_file(kDemo + "/view_00.png", img);
  ASSERT_EQ(::chmod(img.c_str(), 0), 0);
  const std::string out = copy_previous(dir);
  const auto before = snapshot(out);
  const auto r = run_app("calibrate --config '" + write_config(dir, "'" + img + "'", out) + "'");
  ::chmod(img.c_str(), 0644);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(img), std::string::npos) << r.err;
  EXPECT_EQ(snapshot(out), before);
}

TEST_F(Outputs, OutputUnderARegularFileIsNamedAndNothingIsWritten) {
  TempDir dir;
  const std::string file = dir.file("some_file");
  std::ofstream(file) << "not a directory\n";
  const std::string out = file + "/sub";
  const auto r = run_app("calibrate --config '" + write_config(dir, demo_images(), out) + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(out), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("output"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(file), "not a directory\n");
  // Through --out as well: the message names the option.
  const auto r2 = run_app("calibrate --config '" + write_config(dir, demo_images(), dir.file("x")) + "' --out '" + out + "'");
  EXPECT_EQ(r2.exit_code, 1);
  EXPECT_NE(r2.err.find("--out"), std::string::npos) << r2.err;
  EXPECT_FALSE(fs::exists(dir.file("x")));
}

TEST_F(Outputs, NoImageShowingTheGridNamesTheImagesAndNothingChanges) {
  TempDir dir;
  const std::string out = copy_previous(dir);
  const auto before = snapshot(out);
  // The demo board is 10x8; looking for a 7x5 grid fails in every image.
  const auto r = run_app("calibrate --config '" +
                         write_config(dir, demo_images(), out,
                                      "{kind: symmetric, cols: 7, rows: 5, spacing_m: 0.025, radius_m: 0.0075}") +
                         "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("complete grid"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(kDemo + "/view_00.png"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("run.yaml"), std::string::npos) << r.err;
  EXPECT_EQ(snapshot(out), before);
}

TEST_F(Outputs, AFailedRenameRestoresThePreviousResult) {
  TempDir dir;
  const std::string out = copy_previous(dir);
  // report.json is a (non-empty) directory: the outputs cannot all be put in place.
  fs::remove(fs::path(out) / "report.json");
  fs::create_directories(fs::path(out) / "report.json" / "keep");
  const auto before = snapshot(out);
  const std::string cfg = write_config(dir, "'" + kDemo + "/view_0[0-5].png'", out);
  const auto r = run_app("calibrate --config '" + cfg + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(out + "/report.json"), std::string::npos) << r.err;
  // camera.yaml and camera.cameramodel were renamed into place before report.json failed;
  // they are back to the previous result, and no temporaries are left.
  EXPECT_EQ(snapshot(out), before);
}

TEST_F(Outputs, SigintExits130AndWritesNothing) {
  TempDir dir;
  // 150 views (links to the 12 demo images), one thread: detection takes seconds.
  fs::create_directories(dir.path() / "set");
  for (int i = 0; i < 150; ++i) {
    char n[32];
    std::snprintf(n, sizeof n, "view_%03d.png", i);
    char src[32];
    std::snprintf(src, sizeof src, "view_%02d.png", i % 12);
    fs::create_symlink(kDemo + "/" + src, dir.path() / "set" / n);
  }
  const std::string out = copy_previous(dir);
  const auto before = snapshot(out);
  const std::string cfg = write_config(dir, "'" + dir.file("set") + "/*.png'", out);
  const std::string out_file = dir.file("stdout"), err_file = dir.file("stderr");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const int o = ::open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(o, 1);
    ::dup2(e, 2);
    ::execl(CIRCLECAL_APP, "calib_circles", "calibrate", "--config", cfg.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Wait until the app catches SIGINT (its SigCgt mask in /proc), then let it work a moment.
  bool caught = false;
  for (int i = 0; i < 1000 && !caught; ++i) {
    std::ifstream status("/proc/" + std::to_string(pid) + "/status");
    for (std::string line; std::getline(status, line);)
      if (line.rfind("SigCgt:", 0) == 0) caught = (std::stoull(line.substr(7), nullptr, 16) >> (SIGINT - 1)) & 1u;
    if (!caught) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ::kill(pid, SIGINT);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(caught) << "the handler was never installed";
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  EXPECT_EQ(WEXITSTATUS(status), 130) << slurp(out_file) << slurp(err_file);
  EXPECT_NE(slurp(err_file).find("interrupted, nothing written"), std::string::npos) << slurp(err_file);
  EXPECT_EQ(snapshot(out), before);
}
