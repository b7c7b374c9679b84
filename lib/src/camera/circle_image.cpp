// predicted_circle_centre() for a CameraIntrinsics: the run-time dispatch onto the template.
#include <circlecal/circle_image.hpp>

#include "calib/circle_image.hpp"
#include "calib/reprojection_cost.hpp"

namespace circlecal {

std::optional<Eigen::Vector2d> predicted_circle_centre(const CameraIntrinsics& camera, const Pose& cam_from_board,
                                                       const Eigen::Vector2d& centre_board_m, double radius_m,
                                                       int samples) {
  if (static_cast<int>(camera.params.size()) != num_params(camera.model) || samples < 4 || !(radius_m > 0.0))
    return std::nullopt;
  const double pose[6] = {cam_from_board.rotation_rad.x(),    cam_from_board.rotation_rad.y(),
                          cam_from_board.rotation_rad.z(),    cam_from_board.translation_m.x(),
                          cam_from_board.translation_m.y(), cam_from_board.translation_m.z()};
  Eigen::Vector2d uv;
  const bool ok = with_model(camera.model, [&](auto m) {
    return calib::predicted_circle_centre<decltype(m)>(camera.params.data(), pose, centre_board_m.x(), centre_board_m.y(),
                                                radius_m, samples, uv.data());
  });
  if (!ok || !uv.allFinite()) return std::nullopt;
  return uv;
}

}  // namespace circlecal
