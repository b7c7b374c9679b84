// libFuzzer target: YAML text -> parse_config. Body: fuzz_entries.hpp.
#include "fuzz_entries.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  circlecal::fuzz::fuzz_config(data, size);
  return 0;
}
