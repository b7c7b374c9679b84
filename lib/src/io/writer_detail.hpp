#pragma once
// Pieces shared by the single-camera and the rig writers. Private to the library.

#include <circlecal/calibrate.hpp>

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace circlecal::io_detail {

// %.17g: a double's round-trip text.
std::string format_g17(double v);

// "[a, b, ...]", each value format_g17's text.
std::string g17_list(const std::vector<double>& v);

// {rotation_rad: [x, y, z], translation_m: [x, y, z]}.
nlohmann::json pose_json(const Pose& pose);

// [{name, value, sigma}] per parameter (parameter_names order); sigma null when not computed.
nlohmann::json parameters_json(const CalibrationResult& r);

// A result's status, converged, message, iterations, solver_summary and
// rms_reprojection_error_px into `j` (CalibrationResult, RigResult).
template <typename Result>
void put_status(nlohmann::json& j, const Result& r) {
  j["status"] = to_string(r.status);
  j["converged"] = r.converged;
  j["message"] = r.message;
  j["iterations"] = r.iterations;
  j["solver_summary"] = r.solver_summary;
  j["rms_reprojection_error_px"] = r.rms_reprojection_error_px;
}

// {model, image_width, image_height, parameters}: a report's camera.
nlohmann::json camera_json(const CalibrationResult& r);

// Throws circlecal::Error "cannot write 'PATH': ..." when the intrinsics do not fit their
// model or the image size is not positive.
void check_intrinsics(const std::string& path, const CalibrationResult& r);

}  // namespace circlecal::io_detail
