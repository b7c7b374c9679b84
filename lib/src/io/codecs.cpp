// OpenCV's codecs, loaded on first use (codecs.hpp).
#include "io/codecs.hpp"

#include <circlecal/error.hpp>

#include <opencv2/imgcodecs.hpp>  // the declarations only: the library is opened below

#include <dlfcn.h>

#include <mutex>

#ifndef CIRCLECAL_IMGCODECS_LIBRARY
#define CIRCLECAL_IMGCODECS_LIBRARY "libopencv_imgcodecs.so"
#endif

namespace circlecal::io_detail {
namespace {

using Decode = cv::Mat (*)(cv::InputArray, int);
using Encode = bool (*)(const cv::String&, cv::InputArray, std::vector<uchar>&, const std::vector<int>&);
// The pointer types are OpenCV's declarations (checked here, unevaluated: no link), the
// symbols codecs.hpp's names (ImageIO.CodecSymbolsAreOpenCvsOwnFunctions checks that they
// are the linked functions themselves).
static_assert(sizeof(static_cast<Decode>(&cv::imdecode)) == sizeof(Decode));
static_assert(sizeof(static_cast<Encode>(&cv::imencode)) == sizeof(Encode));

struct Codecs {
  Decode decode = nullptr;
  Encode encode = nullptr;
  std::string error;  // why they are missing
};

const Codecs& codecs() {
  static Codecs c;
  static std::once_flag once;
  std::call_once(once, [] {
    // The library found at configure time, else its name on the loader's path. Never closed.
    void* handle = dlopen(CIRCLECAL_IMGCODECS_LIBRARY, RTLD_NOW | RTLD_LOCAL);
    if (!handle) handle = dlopen("libopencv_imgcodecs.so.406", RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* why = dlerror();
      c.error = std::string("cannot load OpenCV's image codecs (") + CIRCLECAL_IMGCODECS_LIBRARY + "): " +
                (why ? why : "unknown reason");
      return;
    }
    c.decode = reinterpret_cast<Decode>(dlsym(handle, kImdecodeSymbol));
    c.encode = reinterpret_cast<Encode>(dlsym(handle, kImencodeSymbol));
    if (!c.decode || !c.encode)
      c.error = std::string("OpenCV's image codecs (") + CIRCLECAL_IMGCODECS_LIBRARY +
                ") lack cv::imdecode or cv::imencode as this build expects them";
  });
  if (!c.error.empty()) throw Error(c.error);
  return c;
}

}  // namespace

cv::Mat imdecode(cv::InputArray bytes, int flags) { return codecs().decode(bytes, flags); }

bool imencode(const std::string& ext, cv::InputArray image, std::vector<uchar>* bytes, const std::vector<int>& params) {
  return codecs().encode(ext, image, *bytes, params);
}

}  // namespace circlecal::io_detail
