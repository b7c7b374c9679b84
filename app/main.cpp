// calib_circles: circle-grid camera calibration. The CLI is thin: it parses arguments and
// dispatches to one subcommand (commands.hpp).
#include "commands.hpp"
#include "interrupt.hpp"

#include <circlecal/error.hpp>

#include <iostream>

int main(int argc, char** argv) {
  using namespace circlecal::app;
  CLI::App app{"calib_circles: sub-pixel circle-grid detection and camera calibration"};
  app.require_subcommand(1);
  Runner run;
  add_locate_command(app, &run);
  add_detect_command(app, &run);
  add_calibrate_command(app, &run);
  add_compare_command(app, &run);
  add_diff_command(app, &run);
  add_crossval_command(app, &run);
  add_render_command(app, &run);
  add_target_command(app, &run);
  add_undistort_command(app, &run);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitUsage;
  }
  try {
    return run ? run() : kExitUsage;
  } catch (const Interrupted&) {  // commands that poll SIGINT install the handler themselves
    std::cerr << "interrupted, nothing written\n";
    return kExitInterrupted;
  } catch (const circlecal::Error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitInputError;
  } catch (const std::exception& e) {
    std::cerr << "error: internal: " << e.what() << "\n";
    return kExitInputError;
  }
}
