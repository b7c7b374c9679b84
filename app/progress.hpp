#pragma once
// Progress of a long run, for a person at a terminal: a bar on stderr that appears once the
// run has taken 2 s, redrawn in place at most 10 times a second,
//   detect [############..................] 123/2000 images  4.1 s
// and finished with a newline. Pipes, files and logs get nothing. The library never
// prints: it calls back (BatchOptions::progress), and this draws.

#include <cstdio>
#include <functional>
#include <string>

namespace circlecal::app {

// The bar's text for `done` of `total` after `elapsed_s` (no carriage return, no newline).
std::string progress_bar_line(const std::string& label, int done, int total, double elapsed_s, int width = 30);

struct ProgressBarOptions {
  double delay_s = 2.0;         // nothing is drawn before the run has taken this long
  double min_interval_s = 0.1;  // between redraws (the last one is always drawn)
};

// A progress callback (done, total; called serialised) drawing on `out` as above,
// whether or not it is a terminal.
std::function<void(int, int)> progress_bar(std::FILE* out, const std::string& label,
                                           const ProgressBarOptions& options = {});

// progress_bar(stderr, label) when stderr is a terminal; an empty callback otherwise.
std::function<void(int, int)> progress_bar_on_terminal(const std::string& label);

}  // namespace circlecal::app
