#include <circlecal/calib_io.hpp>
#include <circlecal/error.hpp>

#include <circlecal/atomic_file.hpp>

#include "io/cv_camera.hpp"
#include "io/writer_detail.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <cctype>
#include <cstdio>
#include <string>
#include <vector>

namespace circlecal {

namespace io_detail {

std::string format_g17(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

std::string g17_list(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + format_g17(v[i]);
  return s + "]";
}

nlohmann::json pose_json(const Pose& p) {
  return {{"rotation_rad", {p.rotation_rad.x(), p.rotation_rad.y(), p.rotation_rad.z()}},
          {"translation_m", {p.translation_m.x(), p.translation_m.y(), p.translation_m.z()}}};
}

void check_intrinsics(const std::string& path, const CalibrationResult& r) {
  const CameraIntrinsics& c = r.intrinsics;
  if (static_cast<int>(c.params.size()) != num_params(c.model)) {
    throw Error("cannot write '" + path + "': model " + to_string(c.model) + " needs " +
                std::to_string(num_params(c.model)) + " parameters, the result has " +
                std::to_string(c.params.size()));
  }
  if (c.width <= 0 || c.height <= 0) {
    throw Error("cannot write '" + path + "': invalid image size " + std::to_string(c.width) + "x" +
                std::to_string(c.height));
  }
}

nlohmann::json camera_json(const CalibrationResult& r) {
  return {{"model", to_string(r.intrinsics.model)},
          {"image_width", r.intrinsics.width},
          {"image_height", r.intrinsics.height},
          {"parameters", parameters_json(r)}};
}

nlohmann::json parameters_json(const CalibrationResult& r) {
  const std::vector<std::string> names = parameter_names(r.intrinsics.model);
  nlohmann::json params = nlohmann::json::array();
  for (std::size_t i = 0; i < r.intrinsics.params.size(); ++i) {
    nlohmann::json q;
    q["name"] = i < names.size() ? names[i] : "p" + std::to_string(i);
    q["value"] = r.intrinsics.params[i];
    if (i < r.param_stddev.size()) q["sigma"] = r.param_stddev[i];
    else q["sigma"] = nullptr;
    params.push_back(q);
  }
  return params;
}

}  // namespace io_detail

using io_detail::format_g17;

using io_detail::check_intrinsics;

std::vector<std::string> parameter_names(CameraModel model) { return lens_model_info(model).param_names; }

void write_opencv_yaml(const std::string& path, const CalibrationResult& r) {
  check_intrinsics(path, r);
  const CameraIntrinsics& c = r.intrinsics;
  std::string text;
  try {
    cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    if (!fs.isOpened()) throw Error("cannot write '" + path + "': cv::FileStorage failed to open");
    fs << "model" << std::string(to_string(c.model));
    fs << "image_width" << c.width;
    fs << "image_height" << c.height;
    fs << "camera_matrix" << io_detail::camera_matrix(c);
    fs << "distortion_coefficients" << io_detail::distortion_row(c);
    fs << "avg_reprojection_error" << r.rms_reprojection_error_px;
    // As OpenCV's samples/cpp/calibration.cpp: every array is a matrix (!!opencv-matrix), so
    // that FileNode::mat() (cv2's .mat()) reads it; a view's row in each is the same.
    fs << "nframes" << static_cast<int>(r.cam_from_board.size());
    if (!r.view_rms_px.empty())
      fs << "per_view_reprojection_errors"
         << cv::Mat(static_cast<int>(r.view_rms_px.size()), 1, CV_64F, const_cast<double*>(r.view_rms_px.data()));
    if (!r.cam_from_board.empty()) {
      cv::Mat extrinsics(static_cast<int>(r.cam_from_board.size()), 6, CV_64F);
      cv::Mat used(static_cast<int>(r.cam_from_board.size()), 1, CV_32S);
      for (int v = 0; v < extrinsics.rows; ++v) {
        const Pose& pose = r.cam_from_board[static_cast<std::size_t>(v)];
        for (int k = 0; k < 3; ++k) {
          extrinsics.at<double>(v, k) = pose.rotation_rad[k];
          extrinsics.at<double>(v, 3 + k) = pose.translation_m[k];
        }
        used.at<int>(v) = r.used(static_cast<std::size_t>(v));
      }
      fs << "extrinsic_parameters" << extrinsics;
      fs << "view_used" << used;
    }
    text = fs.releaseAndGetString();
  } catch (const cv::Exception& e) {
    throw Error("cannot write '" + path + "': OpenCV: " + e.what());
  }
  write_file_atomically(path, text);
}

void write_mrcal_cameramodel(const std::string& path, const CalibrationResult& r, const Pose& rt_cam_ref) {
  const char* lensmodel = lens_model_info(r.intrinsics.model).mrcal_name;
  if (!lensmodel) {
    std::string with_mrcal;
    for (const LensModelInfo& m : lens_models())
      if (m.mrcal_name) with_mrcal += (with_mrcal.empty() ? "" : "/") + std::string(m.name);
    throw Error("cannot write '" + path + "': the " + to_string(r.intrinsics.model) +
                " model has no exact mrcal lens model; calibrate with " + with_mrcal + " to export a .cameramodel");
  }
  check_intrinsics(path, r);
  const CameraIntrinsics& c = r.intrinsics;
  std::string text = "# generated by circlecal\n{\n";
  text += "    'lensmodel':  '" + std::string(lensmodel) + "',\n";
  text += "    # intrinsics are fx,fy,cx,cy,distortion...\n";
  text += "    'intrinsics': [ ";
  for (std::size_t i = 0; i < c.params.size(); ++i) {
    text += format_g17(c.params[i]);
    text += ", ";
  }
  text += "],\n";
  text += "    # extrinsics are rt_cam_ref: rotation (Rodrigues, rad) then translation (m), x_cam = R x_ref + t\n";
  text += "    'extrinsics': [ ";
  for (int k = 0; k < 6; ++k) text += format_g17(k < 3 ? rt_cam_ref.rotation_rad[k] : rt_cam_ref.translation_m[k - 3]) + ", ";
  text += "],\n";
  text += "    'imagersize': [ " + std::to_string(c.width) + ", " + std::to_string(c.height) + " ],\n";
  text += "}\n";
  write_file_atomically(path, text);
}

void write_report_json(const std::string& path, const CalibrationResult& r, const ReportExtras& extras) {
  using nlohmann::json;
  json j = io_detail::camera_json(r);
  const std::vector<std::string> names = parameter_names(r.intrinsics.model);
  io_detail::put_status(j, r);
  j["view_rms_px"] = r.view_rms_px;
  j["projection_sigma_rms_px"] = r.projection_sigma_rms_px;
  j["projection_sigma_max_px"] = r.projection_sigma_max_px;
  j["parameter_covariance"] = r.param_covariance;
  if (extras.has_uncertainty) {
    json u;
    u["range_m"] = extras.uncertainty_range_m > 0.0 ? json(extras.uncertainty_range_m) : json(nullptr);
    u["rms_px_observed"] = extras.uncertainty_rms_px_observed;
    u["max_px_observed"] = extras.uncertainty_max_px_observed;
    u["rms_px_image"] = extras.uncertainty_rms_px_image;
    u["observation_sigma_px"] = r.observation_sigma_px;
    j["projection_uncertainty"] = u;
  } else {
    j["projection_uncertainty"] = nullptr;
  }
  if (!r.calobject_warp_m.empty()) {
    json w;
    w["value_m"] = r.calobject_warp_m;
    w["sigma_m"] = r.calobject_warp_sigma_m;
    j["calobject_warp"] = w;
  } else {
    j["calobject_warp"] = nullptr;
  }
  json hull = json::array();
  for (const Eigen::Vector2d& q : extras.observed_region_px) hull.push_back({q.x(), q.y()});
  j["observed_region_px"] = hull;
  json outliers = json::array();
  for (const PointIndex& o : r.outliers) outliers.push_back({{"view", o.view}, {"point", o.point}});
  j["outliers"] = outliers;
  json views = json::array();
  for (std::size_t v = 0; v < r.cam_from_board.size(); ++v) {
    const Pose& pose = r.cam_from_board[v];
    json jv;
    jv["used"] = v < r.view_used.size() ? json(static_cast<bool>(r.view_used[v])) : json(nullptr);
    jv.update(io_detail::pose_json(pose));
    // Per point: the residual (predicted - observed) and the bias model's estimate of the
    // bias (predicted measured centre - projected centre), px, [x, y].
    auto points = [](const std::vector<std::vector<Eigen::Vector2d>>& all, std::size_t view) {
      json a = json::array();
      if (view < all.size())
        for (const Eigen::Vector2d& p : all[view]) a.push_back({p.x(), p.y()});
      return a;
    };
    jv["residuals_px"] = points(r.residuals_px, v);
    jv["bias_px"] = points(r.bias_px, v);
    views.push_back(jv);
  }
  j["cam_from_board"] = views;
  j["locator"] = extras.locator;
  j["timings_s"] = extras.timings_s;
  j["versions"] = extras.versions;
  j["image_paths"] = extras.image_paths;
  j["bias"] = extras.bias;
  json rejected = json::array();
  for (const RejectedImage& x : extras.rejected_images) rejected.push_back({{"path", x.path}, {"reason", x.reason}});
  j["rejected_images"] = rejected;
  if (extras.has_truth) {
    const TruthFigures& t = extras.truth;
    json jt;
    jt["truth_path"] = t.truth_path;
    json errors = json::object();
    for (std::size_t i = 0; i < t.param_error.size(); ++i)
      errors[i < names.size() ? names[i] : "p" + std::to_string(i)] = t.param_error[i];
    jt["param_error"] = t.param_error.empty() ? json(nullptr) : errors;
    jt["projection_rms_px"] = t.projection_rms_px;
    jt["projection_max_px"] = t.projection_max_px;
    jt["projection_samples"] = t.projection_samples;
    jt["centre_rms_vs_region_px"] = t.centre_rms_vs_region_px;
    jt["centre_rms_vs_projected_px"] = t.centre_rms_vs_projected_px;
    jt["centre_points"] = t.centre_points;
    j["truth"] = jt;
  }
  write_file_atomically(path, j.dump(2) + "\n");
}

void write_ros_camera_info(const std::string& path, const CalibrationResult& r, const std::string& camera_name) {
  check_intrinsics(path, r);
  const CameraIntrinsics& c = r.intrinsics;
  const std::vector<double>& p = c.params;
  const std::string model = lens_model_info(c.model).ros_model;
  std::vector<double> dist(p.begin() + 4, p.end());
  if (model == "plumb_bob") dist.resize(5, 0.0);  // k1 k2 p1 p2 k3: missing ones 0, the same lens
  auto matrix = [&](const char* name, int rows, int cols, const std::vector<double>& v) {
    return std::string(name) + ":\n  rows: " + std::to_string(rows) + "\n  cols: " + std::to_string(cols) +
           "\n  data: " + io_detail::g17_list(v) + "\n";
  };
  std::string name = camera_name;  // a plain YAML scalar: keep it to safe characters
  for (char& ch : name)
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' || ch == '.')) ch = '_';
  if (name.empty()) name = "camera";
  std::string text = "image_width: " + std::to_string(c.width) + "\n";
  text += "image_height: " + std::to_string(c.height) + "\n";
  text += "camera_name: " + name + "\n";
  text += matrix("camera_matrix", 3, 3, {p[0], 0.0, p[2], 0.0, p[1], p[3], 0.0, 0.0, 1.0});
  text += std::string("distortion_model: ") + model + "\n";
  text += matrix("distortion_coefficients", 1, static_cast<int>(dist.size()), dist);
  text += matrix("rectification_matrix", 3, 3, {1, 0, 0, 0, 1, 0, 0, 0, 1});
  text += matrix("projection_matrix", 3, 4, {p[0], 0.0, p[2], 0.0, 0.0, p[1], p[3], 0.0, 0.0, 0.0, 1.0, 0.0});
  write_file_atomically(path, text);
}

}  // namespace circlecal
