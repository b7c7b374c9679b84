#pragma once
// The bias model's prediction templated on the scalar, so that Ceres' autodiff
// differentiates through it. Method and contract: circlecal/circle_image.hpp.

#include <circlecal/camera_models.hpp>
#include <circlecal/circle_image.hpp>

#include <ceres/rotation.h>

#include <cmath>

namespace circlecal::calib {

// Predicted measured centre (pixels) of the circle of radius `radius_m` centred at
// (centre_x_m, centre_y_m, 0) on the board. `cam_from_board` is angle-axis[3] then
// translation[3]. Returns false when any part of the circle is at or behind the camera or
// the lens model cannot project a boundary sample, or `samples` is not even in 4..64.
template <typename Model, typename T>
bool predicted_circle_centre(const T* params, const T* cam_from_board, double centre_x_m, double centre_y_m,
                             double radius_m, int samples, T* uv) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  // H = [r1 r2 p0]: columns are the board's x and y axes in the camera frame and the
  // circle's centre in the camera frame.
  const T ex[3] = {T(1.0), T(0.0), T(0.0)};
  const T ey[3] = {T(0.0), T(1.0), T(0.0)};
  T r1[3], r2[3], p0[3];
  ceres::AngleAxisRotatePoint(cam_from_board, ex, r1);
  ceres::AngleAxisRotatePoint(cam_from_board, ey, r2);
  for (int i = 0; i < 3; ++i) p0[i] = r1[i] * centre_x_m + r2[i] * centre_y_m + cam_from_board[3 + i];
  // Dual conic of the image: C* = r^2 (r1 r1' + r2 r2') - p0 p0'.
  const double rr = radius_m * radius_m;
  T c[3][3];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) c[i][j] = rr * (r1[i] * r1[j] + r2[i] * r2[j]) - p0[i] * p0[j];
  // The whole circle is in front of the camera iff C*_33 < 0; then the image is an ellipse.
  if (!(c[2][2] < T(0.0))) return false;
  const T s = -c[2][2];
  const T cx = -c[0][2] / s, cy = -c[1][2] / s;
  const T m11 = c[0][0] / s + cx * cx, m12 = c[0][1] / s + cx * cy, m22 = c[1][1] / s + cy * cy;
  if (!(m11 > T(0.0))) return false;
  const T l11 = sqrt(m11);
  const T l21 = m12 / l11;
  const T d = m22 - l21 * l21;
  if (!(d > T(0.0))) return false;
  const T l22 = sqrt(d);

  // Distorted samples at equal steps of the ellipse's affine parameter, relative to the
  // first one (keeps the sums well conditioned).
  constexpr int kMaxSamples = 64;
  if (samples < 4 || samples > kMaxSamples || samples % 2 != 0) return false;
  T x[kMaxSamples], y[kMaxSamples];
  for (int k = 0; k < samples; ++k) {
    const double phi = 2.0 * M_PI * k / samples;
    const double cp = std::cos(phi), sp = std::sin(phi);
    const T p_cam[3] = {cx + l11 * cp, cy + l21 * cp + l22 * sp, T(1.0)};
    T px[2];
    if (!Model::project(params, p_cam, px)) return false;
    x[k] = px[0];
    y[k] = px[1];
  }
  const T x0 = x[0], y0 = y[0];
  for (int k = 0; k < samples; ++k) {
    x[k] -= x0;
    y[k] -= y0;
  }
  // The boundary is a smooth periodic curve: spectral differentiation (the periodic
  // differentiation matrix, entry w[(k - j) mod K]) and the trapezoid rule on Green's
  // integrals converge exponentially, where a polygon's sliver error falls only as 1/K^2.
  //   area = 1/2 closed-integral (x y' - y x'),  first moments = 1/3 closed-integral (x, y) (x y' - y x').
  double w[kMaxSamples];
  w[0] = 0.0;
  for (int m = 1; m < samples; ++m) w[m] = 0.5 * ((m % 2) ? -1.0 : 1.0) / std::tan(M_PI * m / samples);
  T area(0.0), mx(0.0), my(0.0);
  for (int k = 0; k < samples; ++k) {
    T dx(0.0), dy(0.0);
    for (int j = 0; j < samples; ++j) {
      if (j == k) continue;
      const double wk = w[(k - j + samples) % samples];
      dx += wk * x[j];
      dy += wk * y[j];
    }
    const T c = x[k] * dy - y[k] * dx;
    area += c;
    mx += x[k] * c;
    my += y[k] * c;
  }
  using std::abs;
  if (!(abs(area) > T(1e-12))) return false;
  uv[0] = x0 + T(2.0 / 3.0) * mx / area;
  uv[1] = y0 + T(2.0 / 3.0) * my / area;
  return true;
}

}  // namespace circlecal::calib
