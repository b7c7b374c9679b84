#pragma once
// OpenCV's image codecs (libopencv_imgcodecs), loaded on their first use rather than linked.
// On Debian, imgcodecs pulls in GDAL and with it ~120 more shared libraries, whose loading
// and symbol binding (BIND_NOW) was ~60 ms and 360M instructions of every process's
// start-up: more than detecting a 1.3 MP image. Reading an intact greyscale PNG or a JPEG
// (io/png_decode.cpp, io/jpeg_check.cpp) needs no OpenCV codec, so `calib_circles detect`
// on such files never loads it. Private to the library.
#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace circlecal::io_detail {

// The functions' names in libopencv_imgcodecs (the Itanium C++ ABI's, as GCC and Clang
// mangle cv::imdecode(InputArray, int) and cv::imencode(const String&, InputArray,
// std::vector<uchar>&, const std::vector<int>&)).
inline constexpr const char* kImdecodeSymbol = "_ZN2cv8imdecodeERKNS_11_InputArrayEi";
inline constexpr const char* kImencodeSymbol =
    "_ZN2cv8imencodeERKNSt7__cxx1112basic_stringIcSt11char_traitsIcESaIcEEERKNS_11_InputArrayERSt6vectorIhSaIhEERKSB_IiSaIiEE";

// cv::imdecode and cv::imencode, the same calls. When the library cannot be loaded they
// throw circlecal::Error naming it and the loader's reason.
cv::Mat imdecode(cv::InputArray bytes, int flags);
bool imencode(const std::string& ext, cv::InputArray image, std::vector<uchar>* bytes,
              const std::vector<int>& params = {});

}  // namespace circlecal::io_detail
