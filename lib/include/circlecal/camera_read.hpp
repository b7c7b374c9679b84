#pragma once
// Reading camera files back: our camera.yaml (OpenCV FileStorage, calib_io.hpp's
// write_opencv_yaml; also OpenCV's own calibration output) and mrcal .cameramodel files
// (ours or mrcal's). Every failure throws circlecal::Error naming the file and the key.

#include <circlecal/camera.hpp>

#include <string>

namespace circlecal {

// OpenCV YAML: image_width, image_height, camera_matrix (3x3), distortion_coefficients
// (1xN or Nx1) and, optionally, model (to_string(CameraModel)). Without 'model', N = 4, 5
// or 8 gives opencv4 / opencv5 / opencv8 (N = 14, the tilted model, is refused). With
// model pinhole the coefficients must be zero; with fisheye4 there are 4 of them.
// Skew (camera_matrix(0,1) != 0) is refused: no circlecal model has it.
CameraIntrinsics read_camera_yaml(const std::string& path);

// mrcal .cameramodel (a Python dict literal): 'lensmodel' (LENSMODEL_PINHOLE,
// LENSMODEL_OPENCV4/5/8; other lens models are refused), 'intrinsics', 'imagersize'. Other
// keys (extrinsics, valid_intrinsics_region, optimization_inputs, ...) are ignored.
CameraIntrinsics read_mrcal_cameramodel(const std::string& path);

// By content: a file whose first non-comment character is '{' is a .cameramodel, one
// that starts with "%YAML" (or has the OpenCV keys) is OpenCV YAML.
CameraIntrinsics read_camera_file(const std::string& path);

}  // namespace circlecal
