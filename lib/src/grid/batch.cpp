#include <circlecal/batch.hpp>
#include <circlecal/error.hpp>
#include <circlecal/image_io.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

namespace circlecal {

std::vector<ImageDetection> detect_grids_in_files(const std::vector<std::string>& paths, const GridPattern& grid,
                                                  const GridDetectOptions& options, const BatchOptions& batch) {
  const GridLocators locators = make_grid_locators("");
  return detect_grids_in_files(paths, grid, options, *locators.locator, locators.fallback.get(), batch);
}

std::vector<ImageDetection> detect_grids_in_files(const std::vector<std::string>& paths, const GridPattern& grid,
                                                  const GridDetectOptions& options, const Locator& locator,
                                                  const Locator* fallback, const BatchOptions& batch) {
  std::vector<ImageDetection> results(paths.size());
  std::vector<char> started(paths.size(), 0);  // written by the one worker that takes image i
  std::atomic<std::size_t> next{0};
  std::mutex progress_mutex;
  int done = 0;
  auto work = [&] {
    for (std::size_t i = next++; i < paths.size(); i = next++) {
      if (batch.cancelled && batch.cancelled()) {
        next = paths.size();
        return;
      }
      started[i] = 1;
      ImageDetection& r = results[i];
      r.path = paths[i];
      try {
        const auto t0 = std::chrono::steady_clock::now();
        const GrayImage image = read_image(paths[i], batch.image_read, &r.warning);
        const double read_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        r.read_ok = true;
        r.width = image.width;
        r.height = image.height;
        r.observation = detect_grid(image, grid, options, locator, fallback);
        r.observation.timings.read_s = read_s;
        if (batch.on_image) batch.on_image(r, image);
      } catch (const Error& e) {
        r.error = e.what();
      }
      if (batch.progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        batch.progress(++done, static_cast<int>(paths.size()));
      }
    }
  };
  int threads = batch.threads > 0 ? batch.threads : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::max(1, std::min<int>(threads, static_cast<int>(paths.size())));
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  for (std::size_t i = 0; i < paths.size(); ++i) {
    if (started[i]) continue;
    results[i].path = paths[i];
    results[i].error = "cancelled";
  }
  return results;
}

}  // namespace circlecal
