// detect_grids_in_files handing results over as they are done (BatchOptions::on_result):
// in input order whatever the thread count, the same detections as the returned ones, and
// nothing kept with keep_results = false.
#include <circlecal/batch.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

using namespace circlecal;

namespace {
std::vector<std::string> demo_images() {
  std::vector<std::string> paths;
  for (int k = 0; k < 9; ++k)
    paths.push_back(std::string(CIRCLECAL_SOURCE_DIR) + "/data/demo/view_0" + std::to_string(k) + ".png");
  paths.push_back(std::string(CIRCLECAL_SOURCE_DIR) + "/data/demo/missing.png");  // an error, in its place
  return paths;
}
const GridSpec kDemoGrid{GridKind::symmetric, 10, 8, 0.025, 0.0075};
}  // namespace

TEST(BatchStream, ResultsComeInInputOrderAndMatchTheReturnedOnes) {
  const auto paths = demo_images();
  BatchOptions one;
  one.threads = 1;
  const auto kept = detect_grids_in_files(paths, kDemoGrid, {}, one);
  ASSERT_EQ(kept.size(), paths.size());
  for (int threads : {1, 2, 3}) {
    BatchOptions b;
    b.threads = threads;
    b.keep_results = false;
    std::vector<ImageDetection> streamed;
    int progress_calls = 0;
    b.progress = [&](int done, int total) {
      ++progress_calls;
      EXPECT_EQ(total, static_cast<int>(paths.size()));
      EXPECT_GE(done, static_cast<int>(streamed.size()));  // serialised with on_result
    };
    b.on_result = [&](ImageDetection& d) { streamed.push_back(d); };
    EXPECT_TRUE(detect_grids_in_files(paths, kDemoGrid, {}, b).empty());  // nothing kept
    ASSERT_EQ(streamed.size(), paths.size()) << threads;
    EXPECT_EQ(progress_calls, static_cast<int>(paths.size()));
    for (std::size_t i = 0; i < paths.size(); ++i) {
      EXPECT_EQ(streamed[i].path, paths[i]);
      EXPECT_EQ(streamed[i].read_ok, kept[i].read_ok);
      EXPECT_EQ(streamed[i].observation.status, kept[i].observation.status);
      ASSERT_EQ(streamed[i].observation.points_px.size(), kept[i].observation.points_px.size());
      for (std::size_t k = 0; k < kept[i].observation.points_px.size(); ++k)
        EXPECT_EQ(streamed[i].observation.points_px[k], kept[i].observation.points_px[k]);  // bit-identical
    }
    EXPECT_FALSE(streamed.back().read_ok);
  }
}

TEST(BatchStream, WhatOnResultLeavesIsWhatIsReturned) {
  BatchOptions b;
  b.threads = 2;
  b.on_result = [](ImageDetection& d) { d.observation.located.clear(); };
  const auto r = detect_grids_in_files(demo_images(), kDemoGrid, {}, b);
  for (const ImageDetection& d : r) {
    EXPECT_TRUE(d.observation.located.empty());
    if (d.observation.found()) {
      EXPECT_EQ(d.observation.points_px.size(), 80u);
    }
  }
}

TEST(BatchStream, CancelledImagesAreHandedOverToo) {
  const auto paths = demo_images();
  BatchOptions b;
  b.threads = 2;
  int asked = 0;
  b.cancelled = [&] { return ++asked > 3; };  // called from two threads, but only its count matters
  std::vector<std::string> order;
  std::size_t cancelled = 0;
  b.on_result = [&](ImageDetection& d) {
    order.push_back(d.path);
    cancelled += d.error == "cancelled";
  };
  const auto r = detect_grids_in_files(paths, kDemoGrid, {}, b);
  EXPECT_EQ(order, paths);
  ASSERT_EQ(r.size(), paths.size());
  EXPECT_GE(cancelled, 1u);
}
