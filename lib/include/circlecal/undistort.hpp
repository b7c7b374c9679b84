#pragma once
// Undistortion: the remap tables from a calibrated camera (any CameraModel) to an ideal
// pinhole camera of the same image size, and the files that use them.
//
// Output pixel (u, v) (pixel centres at integers, docs/conventions.md) is the ray
// ((u - cx')/fx', (v - cy')/fy', 1) of the pinhole camera K'; its map entry is the source
// pixel project(camera, ray) (camera.hpp), so every lens model is handled by the same code
// as the calibration. K' follows cv::getOptimalNewCameraMatrix: from the source image's
// border pixels unprojected (projection_diff.hpp), the inner rectangle (the largest one
// between the unprojected left/right columns and top/bottom rows: only valid pixels) and
// the outer one (their bounding box: every source pixel kept) are each mapped onto the
// output pixels 0 .. W-1 and 0 .. H-1, and K' = (1 - alpha) K'(inner) + alpha K'(outer).

#include <circlecal/camera.hpp>

#include <string>
#include <vector>

namespace circlecal {

struct UndistortOptions {
  // 0: every output pixel shows the scene (the border is cropped); 1: every source pixel
  // is kept (black corners). As cv::getOptimalNewCameraMatrix's alpha. [0, 1].
  double alpha = 0.0;
  bool IsValid(std::string* error) const;
};

// Map value for an output pixel whose ray the lens does not image (beyond the fold of the
// distortion polynomial, where project() is no longer one-to-one): far outside any image,
// so that cv::remap gives the border value there.
constexpr float kNoSourcePixel = -1.0e6f;

struct UndistortMaps {
  CameraIntrinsics camera;     // the source lens
  CameraIntrinsics undistorted;  // pinhole: fx' fy' cx' cy', same size as `camera`
  int width = 0, height = 0;
  // Per output pixel, row-major (width * height): the source pixel's x and y, as
  // cv::remap's map1/map2 (CV_32FC1).
  std::vector<float> map_x, map_y;
  int border_samples = 0;         // source border pixels unprojected for K'
  int failed_border_samples = 0;  // of them, those the model could not unproject (ignored)
};

enum class UndistortStatus {
  ok,
  invalid_input,  // options or camera not IsValid
  not_invertible,  // no source border pixel could be unprojected
};

struct UndistortResult {
  UndistortStatus status = UndistortStatus::invalid_input;
  std::string message;
  UndistortMaps maps;  // complete when ok
  bool ok() const { return status == UndistortStatus::ok; }
};

UndistortResult undistort_maps(const CameraIntrinsics& camera, const UndistortOptions& options);

// Reads `input` (what read_image accepts, image_io.hpp, with its channels and depth kept),
// which must have the maps' size, remaps it (cv::remap, bilinear; pixels without a source
// are 0) and writes it to `output`, atomically, encoded by OpenCV in the format of
// `format_extension` (e.g. ".png"; empty: output's own extension), with the input's
// channels and depth where the format holds them. Throws circlecal::Error naming the file.
void undistort_image_file(const std::string& input, const std::string& output, const UndistortMaps& maps,
                          const std::string& format_extension = "");

// The maps as 32-bit float single-channel TIFF files (cv::imread(path, IMREAD_UNCHANGED)
// gives cv::remap's map1 / map2 directly), atomically. Throws circlecal::Error.
void write_undistort_maps(const std::string& map_x_path, const std::string& map_y_path, const UndistortMaps& maps);

// The undistorted pinhole camera as OpenCV FileStorage YAML in camera.yaml's form
// (model pinhole, image_width, image_height, camera_matrix, distortion_coefficients = 5
// zeros, alpha), readable by read_camera_file. Atomic; throws circlecal::Error.
void write_undistorted_camera(const std::string& path, const UndistortMaps& maps, double alpha);

}  // namespace circlecal
