#include <circlecal/batch.hpp>
#include <circlecal/error.hpp>
#include <circlecal/image_io.hpp>

#include <algorithm>
#include <atomic>
#include <map>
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
  std::vector<ImageDetection> results(batch.keep_results ? paths.size() : 0);
  std::atomic<std::size_t> next{0};
  // Done images wait here until every image before them is done, then go to on_result and
  // to `results` in input order.
  std::mutex done_mutex;
  std::map<std::size_t, ImageDetection> waiting;
  std::size_t next_out = 0;
  int done = 0;
  auto hand_over = [&](std::size_t i, ImageDetection&& r) {  // under done_mutex
    if (batch.on_result) batch.on_result(r);
    if (batch.keep_results) results[i] = std::move(r);
  };
  auto work = [&] {
    for (std::size_t i = next++; i < paths.size(); i = next++) {
      if (batch.cancelled && batch.cancelled()) {
        next = paths.size();
        return;
      }
      ImageDetection r;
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
      std::lock_guard<std::mutex> lock(done_mutex);
      waiting.emplace(i, std::move(r));
      for (auto it = waiting.begin(); it != waiting.end() && it->first == next_out; it = waiting.erase(it), ++next_out)
        hand_over(it->first, std::move(it->second));
      if (batch.progress) batch.progress(++done, static_cast<int>(paths.size()));
    }
  };
  int threads = batch.threads > 0 ? batch.threads : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::max(1, std::min<int>(threads, static_cast<int>(paths.size())));
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  // Cancelled: the images never started, and the done ones that waited behind them.
  for (std::size_t i = next_out; i < paths.size(); ++i) {
    auto it = waiting.find(i);
    ImageDetection r;
    if (it != waiting.end()) {
      r = std::move(it->second);
    } else {
      r.path = paths[i];
      r.error = "cancelled";
    }
    hand_over(i, std::move(r));
  }
  return results;
}

}  // namespace circlecal
