#pragma once
// Writers for a rig's calibration (rig.hpp): the stereo pair file that OpenCV's stereo
// tools read, and the rig's JSON report. Every camera's own files (camera-NAME.yaml,
// camera-NAME.cameramodel with its rt_cam_ref, ...) are the single-camera writers of
// calib_io.hpp. Atomic; every failure throws circlecal::Error naming the file.
// Frames and directions: docs/conventions.md ("Rigs") and docs/rigs.md.

#include <circlecal/calib_io.hpp>
#include <circlecal/rig.hpp>

#include <map>
#include <string>
#include <vector>

namespace circlecal {

// The relative pose of camera `second` seen from camera `first`: x_second = R x_first + T
// (OpenCV's stereoCalibrate R, T), from their cam_from_ref.
Pose second_from_first(const RigResult& rig, std::size_t first = 0, std::size_t second = 1);

// stereo.yaml, cv::FileStorage YAML with the keys of OpenCV's samples/cpp/stereo_calib.cpp
// (its intrinsics.yml and extrinsics.yml in one file), every matrix an !!opencv-matrix of
// doubles:
//   model1, model2, camera_name1, camera_name2 (strings), image_width1, image_height1,
//   image_width2, image_height2 (ints),
//   M1, M2 (3x3 camera matrices), D1, D2 (1xN distortion in OpenCV's order; fisheye4: the
//   4 cv::fisheye coefficients; pinhole: 1x5 zeros),
//   R (3x3), T (3x1, metres): x2 = R x1 + T, a point in camera 1's frame mapped into
//   camera 2's (camera 1 = `first`, camera 2 = `second`),
//   E = [T]x R, F = M2^-T E M1^-1 (for undistorted pixels),
//   R1, R2, P1, P2, Q: cv::stereoRectify (cv::fisheye::stereoRectify when both are fisheye4)
//   with CALIB_ZERO_DISPARITY, alpha -1 (OpenCV's default scaling; fisheye: balance 0) at
//   camera 1's image size; left out when one camera is fisheye4 and the other is not,
//   rms_reprojection_error_px (the rig's).
void write_stereo_yaml(const std::string& path, const RigResult& rig, std::size_t first = 0, std::size_t second = 1);

// Kalibr's camchain.yaml for the rig (Kalibr's own calibration output, read by its tools
// and by e.g. OpenVINS and VINS-Fusion): per camera camN (rig order) camera_model pinhole,
// intrinsics [fu, fv, pu, pv], distortion_model and distortion_coeffs, resolution [w, h],
// rostopic /NAME/image_raw; from cam1 on, T_cn_cnm1 (4x4: x_camN = T x_camN-1, metres) and
// cam_overlaps [N-1]. Kalibr's lenses are radtan (k1 k2 p1 p2) and equidistant (= fisheye4),
// so the file exists only for pinhole (radtan zeros), opencv4, opencv5 with k3 exactly 0
// (fix_k3) and fisheye4 cameras: kalibr_camchain_supported() says which, and why not.
bool kalibr_camchain_supported(const RigResult& rig, std::string* why);
void write_kalibr_camchain(const std::string& path, const RigResult& rig);

// Run context of the rig's report.json.
struct RigCameraTruthFigures {
  double rotation_error_rad = 0.0;    // angle of R_est R_true^T of cam_from_ref
  double translation_error_m = 0.0;   // |t_est - t_true| of cam_from_ref
  double baseline_m = 0.0, true_baseline_m = 0.0;  // |camera centre - camera 0's centre|
};

struct RigReportExtras {
  std::string locator, bias;
  std::map<std::string, double> timings_s;
  std::vector<std::string> instants;                  // per instant: its key (config.hpp RigImages)
  std::vector<std::vector<std::string>> image_paths;  // [camera][instant]: "" where it has no image
  std::vector<std::vector<std::string>> files;        // per camera: the output files written for it
  bool has_truth = false;
  std::string truth_path;
  std::vector<RigCameraTruthFigures> truth;           // per camera, when has_truth
};

// The rig's report.json: status, converged, message, iterations, solver_summary,
// rms_reprojection_error_px, observation_sigma_px, reference (camera 0's name),
// cameras [{name, model, image_width, image_height, parameters [{name, value, sigma}],
// rms_reprojection_error_px, cam_from_ref {rotation_rad, translation_m, sigma (6: rotation
// then translation)}, baseline_m, views_used, files}], instants [{key, used,
// ref_from_board {rotation_rad, translation_m}, images {NAME: path or null}, seen_by [names]}],
// locator, bias, timings_s, and truth {truth_path, cameras [{name, rotation_error_rad,
// translation_error_m, baseline_m, true_baseline_m}]} when extras.has_truth. Doubles at
// round-trip precision; non-finite ones null.
void write_rig_report_json(const std::string& path, const RigResult& rig, const RigReportExtras& extras);

// The distance of a camera's centre from the reference frame's origin (camera 0's centre),
// metres: |translation| of its cam_from_ref.
double rig_baseline_m(const Pose& cam_from_ref);

}  // namespace circlecal
