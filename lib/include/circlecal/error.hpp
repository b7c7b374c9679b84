#pragma once
// The one exception type the library throws, only at its I/O boundary (files, configs).
// "No dot here" or "no grid in this image" are result statuses, never exceptions.

#include <stdexcept>
#include <string>

namespace circlecal {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace circlecal
