// Undistortion maps (undistort.hpp): K' from the unprojected source border, then one
// forward projection per output pixel through our own lens models.
#include <circlecal/undistort.hpp>

#include <circlecal/projection_diff.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace circlecal {
namespace {

// Where the lens images the normalised pinhole point (x, y), or nullopt where project()
// is not one-to-one there: the local Jacobian flips orientation (beyond the fold of the
// radial polynomial) or the image point lies on the other side of the centre.
std::optional<Eigen::Vector2d> source_pixel(const CameraIntrinsics& c, double x, double y) {
  const std::optional<Eigen::Vector2d> q = project(c, Eigen::Vector3d(x, y, 1.0));
  if (!q) return std::nullopt;
  const double h = 1e-7 * std::max(1.0, std::hypot(x, y));
  const std::optional<Eigen::Vector2d> qx = project(c, Eigen::Vector3d(x + h, y, 1.0));
  const std::optional<Eigen::Vector2d> qy = project(c, Eigen::Vector3d(x, y + h, 1.0));
  if (!qx || !qy) return std::nullopt;
  const Eigen::Vector2d dx = *qx - *q, dy = *qy - *q;
  if (!(dx.x() * dy.y() - dx.y() * dy.x() > 0.0)) return std::nullopt;
  const double mx = (q->x() - c.params[2]) / c.params[0], my = (q->y() - c.params[3]) / c.params[1];
  if (mx * x + my * y < 0.0) return std::nullopt;
  return q;
}

}  // namespace

bool UndistortOptions::IsValid(std::string* error) const {
  if (alpha >= 0.0 && alpha <= 1.0) return true;
  if (error) *error = "alpha must be in [0, 1], got " + std::to_string(alpha);
  return false;
}

UndistortResult undistort_maps(const CameraIntrinsics& camera, const UndistortOptions& options) {
  UndistortResult result;
  std::string why;
  if (!options.IsValid(&why) || !camera.IsValid(&why)) {
    result.message = why;
    return result;
  }
  const int w = camera.width, h = camera.height;
  UndistortMaps& m = result.maps;
  m.camera = camera;
  m.width = w;
  m.height = h;

  // The source border, every pixel centre, unprojected to the normalised plane z = 1.
  const double inf = std::numeric_limits<double>::infinity();
  double left = -inf, right = inf, top = -inf, bottom = inf;          // inner rectangle
  double min_x = inf, max_x = -inf, min_y = inf, max_y = -inf;        // outer rectangle
  auto sample = [&](int u, int v, double* inner, bool take_max, bool along_x) {
    ++m.border_samples;
    const std::optional<Eigen::Vector3d> ray = unproject(camera, Eigen::Vector2d(u, v));
    if (!ray || !(ray->z() > 0.0)) {
      ++m.failed_border_samples;
      return;
    }
    const double x = ray->x() / ray->z(), y = ray->y() / ray->z();
    min_x = std::min(min_x, x), max_x = std::max(max_x, x);
    min_y = std::min(min_y, y), max_y = std::max(max_y, y);
    const double value = along_x ? x : y;
    *inner = take_max ? std::max(*inner, value) : std::min(*inner, value);
  };
  for (int v = 0; v < h; ++v) {
    sample(0, v, &left, true, true);
    sample(w - 1, v, &right, false, true);
  }
  for (int u = 0; u < w; ++u) {
    sample(u, 0, &top, true, false);
    sample(u, h - 1, &bottom, false, false);
  }
  if (!(left < right && top < bottom && min_x < max_x && min_y < max_y)) {
    result.status = UndistortStatus::not_invertible;
    result.message = "the lens model cannot be inverted at the image border (" +
                     std::to_string(m.failed_border_samples) + " of " + std::to_string(m.border_samples) +
                     " border pixels do not unproject): no undistorted view";
    return result;
  }
  const double fx0 = (w - 1) / (right - left), fy0 = (h - 1) / (bottom - top);
  const double fx1 = (w - 1) / (max_x - min_x), fy1 = (h - 1) / (max_y - min_y);
  const double a = options.alpha;
  const double fx = (1.0 - a) * fx0 + a * fx1, fy = (1.0 - a) * fy0 + a * fy1;
  const double cx = (1.0 - a) * (-fx0 * left) + a * (-fx1 * min_x);
  const double cy = (1.0 - a) * (-fy0 * top) + a * (-fy1 * min_y);
  m.undistorted.model = CameraModel::pinhole;
  m.undistorted.width = w;
  m.undistorted.height = h;
  m.undistorted.params = {fx, fy, cx, cy};

  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  m.map_x.assign(n, kNoSourcePixel);
  m.map_y.assign(n, kNoSourcePixel);
  for (int v = 0; v < h; ++v) {
    const double y = (v - cy) / fy;
    for (int u = 0; u < w; ++u) {
      const std::optional<Eigen::Vector2d> q = source_pixel(camera, (u - cx) / fx, y);
      if (!q || !q->allFinite() || std::abs(q->x()) > 1e6 || std::abs(q->y()) > 1e6) continue;
      const std::size_t k = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
      m.map_x[k] = static_cast<float>(q->x());
      m.map_y[k] = static_cast<float>(q->y());
    }
  }
  result.status = UndistortStatus::ok;
  return result;
}

}  // namespace circlecal
