#include <circlecal/camera.hpp>

#include <Eigen/Geometry>
#include <cmath>

namespace circlecal {

const char* to_string(CameraModel model) {
  switch (model) {
    case CameraModel::pinhole: return "pinhole";
    case CameraModel::opencv4: return "opencv4";
    case CameraModel::opencv5: return "opencv5";
    case CameraModel::opencv8: return "opencv8";
    case CameraModel::fisheye4: return "fisheye4";
  }
  return "?";
}

std::optional<CameraModel> camera_model_from_string(std::string_view name) {
  for (CameraModel m : {CameraModel::pinhole, CameraModel::opencv4, CameraModel::opencv5, CameraModel::opencv8,
                        CameraModel::fisheye4}) {
    if (name == to_string(m)) return m;
  }
  return std::nullopt;
}

int num_params(CameraModel model) {
  switch (model) {
    case CameraModel::pinhole: return PinholeModel::kNumParams;
    case CameraModel::opencv4: return OpenCV4Model::kNumParams;
    case CameraModel::opencv5: return OpenCV5Model::kNumParams;
    case CameraModel::opencv8: return OpenCV8Model::kNumParams;
    case CameraModel::fisheye4: return Fisheye4Model::kNumParams;
  }
  return 0;
}

bool CameraIntrinsics::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (width <= 0 || height <= 0) return fail("image size must be positive");
  if (static_cast<int>(params.size()) != num_params(model))
    return fail(std::string("model ") + to_string(model) + " takes " + std::to_string(num_params(model)) +
                " parameters, got " + std::to_string(params.size()));
  for (double p : params)
    if (!std::isfinite(p)) return fail("camera parameters must be finite");
  if (!(params[0] > 0.0) || !(params[1] > 0.0)) return fail("fx and fy must be positive");
  return true;
}

Eigen::Matrix3d rotation_matrix(const Eigen::Vector3d& angle_axis_rad) {
  const double angle = angle_axis_rad.norm();
  if (angle < 1e-300) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, angle_axis_rad / angle).toRotationMatrix();
}

Eigen::Vector3d transform(const Pose& cam_from_board, const Eigen::Vector3d& p_board) {
  return rotation_matrix(cam_from_board.rotation_rad) * p_board + cam_from_board.translation_m;
}

Pose compose(const Pose& a_from_b, const Pose& b_from_c) {
  const Eigen::Matrix3d Ra = rotation_matrix(a_from_b.rotation_rad);
  const Eigen::AngleAxisd aa(Ra * rotation_matrix(b_from_c.rotation_rad));
  return {aa.angle() * aa.axis(), Ra * b_from_c.translation_m + a_from_b.translation_m};
}

std::optional<Eigen::Vector2d> project(const CameraIntrinsics& camera, const Eigen::Vector3d& p_cam) {
  Eigen::Vector2d uv;
  bool ok = false;
  const double* k = camera.params.data();
  if (static_cast<int>(camera.params.size()) != num_params(camera.model)) return std::nullopt;
  switch (camera.model) {
    case CameraModel::pinhole: ok = PinholeModel::project(k, p_cam.data(), uv.data()); break;
    case CameraModel::opencv4: ok = OpenCV4Model::project(k, p_cam.data(), uv.data()); break;
    case CameraModel::opencv5: ok = OpenCV5Model::project(k, p_cam.data(), uv.data()); break;
    case CameraModel::opencv8: ok = OpenCV8Model::project(k, p_cam.data(), uv.data()); break;
    case CameraModel::fisheye4: ok = Fisheye4Model::project(k, p_cam.data(), uv.data()); break;
  }
  if (!ok) return std::nullopt;
  return uv;
}

}  // namespace circlecal
