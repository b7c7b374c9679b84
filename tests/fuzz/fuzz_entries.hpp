#pragma once
// The bodies of the fuzz targets, shared by the libFuzzer targets (fuzz_image.cpp,
// fuzz_config.cpp) and by tests/fuzz_regressions_test.cpp, which feeds every saved
// crashing input (tests/fuzz/regressions/) through the same functions in the normal suite.
//
// Each entry returns normally for any input. A finding is a crash, a sanitizer report, an
// exception other than circlecal::Error escaping, or a broken promise of the API checked
// here (an ok locator result or a found grid with a non-finite centre), which aborts.

#include <circlecal/config.hpp>
#include <circlecal/dots.hpp>
#include <circlecal/error.hpp>
#include <circlecal/grid.hpp>
#include <circlecal/grid_detect.hpp>
#include <circlecal/image_io.hpp>
#include <circlecal/locate.hpp>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace circlecal::fuzz {

inline void require(bool condition, const char* what) {
  if (!condition) {
    std::fprintf(stderr, "fuzz invariant broken: %s\n", what);
    std::abort();
  }
}

// Images stay small so that one input takes milliseconds.
constexpr std::int64_t kMaxFuzzPixels = 256 * 256;
// Locators run on at most this many candidates per image.
constexpr std::size_t kMaxLocatedCandidates = 12;

// Bytes -> image. A file starting "RAW" is a raw 8-bit image (so that the fuzzer reaches the
// locators without going through a compressor): byte 3 and 4 give the width and height
// (4..67 px), the rest the pixels, repeated to fill the image. Anything else goes through
// decode_image(), i.e. our header checks and cv::imdecode. Returns false when the bytes are
// refused with a circlecal::Error (the expected outcome for most inputs).
inline bool image_from_bytes(std::string_view bytes, GrayImage* image) {
  if (bytes.size() >= 6 && bytes.substr(0, 3) == "RAW") {
    const int w = 4 + static_cast<unsigned char>(bytes[3]) % 64, h = 4 + static_cast<unsigned char>(bytes[4]) % 64;
    const std::string_view px = bytes.substr(5);
    *image = GrayImage(w, h);
    for (std::size_t i = 0; i < image->pixels.size(); ++i)
      image->pixels[i] = static_cast<float>(static_cast<unsigned char>(px[i % px.size()]));
    return true;
  }
  ImageReadOptions options;
  options.max_pixels = kMaxFuzzPixels;
  try {
    *image = decode_image(bytes, "fuzz-input", options);
  } catch (const Error&) {
    return false;
  }
  require(!image->empty(), "decode_image returned an empty image");
  require(image->pixels.size() == static_cast<std::size_t>(image->width) * image->height, "pixel count");
  require(static_cast<std::int64_t>(image->width) * image->height <= kMaxFuzzPixels, "pixel limit ignored");
  for (float v : image->pixels) require(std::isfinite(v), "decode_image let a non-finite pixel through");
  return true;
}

// An image through the detection pipeline: candidate dots, every registered locator on each
// candidate (both polarities the candidate finder decided), and grid detection for a
// symmetric 4x3 grid.
inline void fuzz_image(const std::uint8_t* data, std::size_t size) {
  GrayImage image;
  if (!image_from_bytes(std::string_view(reinterpret_cast<const char*>(data), size), &image)) return;

  DotCandidateOptions candidate_options;
  const DotCandidateResult candidates = find_dot_candidates(image, candidate_options);
  for (const DotCandidate& c : candidates.dots) {
    require(std::isfinite(c.hint.center_px.x()) && std::isfinite(c.hint.center_px.y()), "candidate centre not finite");
    require(std::isfinite(c.hint.radius_px) && c.hint.radius_px > 0.0, "candidate radius not finite and positive");
    require(c.hint.polarity != Polarity::automatic, "candidate without a polarity");
  }

  for (const std::string& name : locator_names()) {
    const std::unique_ptr<Locator> locator = make_locator(name);
    require(locator != nullptr, "a registered locator cannot be made");
    for (std::size_t i = 0; i < candidates.dots.size() && i < kMaxLocatedCandidates; ++i) {
      const LocateResult r = locator->locate(image, candidates.dots[i].hint);
      if (!r.ok()) continue;
      require(std::isfinite(r.center_px.x()) && std::isfinite(r.center_px.y()), "ok locator result with a non-finite centre");
      require(std::isfinite(r.radius_px), "ok locator result with a non-finite radius");
      require(r.polarity != Polarity::automatic, "ok locator result without a polarity");
    }
  }

  GridSpec grid;
  grid.kind = GridKind::symmetric;
  grid.cols = 4;
  grid.rows = 3;
  grid.spacing_m = 0.02;
  grid.radius_m = 0.005;
  const GridObservation obs = detect_grid(image, grid, GridDetectOptions{});
  if (obs.found()) {
    require(obs.points_px.size() == 12u, "found grid without 12 points");
    for (const Eigen::Vector2d& p : obs.points_px)
      require(std::isfinite(p.x()) && std::isfinite(p.y()), "found grid with a non-finite point");
  } else {
    require(obs.points_px.empty() || obs.points_px.size() == 12u, "unexpected point count");
  }
}

// YAML text -> parse_config. Every mistake must be a circlecal::Error; a parsed config must
// satisfy the promises of config.hpp.
inline void fuzz_config(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  RunConfig c;
  try {
    c = parse_config(text, "/fuzz/config.yaml");
  } catch (const Error& e) {
    require(std::string(e.what()).rfind("/fuzz/config.yaml", 0) == 0, "config error does not start with the file name");
    return;
  }
  std::string why;
  require(c.grid.IsValid(&why), "parsed config with an invalid grid");
  require(c.calibration.IsValid(&why), "parsed config with invalid calibration options");
  require(c.images.empty() == c.is_rig(), "parsed config without images, or a rig with top-level images");
  if (c.is_rig()) {
    require(c.cameras.size() >= 2, "parsed rig with fewer than 2 cameras");
    std::set<std::string> names;
    for (const RigCameraConfig& cam : c.cameras) {
      require(is_usable_camera_name(cam.name), "parsed rig camera with a name unusable in file names");
      require(names.insert(cam.name).second, "parsed rig with a camera name twice");
      require(!cam.images.empty(), "parsed rig camera without images");
      require(cam.calibration.IsValid(&why), "parsed rig camera with invalid calibration options");
      require(cam.images_at.rfind("/fuzz/config.yaml", 0) == 0, "rig camera's images_at does not name the file");
    }
  }
  require(!c.locators.empty(), "parsed config without a locator");
  for (const std::string& name : c.locators) require(make_locator(name) != nullptr, "parsed config with an unknown locator");
  require(!c.output_dir.empty(), "parsed config without an output directory");
  require(c.threads >= 0, "negative thread count");
}

}  // namespace circlecal::fuzz
