// Random, reproducible board poses with the whole dot grid in frame.
#include <circlecal/synth.hpp>

#include "synth/render_internal.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>

namespace circlecal {

namespace {

constexpr double kPi = 3.14159265358979323846264338327950288;
constexpr double kCheckSagittaPx = 0.01;  // outline accuracy of the final in-frame check
constexpr double kSearchSagittaPx = 0.1;  // outline accuracy while placing the board

struct Extent {
  bool ok = false;
  double minx = 0, maxx = 0, miny = 0, maxy = 0;  // bounding box of all dot outlines
  double inside = 0;                              // smallest distance to the image border
  double fill(int w, int h) const { return std::max((maxx - minx) / w, (maxy - miny) / h); }
};

Extent grid_extent(const CameraIntrinsics& camera, const Pose& pose, const std::vector<Eigen::Vector3d>& centers,
                   double radius_m, double sagitta_px = kSearchSagittaPx) {
  Extent e;
  std::vector<Eigen::Vector2d> poly;
  bool first = true;
  for (const auto& c : centers) {
    if (!synth_detail::project_circle_outline(camera, pose, c, radius_m, sagitta_px, &poly)) return Extent{};
    for (const auto& p : poly) {
      if (first) {
        e.minx = e.maxx = p.x();
        e.miny = e.maxy = p.y();
        first = false;
      }
      e.minx = std::min(e.minx, p.x());
      e.maxx = std::max(e.maxx, p.x());
      e.miny = std::min(e.miny, p.y());
      e.maxy = std::max(e.maxy, p.y());
    }
  }
  e.ok = !first;
  e.inside = std::min({e.minx + 0.5, camera.width - 0.5 - e.maxx, e.miny + 0.5, camera.height - 0.5 - e.maxy});
  return e;
}

}  // namespace

std::vector<Pose> sample_board_poses(const CameraIntrinsics& camera, const GridSpec& grid,
                                     const PoseSamplingOptions& options) {
  std::vector<Pose> poses;
  if (options.count <= 0 || !camera.IsValid(nullptr) || !grid.IsValid(nullptr)) return poses;
  const std::vector<Eigen::Vector3d> centers = grid_object_points(grid);
  Eigen::Vector3d lo = centers[0], hi = centers[0];
  for (const auto& c : centers) {
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  const Eigen::Vector3d grid_center = 0.5 * (lo + hi);
  const double size_m = std::max(hi.x() - lo.x(), hi.y() - lo.y()) + 2.0 * grid.radius_m;
  const int W = camera.width, H = camera.height;
  const double fx = camera.params[0], fy = camera.params[1];
  const double max_tilt = std::clamp(options.max_tilt_deg, 0.0, 89.0) * kPi / 180.0;
  const double max_roll = std::clamp(options.max_roll_deg, 0.0, 180.0) * kPi / 180.0;
  const double fill_lo = std::max(1e-3, std::min(options.min_fill, options.max_fill));
  const double fill_hi = std::max(fill_lo, std::max(options.min_fill, options.max_fill));
  const double margin = std::max(0.0, options.border_margin_px);
  const double need_inside = margin + kCheckSagittaPx;  // the true curve bulges out by < the sagitta

  // The largest fill that leaves the margins: beyond it no pose can succeed.
  const double fill_possible = std::max((W - 2.0 * need_inside) / W, (H - 2.0 * need_inside) / H);
  if (fill_lo > fill_possible) return poses;

  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int max_attempts = 200 * options.count + 1000;
  for (int attempt = 0; attempt < max_attempts && static_cast<int>(poses.size()) < options.count; ++attempt) {
    const double tilt = unit(rng) * max_tilt;
    const double psi = unit(rng) * 2.0 * kPi;
    const double roll = (2.0 * unit(rng) - 1.0) * max_roll;
    const double fill_target = fill_lo + unit(rng) * (fill_hi - fill_lo);
    const double ux = unit(rng), uy = unit(rng);
    const Eigen::Matrix3d R =
        (Eigen::AngleAxisd(tilt, Eigen::Vector3d(std::cos(psi), std::sin(psi), 0.0)) *
         Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()))
            .toRotationMatrix();
    Pose pose;
    const Eigen::AngleAxisd aa(R);
    pose.rotation_rad = aa.angle() * aa.axis();
    // Grid centre at camera-frame (X, Y, Z).
    Eigen::Vector3d at(0.0, 0.0, fx * size_m / (fill_target * W));
    auto place = [&] { pose.translation_m = at - R * grid_center; };
    place();

    // Distance: the image extent scales about as 1/Z.
    Extent e;
    for (int it = 0; it < 3; ++it) {
      e = grid_extent(camera, pose, centers, grid.radius_m);
      if (!e.ok) break;
      at.z() *= e.fill(W, H) / fill_target;
      place();
    }
    if (!e.ok) continue;
    e = grid_extent(camera, pose, centers, grid.radius_m);
    if (!e.ok) continue;
    // Position: a random place for the bounding box among those that keep the margin.
    const double slack_x = (W - 2.0 * margin) - (e.maxx - e.minx);
    const double slack_y = (H - 2.0 * margin) - (e.maxy - e.miny);
    if (slack_x < 0.0 || slack_y < 0.0) continue;
    // pad: the search outlines may lie up to their sagitta inside the final ones.
    const double pad = 2.0 * kSearchSagittaPx;
    const double target_x = -0.5 + margin + pad + ux * std::max(0.0, slack_x - 2.0 * pad);
    const double target_y = -0.5 + margin + pad + uy * std::max(0.0, slack_y - 2.0 * pad);
    for (int it = 0; it < 5 && e.ok; ++it) {
      const double sx = target_x - e.minx, sy = target_y - e.miny;
      if (std::abs(sx) < 1e-3 && std::abs(sy) < 1e-3) break;
      at.x() += sx * at.z() / fx;
      at.y() += sy * at.z() / fy;
      place();
      e = grid_extent(camera, pose, centers, grid.radius_m);
    }
    if (!e.ok) continue;
    e = grid_extent(camera, pose, centers, grid.radius_m, kCheckSagittaPx);
    if (!e.ok || e.inside < need_inside) continue;
    const double fill = e.fill(W, H);
    if (fill < fill_lo || fill > fill_hi) continue;
    poses.push_back(pose);
  }
  return poses;
}

}  // namespace circlecal
