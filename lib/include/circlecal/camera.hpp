#pragma once
// A camera as plain data, and the one place that dispatches on the lens model at run time.

#include <circlecal/camera_models.hpp>

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace circlecal {

enum class CameraModel { pinhole, opencv4, opencv5, opencv8, fisheye4 };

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
Eigen::Vector3d transform(const Pose& cam_from_board, const Eigen::Vector3d& p_board);
// a_from_c = a_from_b * b_from_c: transform(result, x) = transform(a_from_b, transform(b_from_c, x)).
Pose compose(const Pose& a_from_b, const Pose& b_from_c);

// Projects a camera-frame point; nullopt behind the camera.
std::optional<Eigen::Vector2d> project(const CameraIntrinsics& camera, const Eigen::Vector3d& p_cam);

}  // namespace circlecal
