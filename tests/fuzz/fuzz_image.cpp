// libFuzzer target: bytes -> decode_image (header checks + cv::imdecode) -> candidate dots ->
// every locator on each candidate -> symmetric 4x3 grid detection. Body: fuzz_entries.hpp.
#include "fuzz_entries.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  circlecal::fuzz::fuzz_image(data, size);
  return 0;
}
