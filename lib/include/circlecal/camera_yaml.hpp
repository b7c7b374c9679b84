#pragma once
// Reading the OpenCV FileStorage camera file that write_opencv_yaml() writes (calib_io.hpp):
// model, image_width, image_height, camera_matrix, distortion_coefficients and, when
// present, avg_reprojection_error. Files written by OpenCV's own tools (no `model` key) are
// read too: the model follows from the number of coefficients (0: pinhole, 4: opencv4,
// 5: opencv5, 8: opencv8). Errors throw circlecal::Error naming the file and the key.

#include <circlecal/camera.hpp>

#include <limits>
#include <string>

namespace circlecal {

struct CameraFile {
  CameraIntrinsics camera;  // params in camera_models.hpp order
  double rms_px = std::numeric_limits<double>::quiet_NaN();  // avg_reprojection_error; NaN if absent
};

CameraFile read_camera_yaml(const std::string& path);

}  // namespace circlecal
