#pragma once
// A camera as plain data, and the lens models' table at run time (camera_models.hpp).

#include <circlecal/camera_models.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace circlecal {

// One lens model's row of the table (camera_models.hpp's struct, at run time).
struct LensModelInfo {
  CameraModel model = CameraModel::pinhole;
  const char* name = "";                  // config, CLI, truth.json: "opencv5"
  const char* mrcal_name = nullptr;       // "LENSMODEL_OPENCV5"; nullptr: mrcal has none
  const char* ros_model = "";             // camera_info distortion_model
  int num_params = 0;
  std::vector<std::string> param_names;   // fx fy cx cy, then the distortion's, in order
  int fix_k3_param = -1;                  // what CalibrationOptions::fix_k3 holds; -1: none
  bool (*project)(const double* params, const double* p_cam, double* uv) = nullptr;
  int param_index(std::string_view param) const;  // -1 when the model has no such parameter
};

const std::vector<LensModelInfo>& lens_models();  // every model, in CameraModel's order
const LensModelInfo& lens_model_info(CameraModel model);

const char* to_string(CameraModel model);
std::optional<CameraModel> camera_model_from_string(std::string_view name);
int num_params(CameraModel model);  // intrinsics + distortion, see camera_models.hpp

struct CameraIntrinsics {
  CameraModel model = CameraModel::pinhole;
  int width = 0;   // image size in pixels
  int height = 0;
  std::vector<double> params;  // fx fy cx cy, then distortion (camera_models.hpp order)
  bool IsValid(std::string* error) const;
};

// A rigid transform x_cam = R(rotation) * x_board + translation, named by its frames.
struct Pose {
  Eigen::Vector3d rotation_rad{0.0, 0.0, 0.0};  // angle-axis (Rodrigues) vector
  Eigen::Vector3d translation_m{0.0, 0.0, 0.0};
};

Eigen::Matrix3d rotation_matrix(const Eigen::Vector3d& angle_axis_rad);
// The angle-axis vector (rad) of a rotation matrix (Eigen::AngleAxisd's angle * axis).
Eigen::Vector3d angle_axis_of(const Eigen::Matrix3d& rotation);
// A pose as an Eigen isometry, and back (its rotation() through angle_axis_of).
Eigen::Isometry3d isometry_of(const Pose& pose);
Pose pose_of_isometry(const Eigen::Isometry3d& t);
Eigen::Vector3d transform(const Pose& cam_from_board, const Eigen::Vector3d& p_board);
// a_from_c = a_from_b * b_from_c: transform(result, x) = transform(a_from_b, transform(b_from_c, x)).
Pose compose(const Pose& a_from_b, const Pose& b_from_c);

// Projects a camera-frame point; nullopt behind the camera.
std::optional<Eigen::Vector2d> project(const CameraIntrinsics& camera, const Eigen::Vector3d& p_cam);

}  // namespace circlecal
