#pragma once
// calib_circles subcommands. Each add_* registers its options on the CLI11 app and sets
// *run to the function that executes it; the function returns the process exit code.
// All printing happens here, in app/, never in the library.

#include <circlecal/image.hpp>

#include <CLI/CLI.hpp>

#include <functional>
#include <string>

namespace circlecal::app {

using Runner = std::function<int()>;

// Exit codes shared by every subcommand.
constexpr int kExitOk = 0;
constexpr int kExitInputError = 1;  // unreadable file, bad config, failed output
constexpr int kExitUsage = 2;       // bad command line
// 130: interrupted by SIGINT, nothing written (interrupt.hpp)

// "dark" | "light" | anything else (the CLI checks for "auto") -> Polarity.
inline Polarity polarity_from(const std::string& s) {
  if (s == "dark") return Polarity::dark;
  if (s == "light") return Polarity::light;
  return Polarity::automatic;
}

void add_locate_command(CLI::App& app, Runner* run);
void add_render_command(CLI::App& app, Runner* run);
void add_detect_command(CLI::App& app, Runner* run);
void add_calibrate_command(CLI::App& app, Runner* run);
void add_compare_command(CLI::App& app, Runner* run);
void add_target_command(CLI::App& app, Runner* run);
void add_undistort_command(CLI::App& app, Runner* run);
void add_diff_command(CLI::App& app, Runner* run);
void add_crossval_command(CLI::App& app, Runner* run);

}  // namespace circlecal::app
