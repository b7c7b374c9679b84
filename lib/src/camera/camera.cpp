#include <circlecal/camera.hpp>

#include <Eigen/Geometry>
#include <cmath>

namespace circlecal {

namespace {

template <typename... Models>
std::vector<LensModelInfo> table_of(ModelList<Models...>) {
  return {LensModelInfo{Models::kModel, Models::kName, Models::kMrcalName, Models::kRosModel, Models::kNumParams,
                        std::vector<std::string>(Models::kParamNames, Models::kParamNames + Models::kNumParams),
                        Models::kFixK3Param, &Models::template project<double>}...};
}

}  // namespace

const std::vector<LensModelInfo>& lens_models() {
  static const std::vector<LensModelInfo> table = table_of(LensModels{});
  return table;
}

const LensModelInfo& lens_model_info(CameraModel model) {
  const std::vector<LensModelInfo>& table = lens_models();
  const auto i = static_cast<std::size_t>(model);
  if (i < table.size() && table[i].model == model) return table[i];
  for (const LensModelInfo& m : table)
    if (m.model == model) return m;
  return lens_models().front();
}

int LensModelInfo::param_index(std::string_view param) const {
  for (int i = 0; i < num_params; ++i)
    if (param_names[i] == param) return i;
  return -1;
}

const char* to_string(CameraModel model) { return lens_model_info(model).name; }

std::optional<CameraModel> camera_model_from_string(std::string_view name) {
  for (const LensModelInfo& m : lens_models())
    if (name == m.name) return m.model;
  return std::nullopt;
}

int num_params(CameraModel model) { return lens_model_info(model).num_params; }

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

Eigen::Vector3d angle_axis_of(const Eigen::Matrix3d& rotation) {
  const Eigen::AngleAxisd aa(rotation);
  return aa.angle() * aa.axis();
}

Eigen::Isometry3d isometry_of(const Pose& pose) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = rotation_matrix(pose.rotation_rad);
  t.translation() = pose.translation_m;
  return t;
}

Pose pose_of_isometry(const Eigen::Isometry3d& t) { return {angle_axis_of(t.rotation()), t.translation()}; }

Eigen::Vector3d transform(const Pose& cam_from_board, const Eigen::Vector3d& p_board) {
  return rotation_matrix(cam_from_board.rotation_rad) * p_board + cam_from_board.translation_m;
}

Pose compose(const Pose& a_from_b, const Pose& b_from_c) {
  const Eigen::Matrix3d Ra = rotation_matrix(a_from_b.rotation_rad);
  const Eigen::AngleAxisd aa(Ra * rotation_matrix(b_from_c.rotation_rad));
  return {aa.angle() * aa.axis(), Ra * b_from_c.translation_m + a_from_b.translation_m};
}

std::optional<Eigen::Vector2d> project(const CameraIntrinsics& camera, const Eigen::Vector3d& p_cam) {
  if (static_cast<int>(camera.params.size()) != num_params(camera.model)) return std::nullopt;
  Eigen::Vector2d uv;
  const bool ok = lens_model_info(camera.model).project(camera.params.data(), p_cam.data(), uv.data());
  if (!ok) return std::nullopt;
  return uv;
}

}  // namespace circlecal
