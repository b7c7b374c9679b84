// Prints every locator's result on a fixed, varied set of dots, one line per dot and
// locator, so that two builds can be compared (a speed change must not move a centre):
//
//   locator_check FILE            writes the results
//   locator_check FILE OLD_FILE   writes them and prints, per locator, the largest centre
//                                 change against OLD_FILE (and any change of status)
//
// The set: single disks (r = 3..100, sharp and blurred, noiseless and 40 dB, 8-bit and float,
// both polarities, dots near the image border) and dots of tilted grid views under uneven
// light (gradient, vignetting; 8-bit, noise, blur), some at the border: 195 dots in all.
#include <circlecal/camera.hpp>
#include <circlecal/grid.hpp>
#include <circlecal/locate.hpp>
#include <circlecal/synth.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace {

using namespace circlecal;

struct Case {
  GrayImage image;
  DotHint hint;
};

// Single disks: radius, blur, noise, depth and polarity varied; a few close to the border.
void add_disks(std::vector<Case>* cases) {
  const double radii[] = {3, 4, 5, 7, 10, 14, 20, 28, 40, 60, 80, 100};
  int k = 0;
  for (double r : radii)
    for (int v = 0; v < 8; ++v, ++k) {
      DiskRenderOptions o;
      const bool near_border = v == 7;
      const int size = static_cast<int>(std::ceil(2.0 * r + 14.0));
      o.width = size + (near_border ? 0 : 9);
      o.height = size + 3;
      o.radius_px = r;
      o.center_px = {0.5 * (o.width - 1) + 0.137 * v - 0.41, 0.5 * (o.height - 1) - 0.071 * v + 0.23};
      if (near_border) o.center_px.x() = r + 3.3;
      o.blur_sigma_px = (v % 3) * 0.7;
      if (v % 2 == 1) o.noise.snr_db = 40;
      o.noise.seed = 1009 * k + 5;
      o.depth = v % 4 == 3 ? SampleDepth::float32 : SampleDepth::u8;
      if (v == 4 || v == 5) std::swap(o.dot_grey, o.background_grey);
      Case c;
      c.image = render_disk(o);
      c.hint.center_px = o.center_px + Eigen::Vector2d(0.31, -0.23);
      c.hint.radius_px = 1.05 * r;
      cases->push_back(std::move(c));
    }
}

// Dots of tilted views of a 7x5 grid under uneven light, some of them at the image border.
void add_views(std::vector<Case>* cases) {
  CameraIntrinsics camera;
  camera.model = CameraModel::opencv5;
  camera.width = 640;
  camera.height = 480;
  camera.params = {600, 600, 319.5, 239.5, -0.1, 0.02, 0, 0, 0};
  GridSpec grid{*parse_grid_size("symmetric:7x5", nullptr)};
  grid.spacing_m = 0.04;
  grid.radius_m = 0.012;
  const std::vector<Eigen::Vector3d> board = grid_object_points(grid);
  const Eigen::Vector3d centre(3 * grid.spacing_m, 2 * grid.spacing_m, 0.0);
  const double tilts[] = {0.0, 0.45, 0.8};
  const double distances[] = {0.75, 0.5, 0.32};
  for (int view = 0; view < 3; ++view) {
    Pose pose;
    pose.rotation_rad = Eigen::Vector3d(tilts[view], 0.3 * tilts[view], 0.2 * view);
    pose.translation_m = Eigen::Vector3d(0.0, 0.0, distances[view]) - rotation_matrix(pose.rotation_rad) * centre;
    if (view == 2) pose.translation_m.x() += 0.09;  // the grid runs off the image's right side
    ViewRenderOptions ro;
    ro.blur_sigma_px = 0.4 * view;
    ro.noise.snr_db = view == 0 ? std::numeric_limits<double>::infinity() : 42;
    ro.noise.seed = 31 + view;
    ro.photometric.gradient = 0.15 + 0.1 * view;
    ro.photometric.gradient_angle_deg = 30.0 * view;
    ro.photometric.vignetting = 0.2;
    const RenderedView v = render_grid_view(camera, pose, grid, ro);
    for (std::size_t d = 0; d < v.dots.size(); ++d) {
      const Eigen::Vector2d c = v.dots[d].projected_center_px;
      if (c.x() < 0 || c.y() < 0 || c.x() > camera.width - 1 || c.y() > camera.height - 1) continue;
      // The hint's radius: the mean distance to four projected points of the dot's circle.
      double r = 0.0;
      for (int q = 0; q < 4; ++q) {
        const double a = q * 1.57079632679489662;  // q pi / 2
        const Eigen::Vector3d p = board[d] + grid.radius_m * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0);
        r += 0.25 * (*project(camera, transform(pose, p)) - c).norm();
      }
      Case k;
      k.image = v.image;
      k.hint.center_px = c + Eigen::Vector2d(0.31, -0.23);
      k.hint.radius_px = 1.05 * r;
      cases->push_back(std::move(k));
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3 || argv[1][0] == '-') {  // an option is not a file to write
    std::fprintf(stderr, "usage: locator_check FILE [OLD_FILE]\n");
    return 2;
  }
  std::vector<Case> cases;
  add_disks(&cases);
  add_views(&cases);
  std::ofstream out(argv[1]);
  for (const std::string& name : locator_names()) {
    if (name == "blob") continue;  // OpenCV's, not ours
    const auto locator = make_locator(name);
    for (std::size_t i = 0; i < cases.size(); ++i) {
      const LocateResult r = locator->locate(cases[i].image, cases[i].hint);
      char line[256];
      std::snprintf(line, sizeof line, "%s %zu %s %.12f %.12f\n", name.c_str(), i, to_string(r.status),
                    r.center_px.x(), r.center_px.y());
      out << line;
    }
  }
  out.close();
  std::printf("%zu dots\n", cases.size());
  if (argc < 3) return 0;
  std::ifstream a(argv[1]), b(argv[2]);
  std::map<std::string, double> worst;
  std::map<std::string, int> status_changes, ok;
  std::string na, nb, sa, sb;
  std::size_t ia, ib;
  double xa, ya, xb, yb;
  while (a >> na >> ia >> sa >> xa >> ya && b >> nb >> ib >> sb >> xb >> yb) {
    if (na != nb || ia != ib) {
      std::fprintf(stderr, "files differ in layout\n");
      return 1;
    }
    if (sa != sb) ++status_changes[na];
    if (sa == "ok" && sb == "ok") {
      ++ok[na];
      worst[na] = std::max(worst[na], std::hypot(xa - xb, ya - yb));
    }
  }
  for (const auto& [name, w] : worst)
    std::printf("%-16s ok %3d  max centre change %.3g px  status changes %d\n", name.c_str(), ok[name], w,
                status_changes[name]);
  return 0;
}
