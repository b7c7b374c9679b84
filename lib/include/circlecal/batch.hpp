#pragma once
// Grid detection over many image files, on a pool of threads, one image at a time per
// thread: only as many images are in memory as there are threads. Results come back in
// input order (and to BatchOptions::on_result as they are done) and are identical whatever
// the thread count: each image is processed alone.

#include <circlecal/grid_detect.hpp>
#include <circlecal/image.hpp>
#include <circlecal/image_io.hpp>

#include <functional>
#include <string>
#include <vector>

namespace circlecal {

struct ImageDetection {
  std::string path;     // as given
  bool read_ok = false;
  std::string error;    // why the file could not be read (names the file)
  std::string warning;  // read despite damage (ImageReadOptions::allow_truncated): what is damaged
  int width = 0, height = 0;
  GridObservation observation;
};

struct BatchOptions {
  int threads = 0;  // 0: the hardware concurrency
  ImageReadOptions image_read;  // passed to read_image() for every file
  // Called after each image, with the number done and the total; serialised (never called
  // concurrently), from a worker thread.
  std::function<void(int done, int total)> progress;
  // Called for each image that was read, with its pixels, from the worker thread that
  // processed it (concurrently for different images), e.g. to draw an overlay.
  std::function<void(const ImageDetection& detection, const GrayImage& image)> on_image;
  // Called once per image, in input order, as soon as it and every image before it are
  // done; serialised with `progress` (never concurrently), from a worker thread: to write
  // results while the batch runs. It may take what it needs out of the detection (move or
  // clear its vectors); what it leaves is what is returned for that image.
  std::function<void(ImageDetection& detection)> on_result;
  // false: nothing is kept after on_result (the returned vector is empty), so that memory
  // does not grow with the number of images.
  bool keep_results = true;
  // Asked before each image (from the worker threads, concurrently): true stops the batch.
  // Images not started then come back with read_ok = false and error "cancelled"; the
  // images processed are exactly as they would be otherwise.
  std::function<bool()> cancelled;
};

// Every image with the same locators (shared by the threads; grid_detect.hpp).
std::vector<ImageDetection> detect_grids_in_files(const std::vector<std::string>& paths, const GridPattern& grid,
                                                  const GridDetectOptions& options, const Locator& locator,
                                                  const Locator* fallback, const BatchOptions& batch = {});

// With the default locators (make_grid_locators("")), built once for the batch.
std::vector<ImageDetection> detect_grids_in_files(const std::vector<std::string>& paths, const GridPattern& grid,
                                                  const GridDetectOptions& options, const BatchOptions& batch = {});

}  // namespace circlecal
