#include <circlecal/error.hpp>
#include <circlecal/image_io.hpp>

#include <circlecal/atomic_file.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

namespace circlecal {

GrayImage read_image(const std::string& path, const ImageReadOptions& options) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error("cannot read image '" + path + "': no such file");
  if (fs::is_directory(path, ec)) throw Error("cannot read image '" + path + "': it is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot read image '" + path + "': permission denied or unreadable");
  std::vector<uchar> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.empty()) throw Error("cannot read image '" + path + "': the file is empty");
  cv::Mat decoded;
  try {
    decoded = cv::imdecode(bytes, cv::IMREAD_UNCHANGED | cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  } catch (const cv::Exception& e) {
    throw Error("cannot read image '" + path + "': the decoder failed (" + e.msg + ")");
  }
  if (decoded.empty())
    throw Error("cannot read image '" + path + "': not a decodable image (corrupt, truncated or unsupported format)");
  if (static_cast<std::int64_t>(decoded.rows) * decoded.cols > options.max_pixels)
    throw Error("cannot read image '" + path + "': " + std::to_string(decoded.cols) + "x" +
                std::to_string(decoded.rows) + " exceeds the limit of " + std::to_string(options.max_pixels) +
                " pixels");
  cv::Mat gray;
  switch (decoded.channels()) {
    case 1: gray = decoded; break;
    case 3: cv::cvtColor(decoded, gray, cv::COLOR_BGR2GRAY); break;
    case 4: cv::cvtColor(decoded, gray, cv::COLOR_BGRA2GRAY); break;
    default:
      throw Error("cannot read image '" + path + "': unsupported channel count " +
                  std::to_string(decoded.channels()));
  }
  double scale = 1.0;
  switch (gray.depth()) {
    case CV_8U: scale = 1.0; break;
    case CV_16U: scale = 1.0 / 257.0; break;
    case CV_32F:
    case CV_64F: scale = 1.0; break;
    default: throw Error("cannot read image '" + path + "': unsupported sample type");
  }
  cv::Mat f;
  gray.convertTo(f, CV_32F, scale);
  GrayImage image(f.cols, f.rows);
  for (int y = 0; y < f.rows; ++y) {
    const float* row = f.ptr<float>(y);
    std::copy(row, row + f.cols, image.pixels.begin() + static_cast<std::ptrdiff_t>(y) * f.cols);
  }
  return image;
}

void write_png(const std::string& path, const GrayImage& image, SampleDepth depth) {
  if (image.empty()) throw Error("cannot write '" + path + "': empty image");
  cv::Mat out;
  if (depth == SampleDepth::u8) {
    out.create(image.height, image.width, CV_8UC1);
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x) out.at<uchar>(y, x) = cv::saturate_cast<uchar>(image.at(x, y));
  } else {
    out.create(image.height, image.width, CV_16UC1);
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x)
        out.at<unsigned short>(y, x) = cv::saturate_cast<unsigned short>(std::round(image.at(x, y) * 257.0));
  }
  std::vector<uchar> bytes;
  if (!cv::imencode(".png", out, bytes)) throw Error("cannot write '" + path + "': PNG encoding failed");
  write_file_atomically(path, std::string(bytes.begin(), bytes.end()));
}

}  // namespace circlecal
