// Undistortion files (undistort.hpp): images remapped with their channels and depth kept,
// the maps as float TIFF, the undistorted camera as camera.yaml-style YAML.
#include <circlecal/undistort.hpp>

#include <circlecal/atomic_file.hpp>
#include <circlecal/error.hpp>
#include <circlecal/image_io.hpp>

#include <opencv2/core.hpp>
#include "io/codecs.hpp"

#include <opencv2/imgcodecs.hpp>  // constants; the codecs themselves: io/codecs.hpp
#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <fstream>

namespace circlecal {
namespace {

namespace fs = std::filesystem;

// The file's bytes, with read_image's checks and messages (image_io.hpp).
std::string read_image_bytes(const std::string& path) {
  const ImageReadOptions limits;
  const std::string what = "cannot read image '" + path + "': ";
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(what + "no such file");
  if (fs::is_directory(path, ec)) throw Error(what + "it is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(what + "permission denied or unreadable");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  if (size < 0 || !in) throw Error(what + "cannot determine the file's size");
  if (size > limits.max_file_bytes)
    throw Error(what + "the file has " + std::to_string(size) + " bytes, which exceeds the limit of " +
                std::to_string(limits.max_file_bytes) + " bytes (ImageReadOptions::max_file_bytes)");
  std::string bytes(static_cast<std::size_t>(size), '\0');
  if (size > 0 && !in.read(bytes.data(), size)) throw Error(what + "read error");
  return bytes;
}

cv::Mat map_mat(const std::vector<float>& map, const UndistortMaps& m) {
  return cv::Mat(m.height, m.width, CV_32FC1, const_cast<float*>(map.data()));
}

void check_maps(const UndistortMaps& m, const std::string& path) {
  const std::size_t n = static_cast<std::size_t>(std::max(0, m.width)) * static_cast<std::size_t>(std::max(0, m.height));
  if (n == 0 || m.map_x.size() != n || m.map_y.size() != n)
    throw Error("cannot write '" + path + "': the undistortion maps are empty or inconsistent");
}

std::string encode(const std::string& path, const cv::Mat& image, std::string ext = "") {
  if (ext.empty()) ext = fs::path(path).extension().string();
  if (ext.empty()) throw Error("cannot write '" + path + "': no file extension to choose the format by");
  std::vector<uchar> bytes;
  bool ok = false;
  try {
    ok = io_detail::imencode(ext, image, &bytes);
  } catch (const cv::Exception& e) {
    throw Error("cannot write '" + path + "': OpenCV cannot encode this image as " + ext + ": " + e.msg);
  }
  if (!ok) throw Error("cannot write '" + path + "': OpenCV cannot encode this image as " + ext);
  return std::string(bytes.begin(), bytes.end());
}

}  // namespace

void undistort_image_file(const std::string& input, const std::string& output, const UndistortMaps& maps,
                          const std::string& format_extension) {
  check_maps(maps, output);
  const std::string bytes = read_image_bytes(input);
  // decode_image's checks first (header, pixel limit, OpenEXR switch, non-finite values):
  // the same errors as every other command.
  const GrayImage grey = decode_image(bytes, input);
  if (grey.width != maps.width || grey.height != maps.height)
    throw Error("image '" + input + "' is " + std::to_string(grey.width) + "x" + std::to_string(grey.height) +
                ", the camera's images are " + std::to_string(maps.width) + "x" + std::to_string(maps.height));
  cv::Mat source;
  try {
    const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
    source = io_detail::imdecode(buffer, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw Error("cannot read image '" + input + "': the decoder failed (" + e.msg + ")");
  }
  if (source.empty() || source.cols != maps.width || source.rows != maps.height)
    throw Error("cannot read image '" + input + "': not decodable with its channels kept");
  cv::Mat out;
  cv::remap(source, out, map_mat(maps.map_x, maps), map_mat(maps.map_y, maps), cv::INTER_LINEAR,
            cv::BORDER_CONSTANT, cv::Scalar::all(0));
  write_file_atomically(output, encode(output, out, format_extension));
}

void write_undistort_maps(const std::string& map_x_path, const std::string& map_y_path, const UndistortMaps& maps) {
  check_maps(maps, map_x_path);
  const std::string x = encode(map_x_path, map_mat(maps.map_x, maps), ".tiff");
  const std::string y = encode(map_y_path, map_mat(maps.map_y, maps), ".tiff");
  write_file_atomically(map_x_path, x);
  write_file_atomically(map_y_path, y);
}

void write_undistorted_camera(const std::string& path, const UndistortMaps& maps, double alpha) {
  const CameraIntrinsics& c = maps.undistorted;
  if (c.model != CameraModel::pinhole || c.params.size() != 4)
    throw Error("cannot write '" + path + "': the undistorted camera is not a pinhole camera");
  std::string text;
  try {
    cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    fs << "model" << std::string(to_string(c.model));
    fs << "image_width" << c.width;
    fs << "image_height" << c.height;
    const cv::Mat k = (cv::Mat_<double>(3, 3) << c.params[0], 0.0, c.params[2], 0.0, c.params[1], c.params[3], 0.0, 0.0, 1.0);
    fs << "camera_matrix" << k;
    fs << "distortion_coefficients" << cv::Mat::zeros(1, 5, CV_64F);
    fs << "alpha" << alpha;
    fs << "undistorted_from_model" << std::string(to_string(maps.camera.model));
    text = fs.releaseAndGetString();
  } catch (const cv::Exception& e) {
    throw Error("cannot write '" + path + "': OpenCV: " + e.what());
  }
  write_file_atomically(path, text);
}

}  // namespace circlecal
