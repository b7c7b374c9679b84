#include <circlecal/calib_io.hpp>
#include <circlecal/error.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

extern "C" {
#include <mrcal/mrcal.h>
}

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace circlecal {
namespace {

namespace fs = std::filesystem;

// Distinctive values that need all 17 significant digits to round-trip.
CalibrationResult make_result(CameraModel model) {
  CalibrationResult r;
  r.status = CalibrationStatus::converged;
  r.converged = true;
  r.message = "converged after \"7\" iterations";
  r.intrinsics.model = model;
  r.intrinsics.width = 1280;
  r.intrinsics.height = 960;
  std::vector<double> all = {912.34567890123456, 905.12345678901234, 645.98765432109876, 478.01234567890123,
                             -0.21234567890123456, 0.081234567890123456, 1.2345678901234567e-3,
                             -5.4321098765432109e-4, -0.011234567890123456, 0.010987654321098765,
                             2.3456789012345678e-3, 9.8765432109876543e-4};
  if (model == CameraModel::fisheye4) all = {520.1234567890123, 518.9876543210987, 641.11111111111111,
                                             482.22222222222222, 0.031234567890123, -0.012345678901234,
                                             0.0041234567890123, -0.0011234567890123};
  all.resize(static_cast<std::size_t>(num_params(model)));
  r.intrinsics.params = all;
  for (std::size_t i = 0; i < all.size(); ++i) r.param_stddev.push_back(1e-3 * (static_cast<double>(i) + 1.0) / 3.0);
  r.rms_reprojection_error_px = 0.051234567890123456;
  r.view_rms_px = {0.041234567890123456, 0.061234567890123456, 0.0523456789012345678};
  r.view_used = {true, true, false};
  r.cam_from_board.resize(3);
  r.cam_from_board[1].rotation_rad = {0.1, -0.2, 0.30000000000000004};
  r.cam_from_board[1].translation_m = {0.01, 0.02, 0.7};
  r.outliers = {{1, 17}, {2, 3}};
  r.solver_summary = "Ceres Solver Report: Iterations: 7";
  r.iterations = 7;
  return r;
}

void expect_rel(double expected, double actual, const std::string& what) {
  EXPECT_LE(std::abs(actual - expected), 1e-15 * std::abs(expected)) << what << ": " << actual << " vs " << expected;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class CalibWritersTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("circlecal_writers_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  int count_entries() const {
    int n = 0;
    for (const auto& e : fs::directory_iterator(dir_)) { (void)e; ++n; }
    return n;
  }
  fs::path dir_;
};

// The keys of camera.yaml, in order (calib_io.hpp).
const std::vector<std::string> kYamlKeys = {"model",          "image_width",          "image_height",
                                            "camera_matrix",  "distortion_coefficients", "avg_reprojection_error",
                                            "nframes",        "per_view_reprojection_errors", "extrinsic_parameters",
                                            "view_used"};

// The distortion coefficients camera.yaml must hold: OpenCV's order; pinhole: 5 zeros.
std::vector<double> expected_distortion(const CalibrationResult& r) {
  const auto& p = r.intrinsics.params;
  return p.size() > 4 ? std::vector<double>(p.begin() + 4, p.end()) : std::vector<double>(5, 0.0);
}
// Per view: rotation_rad then translation_m.
std::vector<double> expected_extrinsics(const CalibrationResult& r) {
  std::vector<double> e;
  for (const Pose& pose : r.cam_from_board)
    for (const Eigen::Vector3d* v : {&pose.rotation_rad, &pose.translation_m}) e.insert(e.end(), {v->x(), v->y(), v->z()});
  return e;
}

// A matrix node read with FileNode::mat() (which throws on a YAML sequence): its size, type
// and values.
void expect_mat(const cv::FileStorage& fs, const std::string& key, int rows, int cols, int type,
                const std::vector<double>& values) {
  SCOPED_TRACE(key);
  ASSERT_TRUE(fs[key].isMap()) << "not an !!opencv-matrix";
  cv::Mat m;
  ASSERT_NO_THROW(m = fs[key].mat());
  ASSERT_EQ(m.rows, rows);
  ASSERT_EQ(m.cols, cols);
  ASSERT_EQ(m.type(), type);
  cv::Mat d;
  m.convertTo(d, CV_64F);
  ASSERT_EQ(values.size(), d.total());
  for (std::size_t i = 0; i < values.size(); ++i)
    expect_rel(values[i], d.at<double>(static_cast<int>(i / cols), static_cast<int>(i % cols)), key);
}

void check_yaml(const fs::path& path, const CalibrationResult& r) {
  cv::FileStorage fs(path.string(), cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  EXPECT_EQ(fs.root().keys(), kYamlKeys);
  const auto& p = r.intrinsics.params;
  ASSERT_TRUE(fs["model"].isString());
  EXPECT_EQ(static_cast<std::string>(fs["model"]), to_string(r.intrinsics.model));
  for (const char* k : {"image_width", "image_height", "nframes"}) EXPECT_TRUE(fs[k].isInt()) << k;
  EXPECT_EQ(static_cast<int>(fs["image_width"]), 1280);
  EXPECT_EQ(static_cast<int>(fs["image_height"]), 960);
  EXPECT_EQ(static_cast<int>(fs["nframes"]), 3);
  ASSERT_TRUE(fs["avg_reprojection_error"].isReal());
  expect_rel(r.rms_reprojection_error_px, static_cast<double>(fs["avg_reprojection_error"]), "rms");
  expect_mat(fs, "camera_matrix", 3, 3, CV_64F, {p[0], 0, p[2], 0, p[1], p[3], 0, 0, 1});
  const std::vector<double> dist = expected_distortion(r);
  expect_mat(fs, "distortion_coefficients", 1, static_cast<int>(dist.size()), CV_64F, dist);
  expect_mat(fs, "per_view_reprojection_errors", 3, 1, CV_64F, r.view_rms_px);
  expect_mat(fs, "extrinsic_parameters", 3, 6, CV_64F, expected_extrinsics(r));
  expect_mat(fs, "view_used", 3, 1, CV_32S, {1, 1, 0});
}

TEST_F(CalibWritersTest, OpenCVYamlRoundTripsAllModels) {
  for (CameraModel m : {CameraModel::pinhole, CameraModel::opencv4, CameraModel::opencv5, CameraModel::opencv8,
                        CameraModel::fisheye4}) {
    SCOPED_TRACE(to_string(m));
    const CalibrationResult r = make_result(m);
    const fs::path path = dir_ / "camera.yaml";
    write_opencv_yaml(path.string(), r);
    check_yaml(path, r);
    EXPECT_EQ(count_entries(), 1);  // no temp file left behind
  }
  const std::string text = read_text(dir_ / "camera.yaml");
  EXPECT_NE(text.find("model: fisheye4"), std::string::npos) << text;
  EXPECT_NE(text.find("!!opencv-matrix"), std::string::npos);
}

// The same keys through OpenCV's Python binding (cv2.FileStorage), as a user of cv2 reads
// them: tests/read_camera_yaml.py prints what it read as JSON.
TEST_F(CalibWritersTest, PythonCv2ReadsEveryKey) {
  std::string python;
  for (const char* candidate : {"/usr/bin/python3", "python3"})
    if (python.empty() && std::system((std::string(candidate) + " -c 'import cv2' >/dev/null 2>&1").c_str()) == 0)
      python = candidate;
  if (python.empty()) GTEST_SKIP() << "no python3 with cv2 (Debian: python3-opencv): skipping";
  for (CameraModel m : {CameraModel::opencv5, CameraModel::pinhole, CameraModel::fisheye4}) {
    SCOPED_TRACE(to_string(m));
    const CalibrationResult r = make_result(m);
    const fs::path yaml = dir_ / "camera.yaml", json_out = dir_ / "read.json";
    write_opencv_yaml(yaml.string(), r);
    const std::string cmd = python + " '" + CIRCLECAL_SOURCE_DIR + "/tests/read_camera_yaml.py' '" + yaml.string() +
                            "' > '" + json_out.string() + "'";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    const nlohmann::json j = nlohmann::json::parse(read_text(json_out));
    std::vector<std::string> keys;
    for (const auto& [k, v] : j.items()) keys.push_back(k);
    std::vector<std::string> sorted_expected = kYamlKeys;
    std::sort(sorted_expected.begin(), sorted_expected.end());
    EXPECT_EQ(keys, sorted_expected);  // nlohmann's object is sorted
    EXPECT_EQ(j["model"], to_string(m));
    EXPECT_EQ(j["image_width"], 1280);
    EXPECT_EQ(j["image_height"], 960);
    EXPECT_EQ(j["nframes"], 3);
    expect_rel(r.rms_reprojection_error_px, j["avg_reprojection_error"].get<double>(), "rms");
    auto expect_matrix = [&](const char* key, int rows, int cols, const char* dtype, const std::vector<double>& v) {
      SCOPED_TRACE(key);
      EXPECT_EQ(j[key]["rows"], rows);
      EXPECT_EQ(j[key]["cols"], cols);
      EXPECT_EQ(j[key]["dtype"], dtype);
      const std::vector<double> got = j[key]["data"].get<std::vector<double>>();
      ASSERT_EQ(got.size(), v.size());
      for (std::size_t i = 0; i < v.size(); ++i) expect_rel(v[i], got[i], key);
    };
    const auto& p = r.intrinsics.params;
    expect_matrix("camera_matrix", 3, 3, "float64", {p[0], 0, p[2], 0, p[1], p[3], 0, 0, 1});
    const std::vector<double> dist = expected_distortion(r);
    expect_matrix("distortion_coefficients", 1, static_cast<int>(dist.size()), "float64", dist);
    expect_matrix("per_view_reprojection_errors", 3, 1, "float64", r.view_rms_px);
    expect_matrix("extrinsic_parameters", 3, 6, "float64", expected_extrinsics(r));
    expect_matrix("view_used", 3, 1, "int32", {1, 1, 0});
  }
}

TEST_F(CalibWritersTest, CameramodelReadByLibmrcal) {
  const struct { CameraModel model; mrcal_lensmodel_type_t type; } cases[] = {
      {CameraModel::pinhole, MRCAL_LENSMODEL_PINHOLE},
      {CameraModel::opencv4, MRCAL_LENSMODEL_OPENCV4},
      {CameraModel::opencv5, MRCAL_LENSMODEL_OPENCV5},
      {CameraModel::opencv8, MRCAL_LENSMODEL_OPENCV8}};
  for (const auto& c : cases) {
    SCOPED_TRACE(to_string(c.model));
    const CalibrationResult r = make_result(c.model);
    const fs::path path = dir_ / "camera.cameramodel";
    write_mrcal_cameramodel(path.string(), r);
    mrcal_cameramodel_t* m = mrcal_read_cameramodel_file(path.c_str());
    ASSERT_NE(m, nullptr) << read_text(path);
    EXPECT_EQ(m->lensmodel.type, c.type);
    EXPECT_EQ(mrcal_lensmodel_num_params(&m->lensmodel), num_params(c.model));
    for (int i = 0; i < num_params(c.model); ++i)
      expect_rel(r.intrinsics.params[static_cast<std::size_t>(i)], m->intrinsics[i], "intrinsics");
    EXPECT_EQ(m->imagersize[0], 1280u);
    EXPECT_EQ(m->imagersize[1], 960u);
    for (int i = 0; i < 6; ++i) EXPECT_EQ(m->rt_cam_ref[i], 0.0);
    mrcal_free_cameramodel(&m);
    EXPECT_EQ(m, nullptr);
  }
}

TEST_F(CalibWritersTest, CameramodelReadByPythonMrcal) {
  // The python3 on PATH may be a pyenv shim without the system's mrcal; try the system one too.
  std::string python;
  for (const char* candidate : {"python3", "/usr/bin/python3"}) {
    const std::string probe = std::string(candidate) + " -c 'import mrcal' >/dev/null 2>&1";
    if (std::system(probe.c_str()) == 0) { python = candidate; break; }
  }
  if (python.empty()) GTEST_SKIP() << "Python mrcal not importable";
  const CalibrationResult r = make_result(CameraModel::opencv8);
  const fs::path path = dir_ / "camera.cameramodel";
  const fs::path out = dir_ / "py.txt";
  write_mrcal_cameramodel(path.string(), r);
  const std::string cmd = python + " -c \"import mrcal,sys; m=mrcal.cameramodel(sys.argv[1]); "
                          "print(m.intrinsics()[0]); print(' '.join(repr(float(x)) for x in m.intrinsics()[1])); "
                          "print(*m.imagersize())\" '" + path.string() + "' > '" + out.string() + "'";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream in(out);
  std::string lensmodel;
  in >> lensmodel;
  EXPECT_EQ(lensmodel, "LENSMODEL_OPENCV8");
  for (double expected : r.intrinsics.params) {
    std::string tok;
    in >> tok;
    expect_rel(expected, std::strtod(tok.c_str(), nullptr), "python intrinsics");
  }
  int w = 0, h = 0;
  in >> w >> h;
  EXPECT_EQ(w, 1280);
  EXPECT_EQ(h, 960);
}

TEST_F(CalibWritersTest, CameramodelRejectsFisheye) {
  const fs::path path = dir_ / "fish.cameramodel";
  try {
    write_mrcal_cameramodel(path.string(), make_result(CameraModel::fisheye4));
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("fish.cameramodel"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("fisheye4"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(path));
  EXPECT_EQ(count_entries(), 0);
}

TEST_F(CalibWritersTest, ReportJsonRoundTrips) {
  CalibrationResult r = make_result(CameraModel::opencv5);
  r.residuals_px = {{{0.125, -0.25}}, {}, {}};
  r.bias_px = {{{0.0625, 0.1}}, {}, {}};
  ReportExtras x;
  x.locator = "moments";
  x.timings_s = {{"locate", 1.2345678901234567}, {"calibrate", 0.30000000000000004}};
  x.versions = {{"circlecal", "0.3.1"}, {"opencv", "4.6.0"}};
  x.image_paths = {"a.png", "b.png", "c.png"};
  const fs::path path = dir_ / "report.json";
  write_report_json(path.string(), r, x);
  const nlohmann::json j = nlohmann::json::parse(read_text(path));
  EXPECT_EQ(j.at("model"), "opencv5");
  EXPECT_EQ(j.at("image_width"), 1280);
  EXPECT_EQ(j.at("status"), "converged");
  EXPECT_EQ(j.at("converged"), true);
  EXPECT_EQ(j.at("message"), r.message);
  const std::vector<std::string> names = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};
  ASSERT_EQ(j.at("parameters").size(), names.size());
  for (std::size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ(j["parameters"][i].at("name"), names[i]);
    EXPECT_EQ(j["parameters"][i].at("value").get<double>(), r.intrinsics.params[i]);
    EXPECT_EQ(j["parameters"][i].at("sigma").get<double>(), r.param_stddev[i]);
  }
  EXPECT_EQ(j.at("rms_reprojection_error_px").get<double>(), r.rms_reprojection_error_px);
  EXPECT_EQ(j.at("view_rms_px").get<std::vector<double>>(), r.view_rms_px);
  ASSERT_EQ(j.at("outliers").size(), 2u);
  EXPECT_EQ(j["outliers"][0].at("view"), 1);
  EXPECT_EQ(j["outliers"][0].at("point"), 17);
  EXPECT_EQ(j["outliers"][1].at("point"), 3);
  EXPECT_EQ(j.at("iterations"), 7);
  EXPECT_EQ(j.at("solver_summary"), r.solver_summary);
  EXPECT_EQ(j["cam_from_board"][1]["rotation_rad"][2].get<double>(), 0.30000000000000004);
  EXPECT_EQ(j["cam_from_board"][2]["used"], false);
  EXPECT_EQ(j["cam_from_board"][0]["residuals_px"][0][1].get<double>(), -0.25);
  EXPECT_EQ(j["cam_from_board"][0]["bias_px"][0][0].get<double>(), 0.0625);
  EXPECT_EQ(j["cam_from_board"][1]["bias_px"].size(), 0u);
  EXPECT_EQ(j.at("locator"), "moments");
  EXPECT_EQ(j["timings_s"].at("locate").get<double>(), 1.2345678901234567);
  EXPECT_EQ(j["versions"].at("opencv"), "4.6.0");
  EXPECT_EQ(j.at("image_paths").get<std::vector<std::string>>(), x.image_paths);
}

TEST_F(CalibWritersTest, UnwritableDirectoryThrowsNamingFile) {
  const fs::path missing = dir_ / "no_such_dir";
  const CalibrationResult r = make_result(CameraModel::opencv5);
  const std::string targets[] = {(missing / "camera.yaml").string(), (missing / "camera.cameramodel").string(),
                                 (missing / "report.json").string()};
  for (int k = 0; k < 3; ++k) {
    try {
      if (k == 0) write_opencv_yaml(targets[k], r);
      if (k == 1) write_mrcal_cameramodel(targets[k], r);
      if (k == 2) write_report_json(targets[k], r, ReportExtras{});
      ADD_FAILURE() << "expected an Error for " << targets[k];
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(targets[k]), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(count_entries(), 0);  // nothing created anywhere, no temp file
  if (::geteuid() != 0) {  // a read-only directory (root ignores permissions)
    const fs::path ro = dir_ / "ro";
    fs::create_directory(ro);
    fs::permissions(ro, fs::perms::owner_read | fs::perms::owner_exec);
    EXPECT_THROW(write_opencv_yaml((ro / "camera.yaml").string(), r), Error);
    fs::permissions(ro, fs::perms::owner_all);
    EXPECT_TRUE(fs::is_empty(ro));
  }
}

TEST_F(CalibWritersTest, FailedWriteLeavesExistingFileIntact) {
  const fs::path path = dir_ / "report.json";
  { std::ofstream(path) << "original contents\n"; }
  // Make the write itself fail mid-way (works as root too): cap the file size.
  struct rlimit old {};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
  auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  struct rlimit small = old;
  small.rlim_cur = 64;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  std::string what;
  try {
    write_report_json(path.string(), make_result(CameraModel::opencv8), ReportExtras{});
  } catch (const Error& e) {
    what = e.what();
  }
  ::setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_NE(what.find(path.string()), std::string::npos) << "no Error naming the file: " << what;
  EXPECT_EQ(read_text(path), "original contents\n");
  EXPECT_EQ(count_entries(), 1);  // the temp file was removed

  // A model/parameter mismatch is refused before anything is written.
  CalibrationResult bad = make_result(CameraModel::opencv5);
  bad.intrinsics.params.pop_back();
  const fs::path yaml = dir_ / "camera.yaml";
  { std::ofstream(yaml) << "keep me\n"; }
  EXPECT_THROW(write_opencv_yaml(yaml.string(), bad), Error);
  EXPECT_EQ(read_text(yaml), "keep me\n");
  EXPECT_EQ(count_entries(), 2);
}

}  // namespace
}  // namespace circlecal
