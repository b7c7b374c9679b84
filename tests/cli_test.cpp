// The calib_circles command-line contracts (locate, detect, calibrate, render), run as a user would.
#include <circlecal/locate.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <fstream>
#include <sstream>

using circlecal::test::run_app;
using circlecal::test::TempDir;

namespace {
std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}
}  // namespace

TEST(CliLocate, ListMethodsPrintsTheRegistry) {
  const auto r = run_app("locate --list-methods");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(lines(r.out), circlecal::locator_names());
  for (const char* required : {"centroid", "circle_fit", "lyvers", "spatial_moment", "blob", "model_fit"})
    EXPECT_NE(r.out.find(required), std::string::npos) << required;
}

TEST(CliLocate, PrintsVnlogWithTheImageAsGiven) {
  TempDir dir;
  const std::string img = dir.file("disk.png");
  const auto rendered = run_app("render disk --out '" + img + "' --size 90x80 --center 40.25,38.6 --radius 18");
  ASSERT_EQ(rendered.exit_code, 0) << rendered.err;
  for (const std::string& method : circlecal::locator_names()) {
    const auto r = run_app("locate --method " + method + " '" + img + "'");
    ASSERT_EQ(r.exit_code, 0) << method << ": " << r.err;
    const auto l = lines(r.out);
    ASSERT_EQ(l.size(), 2u) << method << ":\n" << r.out << r.err;
    EXPECT_EQ(l[0].rfind("# image x y", 0), 0u);
    std::istringstream row(l[1]);
    std::string name;
    double x = 0, y = 0;
    row >> name >> x >> y;
    EXPECT_EQ(name, img);
    // Every method, even the pixel-level baseline, is within 0.1 px on a clean 8-bit disk.
    EXPECT_NEAR(x, 40.25, 0.1) << method;
    EXPECT_NEAR(y, 38.6, 0.1) << method;
  }
}

TEST(CliLocate, UnreadableImageIsNamedAndExitsNonZero) {
  TempDir dir;
  const std::string good = dir.file("good.png");
  ASSERT_EQ(run_app("render disk --out '" + good + "' --radius 10").exit_code, 0);
  const std::string bad = dir.file("nope.png");
  const auto r = run_app("locate '" + good + "' '" + bad + "'");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find(bad), std::string::npos) << r.err;
  EXPECT_EQ(lines(r.out).size(), 2u) << "the readable image is still reported";
}

