// The progress bar of long CLI runs (app/progress.hpp): its text, its delay, and silence
// when stderr is not a terminal.
#include "progress.hpp"

#include "test_util.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <unistd.h>

using circlecal::app::progress_bar;
using circlecal::app::progress_bar_line;
using circlecal::app::progress_bar_on_terminal;
using circlecal::app::ProgressBarOptions;

namespace {
// What a callback drew on a temporary file.
template <typename F>
std::string drawn(F&& draw) {
  std::FILE* f = std::tmpfile();
  draw(f);
  std::string s(static_cast<std::size_t>(std::ftell(f)), '\0');
  std::rewind(f);
  s.resize(std::fread(s.data(), 1, s.size(), f));
  std::fclose(f);
  return s;
}
}  // namespace

TEST(ProgressBar, LineShowsTheBarTheCountAndTheTime) {
  EXPECT_EQ(progress_bar_line("detect", 123, 2000, 4.14, 20), "detect [#...................] 123/2000 images  4.1 s");
  EXPECT_EQ(progress_bar_line("detect", 1000, 2000, 10.0, 20), "detect [##########..........] 1000/2000 images  10.0 s");
  EXPECT_EQ(progress_bar_line("render", 7, 7, 2.0, 4), "render [####] 7/7 images  2.0 s");
  EXPECT_EQ(progress_bar_line("detect", 0, 0, 0.0, 4), "detect [....] 0/0 images  0.0 s");
}

TEST(ProgressBar, DrawsInPlaceAndEndsWithANewline) {
  ProgressBarOptions now;
  now.delay_s = 0.0;
  now.min_interval_s = 0.0;
  const std::string s = drawn([&](std::FILE* f) {
    const auto bar = progress_bar(f, "detect", now);
    for (int i = 1; i <= 3; ++i) bar(i, 3);
  });
  EXPECT_EQ(std::count(s.begin(), s.end(), '\r'), 3) << s;
  EXPECT_EQ(s.find('\n'), s.size() - 1) << s;
  EXPECT_NE(s.find("3/3 images"), std::string::npos) << s;
}

TEST(ProgressBar, ShortRunsDrawNothing) {
  const std::string s = drawn([&](std::FILE* f) {
    const auto bar = progress_bar(f, "detect");  // 2 s delay
    for (int i = 1; i <= 50; ++i) bar(i, 50);
  });
  EXPECT_EQ(s, "");
}

TEST(ProgressBar, NothingWhenStderrIsNotATerminal) {
  if (isatty(fileno(stderr))) GTEST_SKIP() << "stderr is a terminal here";
  EXPECT_FALSE(progress_bar_on_terminal("detect"));
}

// The CLI with stderr in a file: no carriage returns, no bar.
TEST(ProgressBar, DetectPrintsNoProgressIntoAFile) {
  const std::string demo = std::string(CIRCLECAL_SOURCE_DIR) + "/data/demo/";
  const auto r = circlecal::test::run_app("detect --grid symmetric:10x8 '" + demo + "view_00.png' '" + demo +
                                          "view_01.png' '" + demo + "view_02.png'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err.find('\r'), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("images  "), std::string::npos) << r.err;
}
