#pragma once
// Writers for a calibration result: OpenCV FileStorage YAML, mrcal .cameramodel and a JSON
// report. Every writer is atomic (temporary file beside the target, then rename), so a failed
// write leaves an existing file untouched. Every failure throws circlecal::Error naming the file.
// Parameter orders follow docs/conventions.md (ours = OpenCV distCoeffs = mrcal LENSMODEL_OPENCVn).

#include <circlecal/calibrate.hpp>

#include <map>
#include <string>
#include <vector>

namespace circlecal {

// Errors against the renderer's truth (truth.hpp), for the report.
struct TruthFigures {
  std::string truth_path;
  // estimated - true, per parameter (parameter_names order); empty when the models differ.
  std::vector<double> param_error;
  // projection_difference(estimated, true camera) over the observed region
  // (projection_diff.hpp): RMS, max and number of samples, px.
  double projection_rms_px = 0.0, projection_max_px = 0.0;
  int projection_samples = 0;
  // Located centres against the truth's region_centroid_px (the locator's own error) and
  // projected_center_px (what the calibration assumes without a bias model), RMS of the
  // point distance, px, over `centre_points` in-frame dots of the used views.
  double centre_rms_vs_region_px = 0.0, centre_rms_vs_projected_px = 0.0;
  int centre_points = 0;
};

struct RejectedImage {
  std::string path;
  std::string reason;
};

// Run context stored in the JSON report beside the result.
struct ReportExtras {
  std::string locator;                          // name of the dot locator used
  std::string bias;                             // the bias setting: "none" or "model"
  std::map<std::string, double> timings_s;      // stage name -> seconds
  std::map<std::string, std::string> versions;  // component name -> version string
  std::vector<std::string> image_paths;         // per input view, in view order
  std::vector<RejectedImage> rejected_images;   // listed images not used, with the reason
  bool has_truth = false;                       // `truth` is filled in
  TruthFigures truth;
  // report.json's projection_uncertainty (projection_diff.hpp, summarise_uncertainty):
  // {range_m (null: infinity), rms_px_observed, max_px_observed, rms_px_image}; null when
  // not computed (no covariance).
  bool has_uncertainty = false;
  double uncertainty_range_m = 0.0;
  double uncertainty_rms_px_observed = 0.0, uncertainty_max_px_observed = 0.0, uncertainty_rms_px_image = 0.0;
  // report.json's observed_region_px: the convex hull of the observed dots, [[x, y], ...]
  // (what `calib_circles diff --region report.json` compares over).
  std::vector<Eigen::Vector2d> observed_region_px;
};

// OpenCV FileStorage YAML (readable by cv::FileStorage), laid out as OpenCV's
// samples/cpp/calibration.cpp writes it, every array an !!opencv-matrix of doubles that
// FileNode::mat() reads: model (to_string(CameraModel), e.g. "opencv5", "fisheye4"),
// image_width, image_height, camera_matrix (3x3), distortion_coefficients (1xN, OpenCV
// order; fisheye4: the 4 cv::fisheye coefficients; pinhole: 1x5 zeros, i.e. no
// distortion), avg_reprojection_error, nframes (the number of views), and per view, in
// view order: per_view_reprojection_errors (nframes x 1, px), extrinsic_parameters
// (nframes x 6: cam_from_board rotation_rad then translation_m, zeros for an unusable view)
// and view_used (nframes x 1, int 0/1). Doubles are written at full (round-trip) precision.
void write_opencv_yaml(const std::string& path, const CalibrationResult& r);

// mrcal .cameramodel text file ('lensmodel', 'intrinsics', 'extrinsics' = rt_cam_ref,
// 'imagersize'), numbers printed with %.17g (round-trip precision). rt_cam_ref is the
// camera's pose in the reference frame (x_cam = R x_ref + t): the identity for a lone
// camera, cam_from_ref for a rig's camera (rig.hpp).
// pinhole -> LENSMODEL_PINHOLE, opencv4/5/8 -> LENSMODEL_OPENCV4/5/8.
// fisheye4 has no exact mrcal equivalent: throws circlecal::Error (nothing is written).
void write_mrcal_cameramodel(const std::string& path, const CalibrationResult& r, const Pose& rt_cam_ref = Pose{});

// JSON report: model, image size, named parameters (fx fy cx cy k1 ...) with their sigmas,
// RMS and per-view RMS, outliers, status/converged/message, iterations, solver summary,
// per-view poses, usage, per-point residuals_px and bias_px ([x, y] each), plus `extras` ("truth" only when extras.has_truth). Doubles at full round-trip precision
// (non-finite values become null).
void write_report_json(const std::string& path, const CalibrationResult& r, const ReportExtras& extras);

// ROS camera_info YAML, as camera_calibration_parsers writes it: image_width,
// image_height, camera_name, camera_matrix {rows 3, cols 3, data}, distortion_model,
// distortion_coefficients {rows 1, cols N, data}, rectification_matrix (identity) and
// projection_matrix (K with a zero 4th column: a monocular camera). Models: pinhole ->
// plumb_bob with 5 zeros; opencv4 -> plumb_bob with k3 = 0 appended (the same lens);
// opencv5 -> plumb_bob; opencv8 -> rational_polynomial (8); fisheye4 -> equidistant (k1..k4,
// as image_geometry reads it). Doubles at full (round-trip) precision. Atomic; throws
// circlecal::Error naming the file.
void write_ros_camera_info(const std::string& path, const CalibrationResult& r,
                           const std::string& camera_name = "camera");

// Parameter names in camera_models.hpp order, e.g. {"fx","fy","cx","cy","k1","k2","p1","p2","k3"}.
std::vector<std::string> parameter_names(CameraModel model);

}  // namespace circlecal
