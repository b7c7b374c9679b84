// The rig's writers (rig_io.hpp): stereo.yaml and report.json.
#include <circlecal/rig_io.hpp>

#include <circlecal/atomic_file.hpp>
#include <circlecal/error.hpp>

#include "io/cv_camera.hpp"
#include "io/writer_detail.hpp"

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include <cmath>
#include <string>

namespace circlecal {
namespace {

using nlohmann::json;

cv::Mat to_cv(const Eigen::MatrixXd& m) {
  cv::Mat out;
  cv::eigen2cv(m, out);
  return out;
}

}  // namespace

Pose second_from_first(const RigResult& rig, std::size_t first, std::size_t second) {
  const Pose& a = rig.cameras.at(first).cam_from_ref;
  const Pose& b = rig.cameras.at(second).cam_from_ref;
  const Eigen::Matrix3d Ra = rotation_matrix(a.rotation_rad), Rb = rotation_matrix(b.rotation_rad);
  // x_a = Ra x_ref + ta, x_b = Rb x_ref + tb  =>  x_b = Rb Ra^T x_a + tb - Rb Ra^T ta.
  const Eigen::Matrix3d R = Rb * Ra.transpose();
  return {angle_axis_of(R), b.translation_m - R * a.translation_m};
}

namespace {

// A camera's Kalibr distortion model and coefficients; false when Kalibr has none for it.
bool kalibr_lens(const CameraIntrinsics& c, std::string* model, std::vector<double>* coeffs) {
  const std::vector<double> d(c.params.begin() + 4, c.params.end());
  switch (c.model) {
    case CameraModel::pinhole: *model = "radtan", *coeffs = {0.0, 0.0, 0.0, 0.0}; return true;
    case CameraModel::opencv4: *model = "radtan", *coeffs = d; return true;
    case CameraModel::opencv5:
      if (d[4] != 0.0) return false;
      *model = "radtan", *coeffs = {d.begin(), d.begin() + 4};
      return true;
    case CameraModel::fisheye4: *model = "equidistant", *coeffs = d; return true;
    default: return false;
  }
}

}  // namespace

bool kalibr_camchain_supported(const RigResult& rig, std::string* why) {
  for (const RigCameraResult& cam : rig.cameras) {
    std::string model;
    std::vector<double> coeffs;
    const CameraIntrinsics& c = cam.calibration.intrinsics;
    if (static_cast<int>(c.params.size()) == num_params(c.model) && kalibr_lens(c, &model, &coeffs)) continue;
    if (why)
      *why = "camera '" + cam.name + "' is " + to_string(c.model) +
             (c.model == CameraModel::opencv5 ? " with k3 != 0" : "") +
             ", which Kalibr's lenses (radtan k1 k2 p1 p2, equidistant) cannot hold; "
             "calibrate with pinhole, opencv4, opencv5 with fix_k3, or fisheye4";
    return false;
  }
  return true;
}

void write_kalibr_camchain(const std::string& path, const RigResult& rig) {
  std::string why;
  if (!kalibr_camchain_supported(rig, &why)) throw Error("cannot write '" + path + "': " + why);
  std::string text;
  for (std::size_t n = 0; n < rig.cameras.size(); ++n) {
    const CalibrationResult& r = rig.cameras[n].calibration;
    io_detail::check_intrinsics(path, r);
    const CameraIntrinsics& c = r.intrinsics;
    std::string model;
    std::vector<double> coeffs;
    kalibr_lens(c, &model, &coeffs);
    text += "cam" + std::to_string(n) + ":\n";
    if (n > 0) {
      const Pose rel = second_from_first(rig, n - 1, n);
      const Eigen::Matrix3d R = rotation_matrix(rel.rotation_rad);
      text += "  T_cn_cnm1:\n";
      for (int i = 0; i < 3; ++i)
        text += "  - " + io_detail::g17_list({R(i, 0), R(i, 1), R(i, 2), rel.translation_m[i]}) + "\n";
      text += "  - [0.0, 0.0, 0.0, 1.0]\n";
      text += "  cam_overlaps: [" + std::to_string(n - 1) + "]\n";
    }
    text += "  camera_model: pinhole\n";
    text += "  distortion_coeffs: " + io_detail::g17_list(coeffs) + "\n";
    text += "  distortion_model: " + model + "\n";
    text += "  intrinsics: " + io_detail::g17_list({c.params[0], c.params[1], c.params[2], c.params[3]}) + "\n";
    text += "  resolution: [" + std::to_string(c.width) + ", " + std::to_string(c.height) + "]\n";
    text += "  rostopic: /" + rig.cameras[n].name + "/image_raw\n";
  }
  write_file_atomically(path, text);
}

double rig_baseline_m(const Pose& cam_from_ref) { return cam_from_ref.translation_m.norm(); }

void write_stereo_yaml(const std::string& path, const RigResult& rig, std::size_t first, std::size_t second) {
  if (first >= rig.cameras.size() || second >= rig.cameras.size() || first == second)
    throw Error("cannot write '" + path + "': a stereo pair needs two different cameras of the rig (" +
                std::to_string(rig.cameras.size()) + " cameras)");
  const CalibrationResult& r1 = rig.cameras[first].calibration;
  const CalibrationResult& r2 = rig.cameras[second].calibration;
  io_detail::check_intrinsics(path, r1);
  io_detail::check_intrinsics(path, r2);
  const CameraIntrinsics& c1 = r1.intrinsics;
  const CameraIntrinsics& c2 = r2.intrinsics;
  const Pose rel = second_from_first(rig, first, second);
  const Eigen::Matrix3d R = rotation_matrix(rel.rotation_rad);
  const Eigen::Vector3d T = rel.translation_m;
  Eigen::Matrix3d Tx;
  Tx << 0.0, -T.z(), T.y(), T.z(), 0.0, -T.x(), -T.y(), T.x(), 0.0;
  const Eigen::Matrix3d E = Tx * R;
  Eigen::Matrix3d K1, K2;
  cv::cv2eigen(io_detail::camera_matrix(c1), K1);
  cv::cv2eigen(io_detail::camera_matrix(c2), K2);
  const Eigen::Matrix3d F = K2.inverse().transpose() * E * K1.inverse();

  std::string text;
  try {
    cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    if (!fs.isOpened()) throw Error("cannot write '" + path + "': cv::FileStorage failed to open");
    fs << "model1" << std::string(to_string(c1.model)) << "model2" << std::string(to_string(c2.model));
    fs << "camera_name1" << rig.cameras[first].name << "camera_name2" << rig.cameras[second].name;
    fs << "image_width1" << c1.width << "image_height1" << c1.height;
    fs << "image_width2" << c2.width << "image_height2" << c2.height;
    const cv::Mat M1 = io_detail::camera_matrix(c1), M2 = io_detail::camera_matrix(c2);
    const cv::Mat D1 = io_detail::distortion_row(c1), D2 = io_detail::distortion_row(c2);
    const cv::Mat Rcv = to_cv(R), Tcv = to_cv(T);
    fs << "M1" << M1 << "D1" << D1 << "M2" << M2 << "D2" << D2;
    fs << "R" << Rcv << "T" << Tcv << "E" << to_cv(E) << "F" << to_cv(F);
    const bool fish1 = c1.model == CameraModel::fisheye4, fish2 = c2.model == CameraModel::fisheye4;
    if (fish1 == fish2) {
      cv::Mat R1, R2, P1, P2, Q;
      const cv::Size size(c1.width, c1.height);
      if (fish1)
        cv::fisheye::stereoRectify(M1, D1, M2, D2, size, Rcv, Tcv, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, size,
                                   0.0, 1.0);
      else
        cv::stereoRectify(M1, D1, M2, D2, size, Rcv, Tcv, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, -1.0, size);
      fs << "R1" << R1 << "R2" << R2 << "P1" << P1 << "P2" << P2 << "Q" << Q;
    }
    fs << "rms_reprojection_error_px" << rig.rms_reprojection_error_px;
    text = fs.releaseAndGetString();
  } catch (const cv::Exception& e) {
    throw Error("cannot write '" + path + "': OpenCV: " + e.what());
  }
  write_file_atomically(path, text);
}

void write_rig_report_json(const std::string& path, const RigResult& rig, const RigReportExtras& extras) {
  json j;
  io_detail::put_status(j, rig);
  j["observation_sigma_px"] = rig.observation_sigma_px;
  j["reference"] = rig.cameras.empty() ? json(nullptr) : json(rig.cameras.front().name);
  json cams = json::array();
  for (std::size_t c = 0; c < rig.cameras.size(); ++c) {
    const RigCameraResult& cam = rig.cameras[c];
    const CalibrationResult& r = cam.calibration;
    json jc = io_detail::camera_json(r);
    jc["name"] = cam.name;
    jc["rms_reprojection_error_px"] = r.rms_reprojection_error_px;
    jc["cam_from_ref"] = io_detail::pose_json(cam.cam_from_ref);
    jc["cam_from_ref"]["sigma"] = cam.cam_from_ref_stddev;
    jc["baseline_m"] = rig_baseline_m(cam.cam_from_ref);
    jc["views_used"] = r.views_used();
    jc["files"] = c < extras.files.size() ? json(extras.files[c]) : json::array();
    cams.push_back(jc);
  }
  j["cameras"] = cams;
  json instants = json::array();
  for (std::size_t i = 0; i < rig.ref_from_board.size(); ++i) {
    json ji;
    ji["key"] = i < extras.instants.size() ? json(extras.instants[i]) : json(nullptr);
    ji["used"] = i < rig.instant_used.size() && rig.instant_used[i];
    ji["ref_from_board"] = io_detail::pose_json(rig.ref_from_board[i]);
    json images = json::object();
    json seen_by = json::array();
    for (std::size_t c = 0; c < rig.cameras.size(); ++c) {
      const std::string p = c < extras.image_paths.size() && i < extras.image_paths[c].size() ? extras.image_paths[c][i] : "";
      images[rig.cameras[c].name] = p.empty() ? json(nullptr) : json(p);
      const std::vector<bool>& vu = rig.cameras[c].calibration.view_used;
      if (i < vu.size() && vu[i]) seen_by.push_back(rig.cameras[c].name);
    }
    ji["images"] = images;
    ji["seen_by"] = seen_by;
    instants.push_back(ji);
  }
  j["instants"] = instants;
  j["locator"] = extras.locator;
  j["bias"] = extras.bias;
  j["timings_s"] = extras.timings_s;
  if (extras.has_truth) {
    json t;
    t["truth_path"] = extras.truth_path;
    json tc = json::array();
    for (std::size_t c = 0; c < extras.truth.size() && c < rig.cameras.size(); ++c) {
      const RigCameraTruthFigures& f = extras.truth[c];
      tc.push_back({{"name", rig.cameras[c].name},
                    {"rotation_error_rad", f.rotation_error_rad},
                    {"translation_error_m", f.translation_error_m},
                    {"baseline_m", f.baseline_m},
                    {"true_baseline_m", f.true_baseline_m}});
    }
    t["cameras"] = tc;
    j["truth"] = t;
  }
  write_file_atomically(path, j.dump(2) + "\n");
}

}  // namespace circlecal
