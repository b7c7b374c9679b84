#pragma once
// Reading a calibrated camera back from a file: the camera.yaml and camera_info.yaml that
// `calibrate` writes (calib_io.hpp), OpenCV FileStorage YAML in general, ROS
// camera_info YAML, and mrcal .cameramodel files.

#include <circlecal/camera.hpp>

#include <string>

namespace circlecal {

// By the file's contents (a .cameramodel extension: mrcal):
//  - OpenCV FileStorage YAML (camera.yaml): image_width, image_height, camera_matrix
//    (3x3, an !!opencv-matrix or a list of 9), distortion_coefficients (4, 5, 8; 0 or all
//    zero: pinhole) and, optionally, `model` (to_string(CameraModel)), which is needed
//    for fisheye4 and otherwise checked against the coefficient count;
//  - ROS camera_info (a `distortion_model` key): plumb_bob (4 or 5 coefficients: opencv4
//    or opencv5; all zero: pinhole), rational_polynomial (8: opencv8), equidistant (4:
//    fisheye4); rectification_matrix and projection_matrix are not used;
//  - mrcal .cameramodel: LENSMODEL_PINHOLE, LENSMODEL_OPENCV4/5/8 (other mrcal models
//    are refused as unsupported).
// Throws circlecal::Error naming the file, for YAML with line and column and the key:
//   "P:LINE:COL: KEY: what was expected, got what".
CameraIntrinsics read_camera_file(const std::string& path);

// The same on text already in memory, `path_for_messages` naming it (YAML forms only).
CameraIntrinsics parse_camera_yaml(const std::string& text, const std::string& path_for_messages);

}  // namespace circlecal
