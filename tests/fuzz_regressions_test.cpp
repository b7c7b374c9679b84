// Replays every input the fuzzers once crashed on (tests/fuzz/regressions/image/ and
// .../config/) and the seed corpora through the fuzz targets' own bodies
// (tests/fuzz/fuzz_entries.hpp), in the normal suite. A regression aborts the test binary.
#include "fuzz/fuzz_entries.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace {

const std::filesystem::path kFuzz = std::filesystem::path(CIRCLECAL_SOURCE_DIR) / "tests/fuzz";

std::vector<std::filesystem::path> files_in(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> files;
  if (std::filesystem::is_directory(dir))
    for (const auto& e : std::filesystem::directory_iterator(dir))
      if (e.is_regular_file() && e.path().filename().string()[0] != '.') files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

template <typename Entry>
int replay(const std::filesystem::path& dir, Entry entry) {
  int n = 0;
  for (const auto& f : files_in(dir)) {
    SCOPED_TRACE(f.string());
    const std::string bytes = slurp(f);
    entry(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    ++n;
  }
  return n;
}

}  // namespace

TEST(FuzzRegressions, ImageInputs) {
  replay(kFuzz / "regressions/image", circlecal::fuzz::fuzz_image);
  EXPECT_GE(replay(kFuzz / "corpus_image", circlecal::fuzz::fuzz_image), 5);
}

TEST(FuzzRegressions, ConfigInputs) {
  replay(kFuzz / "regressions/config", circlecal::fuzz::fuzz_config);
  EXPECT_GE(replay(kFuzz / "corpus_config", circlecal::fuzz::fuzz_config), 4);
}

// The seeds reach what they are meant to: the rendered grid is found, the text and
// truncated files are refused with an Error, the RAW seed is read as pixels.
TEST(FuzzRegressions, SeedsReachThePipeline) {
  circlecal::GrayImage img;
  ASSERT_TRUE(circlecal::fuzz::image_from_bytes(slurp(kFuzz / "corpus_image/grid_4x3_64x48.png"), &img));
  EXPECT_EQ(img.width, 64);
  circlecal::GridSpec g;
  g.kind = circlecal::GridKind::symmetric;
  g.cols = 4;
  g.rows = 3;
  g.spacing_m = 0.02;
  g.radius_m = 0.005;
  EXPECT_TRUE(circlecal::detect_grid(img, g, {}).found());
  EXPECT_FALSE(circlecal::fuzz::image_from_bytes(slurp(kFuzz / "corpus_image/truncated.png"), &img));
  EXPECT_FALSE(circlecal::fuzz::image_from_bytes(slurp(kFuzz / "corpus_image/nan.pfm"), &img));
  ASSERT_TRUE(circlecal::fuzz::image_from_bytes(slurp(kFuzz / "corpus_image/raw_grid.bin"), &img));
  EXPECT_EQ(img.width, 40);
  EXPECT_EQ(img.height, 32);
}
