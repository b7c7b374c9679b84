#pragma once
// Atomic file output: write to a temporary file beside the target, flush, then rename over
// it, so a failed or interrupted run never leaves a half-written file.

#include <string>

namespace circlecal {

// Throws circlecal::Error naming the file on any failure; the target is then untouched.
void write_file_atomically(const std::string& path, const std::string& contents);

}  // namespace circlecal