TEST(CliLocate, ImageWithoutDotsIsNotAnError) {
  TempDir dir;
  const std::string flat = dir.file("flat.png");
  ASSERT_EQ(run_app("render disk --out '" + flat + "' --radius 10 --dot 150 --background 150").exit_code, 0);
  const auto r = run_app("locate '" + flat + "'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(lines(r.out).size(), 1u);
}

TEST(CliLocate, UsageErrorsAreClear) {
  EXPECT_EQ(run_app("locate --method nosuch x.png").exit_code, 2);
  EXPECT_NE(run_app("locate --method nosuch x.png").err.find("unknown method"), std::string::npos);
  EXPECT_EQ(run_app("locate --polarity sideways x.png").exit_code, 2);
  EXPECT_EQ(run_app("locate --min-radius -4 x.png").exit_code, 2);
  EXPECT_EQ(run_app("locate").exit_code, 2);
  EXPECT_EQ(run_app("frobnicate").exit_code, 2);
}

TEST(CliRender, GridWritesImagesAndTruth) {
  TempDir dir;
  const auto r = run_app("render grid --out '" + dir.file("set") +
                         "' --grid asymmetric:4x5 --spacing-m 0.02 --radius-m 0.006 --views 2 --size 640x480 --seed 3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(dir.file("set/truth.json")));
  EXPECT_TRUE(std::filesystem::exists(dir.file("set/view_00.png")));
  EXPECT_TRUE(std::filesystem::exists(dir.file("set/view_01.png")));
  // Locating the set against its truth matches every dot.
  const auto l = run_app("locate --truth '" + dir.file("set/truth.json") + "' '" + dir.file("set/view_00.png") + "' '" +
                         dir.file("set/view_01.png") + "'");
  ASSERT_EQ(l.exit_code, 0) << l.err;
  EXPECT_NE(l.err.find("40 of 40 true dots located"), std::string::npos) << l.err;
}

TEST(CliRender, RejectsAbsurdParameters) {
  TempDir dir;
  EXPECT_EQ(run_app("render grid --out '" + dir.file("a") + "' --grid symmetric:4x4 --spacing-m 0.01 --radius-m 0.02")
                .exit_code,
            2);
  EXPECT_EQ(run_app("render grid --out '" + dir.file("b") + "' --model nosuch").exit_code, 2);
  EXPECT_EQ(run_app("render disk --out '" + dir.file("c.png") + "' --radius -3").exit_code, 2);
  EXPECT_EQ(run_app("render disk --out '" + dir.file("d.png") + "' --size 0x10").exit_code, 2);
  EXPECT_FALSE(std::filesystem::exists(dir.file("a")));
}

TEST(CliDetect, VnlogRowsInCanonicalOrderAndNotFoundRows) {
  TempDir dir;
  ASSERT_EQ(run_app("render grid --out '" + dir.file("set") +
                    "' --grid symmetric:5x4 --spacing-m 0.03 --radius-m 0.009 --views 2 --size 800x600 --seed 2")
                .exit_code,
            0);
  const std::string flat = dir.file("flat.png");
  ASSERT_EQ(run_app("render disk --out '" + flat + "' --radius 10 --dot 150 --background 150").exit_code, 0);
  const auto r = run_app("detect --grid symmetric:5x4 --draw '" + dir.file("draw") + "' '" + dir.file("set/view_00.png") +
                         "' '" + flat + "' '" + dir.file("set/view_01.png") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto l = lines(r.out);
  ASSERT_EQ(l.size(), 1u + 20 + 1 + 20) << r.out;
  EXPECT_EQ(l[0], "# image row col x y");
  std::istringstream first(l[1]);
  std::string name;
  int row = -1, col = -1;
  first >> name >> row >> col;
  EXPECT_EQ(name, dir.file("set/view_00.png"));
  EXPECT_EQ(row, 0);
  EXPECT_EQ(col, 0);
  std::istringstream sixth(l[6]);
  sixth >> name >> row >> col;
  EXPECT_EQ(row, 1);  // five dots per row, then the next row
  EXPECT_EQ(col, 0);
  EXPECT_EQ(l[21], flat + " - - - -");
  EXPECT_NE(r.err.find(flat), std::string::npos) << "the reason goes to stderr";
  EXPECT_TRUE(std::filesystem::exists(dir.file("draw/view_00.png")));
  EXPECT_TRUE(std::filesystem::exists(dir.file("draw/flat.png")));
}

TEST(CliDetect, MrcalCornersCacheFormat) {
  TempDir dir;
  ASSERT_EQ(run_app("render grid --out '" + dir.file("set") +
                    "' --grid symmetric:5x4 --spacing-m 0.03 --radius-m 0.009 --views 1 --size 800x600")
                .exit_code,
            0);
  const auto r = run_app("detect --grid symmetric:5x4 --format mrcal '" + dir.file("set/view_00.png") + "' '" +
                         dir.file("set/truth.json") + "'");
  EXPECT_NE(r.exit_code, 0) << "truth.json is not an image";
  const auto l = lines(r.out);
  ASSERT_EQ(l.size(), 1u + 20) << r.out << r.err;
  EXPECT_EQ(l[0], "# filename x y level");
  std::istringstream row(l[1]);
  std::string name, level;
  double x, y;
  row >> name >> x >> y >> level;
  EXPECT_EQ(level, "0");
  const auto bad = run_app("detect --grid hexagonal:5x4 --format mrcal '" + dir.file("set/view_00.png") + "'");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("mrcal"), std::string::npos);
}

TEST(CliCalibrate, DemoConfigCalibratesNearTheTruthAndWritesEveryFile) {
  TempDir dir;
  const auto r = run_app("calibrate --config '" + std::string(CIRCLECAL_SOURCE_DIR) + "/config/demo.yaml' --out '" +
                         dir.file("out") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  for (const char* f : {"camera.yaml", "camera_info.yaml", "camera.cameramodel", "report.json", "detections.vnl"})
    EXPECT_TRUE(std::filesystem::exists(dir.file(std::string("out/") + f))) << f;
  // The demo's true fx is 864 px (0.9 x 960). Without the bias model (a later issue) the
  // perspective bias of circle centres pulls it by ~0.15 px; 1 px catches a broken solve.
  const auto pos = r.out.find("fx  = ");
  ASSERT_NE(pos, std::string::npos) << r.out;
  EXPECT_NEAR(std::stod(r.out.substr(pos + 6)), 864.0, 1.0);
}

TEST(CliCalibrate, BadConfigNamesFileAndLineAndWritesNothing) {
  TempDir dir;
  const std::string cfg = dir.file("bad.yaml");
  std::ofstream(cfg) << "images: [\"*.png\"]\ngrid: {kind: symmetric, cols: twelve, rows: 9, spacing_m: 0.02, "
                        "radius_m: 0.006}\ncamera: {model: opencv5}\noutput: out/\n";
  const auto r = run_app("calibrate --config '" + cfg + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("bad.yaml:2:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("grid.cols"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("out")));
}

// ---- Truncated images (docs/errors.md): an error naming the file, unless --allow-truncated,
// which reads them with a warning on stderr.
namespace {
const std::string kDemo = std::string(CIRCLECAL_SOURCE_DIR) + "/data/demo";

// A demo view as a JPEG cut to a third of its bytes, and the same view intact.
void write_jpegs(const TempDir& dir, const std::string& view = "view_00") {
  const cv::Mat m = cv::imread(kDemo + "/" + view + ".png", cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(m.empty());
  std::vector<uchar> buf;
  ASSERT_TRUE(cv::imencode(".jpg", m, buf, {cv::IMWRITE_JPEG_QUALITY, 95}));
  std::ofstream(dir.file("full.jpg"), std::ios::binary).write(reinterpret_cast<const char*>(buf.data()), buf.size());
  std::ofstream(dir.file("cut.jpg"), std::ios::binary).write(reinterpret_cast<const char*>(buf.data()), buf.size() / 3);
}
int rows_for(const std::string& out, const std::string& image) {
  int n = 0;
  for (const std::string& l : lines(out)) n += l.rfind(image + " ", 0) == 0;
  return n;
}
}  // namespace

TEST(CliLocate, TruncatedJpegIsAnErrorUnlessAllowed) {
  TempDir dir;
  write_jpegs(dir);
  const std::string cut = dir.file("cut.jpg"), full = dir.file("full.jpg");
  const auto r = run_app("locate '" + full + "' '" + cut + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("error: cannot read image '" + cut + "': truncated or corrupt JPEG data (libjpeg: Premature end"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(rows_for(r.out, full), 80) << "the intact image is still located";
  EXPECT_EQ(rows_for(r.out, cut), 0);
  const auto allowed = run_app("locate --allow-truncated '" + cut + "'");
  EXPECT_EQ(allowed.exit_code, 0) << allowed.err;
  EXPECT_NE(allowed.err.find("warning: image '" + cut + "': truncated or corrupt JPEG data"), std::string::npos)
      << allowed.err;
  // The top third survives: the dots there are located, the grey rest has none.
  const int rows = rows_for(allowed.out, cut);
  EXPECT_GT(rows, 0);
  EXPECT_LT(rows, 80);
}

TEST(CliDetect, TruncatedJpegIsAnErrorUnlessAllowed) {
  TempDir dir;
  write_jpegs(dir);
  const std::string cut = dir.file("cut.jpg"), full = dir.file("full.jpg");
  const auto r = run_app("detect --grid symmetric:10x8 '" + full + "' '" + cut + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("error: cannot read image '" + cut + "': truncated or corrupt JPEG data"), std::string::npos)
      << r.err;
  EXPECT_EQ(rows_for(r.out, full), 80) << r.err;
  const auto allowed = run_app("detect --allow-truncated --grid symmetric:10x8 '" + full + "' '" + cut + "'");
  EXPECT_EQ(allowed.exit_code, 0) << allowed.err;
  EXPECT_NE(allowed.err.find("warning: image '" + cut + "': truncated or corrupt JPEG data"), std::string::npos)
      << allowed.err;
  EXPECT_NE(allowed.out.find(cut + " - - - -"), std::string::npos) << "a third of the board is no grid";
  EXPECT_EQ(rows_for(allowed.out, full), 80);
}

TEST(CliDetect, GreyPngsAndJpegsNeedNoOpenCvCodecs) {
  // read_image decodes greyscale PNGs and JPEGs itself, and OpenCV's imgcodecs (with GDAL's
  // ~120 libraries: most of a process's start-up) is opened only when a codec is needed
  // (io/codecs.hpp): the loader's own log (glibc's LD_DEBUG=libs) says whether it was.
  TempDir dir;
  write_jpegs(dir);
  const std::string png = kDemo + "/view_00.png", jpg = dir.file("full.jpg");
  const auto loads_codecs = [&](const std::string& args) {
    setenv("LD_DEBUG", "libs", 1);
    const auto r = run_app(args);
    unsetenv("LD_DEBUG");
    EXPECT_EQ(r.exit_code, 0) << args << ": " << r.err;
    if (r.err.find("calling init:") == std::string::npos) return -1;  // no loader log (secure mode)
    return r.err.find("libopencv_imgcodecs") != std::string::npos ? 1 : 0;
  };
  const int plain = loads_codecs("detect --grid symmetric:10x8 '" + png + "' '" + jpg + "'");
  if (plain < 0) GTEST_SKIP() << "the dynamic loader writes no LD_DEBUG log here";
  EXPECT_EQ(plain, 0) << "detect on a grey PNG and a JPEG opened OpenCV's codecs";
  // Drawing writes PNGs with OpenCV's encoder: then it is opened.
  EXPECT_EQ(loads_codecs("detect --grid symmetric:10x8 --draw '" + dir.file("drawn") + "' '" + png + "'"), 1);
}

TEST(CliCalibrate, TruncatedImageIsAnErrorUnlessAllowedByFlagOrConfig) {
  TempDir dir;
  write_jpegs(dir);
  const std::string cut = dir.file("cut.jpg");
  auto config = [&](const std::string& name, const std::string& extra) {
    std::ofstream(dir.file(name)) << "images: ['" << kDemo << "/view_0[0-4].png', '" << cut << "']\n"
                                  << "grid: {kind: symmetric, cols: 10, rows: 8, spacing_m: 0.025, radius_m: 0.0075}\n"
                                  << "camera: {model: opencv5}\noutput: '" << dir.file("out_" + name) << "'\n"
                                  << "threads: 1\n"
                                  << extra;
    return dir.file(name);
  };
  const std::string plain = config("plain.yaml", ""), allowing = config("allowing.yaml", "allow_truncated: true\n");
  const auto r = run_app("calibrate --config '" + plain + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("error: cannot read image '" + cut + "': truncated or corrupt JPEG data"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("(listed by " + plain + ")"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("out_plain.yaml"))) << "nothing written";
  for (const auto& [args, out] : {std::pair<std::string, std::string>{"--config '" + plain + "' --allow-truncated",
                                                                      "out_plain.yaml"},
                                  {"--config '" + allowing + "'", "out_allowing.yaml"}}) {
    const auto ok = run_app("calibrate " + args);
    EXPECT_EQ(ok.exit_code, 0) << args << "\n" << ok.out << ok.err;
    EXPECT_NE(ok.err.find("warning: image '" + cut + "': truncated or corrupt JPEG data"), std::string::npos) << ok.err;
    EXPECT_NE(ok.out.find("from 5 of the 6 images"), std::string::npos) << ok.out;
    EXPECT_TRUE(std::filesystem::exists(dir.file(out + "/camera.yaml"))) << args;
  }
  std::ofstream(dir.file("wrong.yaml")) << "images: ['" << cut << "']\ngrid: {kind: symmetric, cols: 10, rows: 8, "
                                        << "spacing_m: 0.025, radius_m: 0.0075}\ncamera: {model: opencv5}\n"
                                        << "output: out/\nallow_truncated: perhaps\n";
  const auto wrong = run_app("calibrate --config '" + dir.file("wrong.yaml") + "'");
  EXPECT_EQ(wrong.exit_code, 1);
  EXPECT_NE(wrong.err.find("wrong.yaml:5:18: allow_truncated: expected true or false, got 'perhaps'"), std::string::npos)
      << wrong.err;
}
