#pragma once
// Lens models as templated structs (usable with double and ceres::Jet).
//
// Each model has a fixed parameter count and order; the intrinsics always start
// fx fy cx cy, then the distortion coefficients in OpenCV's distCoeffs order, which is
// also mrcal's LENSMODEL_OPENCVn order (docs/conventions.md):
//   pinhole   fx fy cx cy
//   opencv4   fx fy cx cy k1 k2 p1 p2
//   opencv5   fx fy cx cy k1 k2 p1 p2 k3
//   opencv8   fx fy cx cy k1 k2 p1 p2 k3 k4 k5 k6
//   fisheye4  fx fy cx cy k1 k2 k3 k4      (cv::fisheye, equidistant Kannala-Brandt)
// project() maps a point in the camera frame (metres, +z forward) to pixels and returns
// false for points at or behind the camera.

#include <cmath>

namespace circlecal {

namespace detail {
template <typename T>
T sqrt_safe(const T& x) {
  using std::sqrt;
  return sqrt(x);
}
}  // namespace detail

// Applies the OpenCV radial-tangential (and rational) distortion to a normalised point.
// k has 8 entries: k1 k2 p1 p2 k3 k4 k5 k6 (missing ones are zero).
template <typename T>
void distort_opencv(const T* k, int num_dist, const T& x, const T& y, T* xd, T* yd) {
  const T zero(0.0);
  const T k1 = num_dist > 0 ? k[0] : zero;
  const T k2 = num_dist > 1 ? k[1] : zero;
  const T p1 = num_dist > 2 ? k[2] : zero;
  const T p2 = num_dist > 3 ? k[3] : zero;
  const T k3 = num_dist > 4 ? k[4] : zero;
  const T k4 = num_dist > 5 ? k[5] : zero;
  const T k5 = num_dist > 6 ? k[6] : zero;
  const T k6 = num_dist > 7 ? k[7] : zero;
  const T r2 = x * x + y * y;
  const T r4 = r2 * r2;
  const T r6 = r4 * r2;
  const T radial = (T(1.0) + k1 * r2 + k2 * r4 + k3 * r6) / (T(1.0) + k4 * r2 + k5 * r4 + k6 * r6);
  *xd = x * radial + T(2.0) * p1 * x * y + p2 * (r2 + T(2.0) * x * x);
  *yd = y * radial + p1 * (r2 + T(2.0) * y * y) + T(2.0) * p2 * x * y;
}

template <int NumDist>
struct OpenCVModel {
  static constexpr int kNumDistortion = NumDist;
  static constexpr int kNumParams = 4 + NumDist;

  template <typename T>
  static bool project(const T* params, const T* p_cam, T* uv) {
    if (!(p_cam[2] > T(0.0))) return false;
    const T x = p_cam[0] / p_cam[2];
    const T y = p_cam[1] / p_cam[2];
    T xd = x, yd = y;
    if (NumDist > 0) distort_opencv(params + 4, NumDist, x, y, &xd, &yd);
    uv[0] = params[0] * xd + params[2];
    uv[1] = params[1] * yd + params[3];
    return true;
  }
};

using PinholeModel = OpenCVModel<0>;
using OpenCV4Model = OpenCVModel<4>;
using OpenCV5Model = OpenCVModel<5>;
using OpenCV8Model = OpenCVModel<8>;

// cv::fisheye: theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8).
struct Fisheye4Model {
  static constexpr int kNumDistortion = 4;
  static constexpr int kNumParams = 8;

  template <typename T>
  static bool project(const T* params, const T* p_cam, T* uv) {
    using std::atan2;
    if (!(p_cam[2] > T(0.0))) return false;
    const T x = p_cam[0] / p_cam[2];
    const T y = p_cam[1] / p_cam[2];
    const T r2 = x * x + y * y;
    T scale(1.0);
    if (r2 > T(1e-24)) {
      const T r = detail::sqrt_safe(r2);
      const T theta = atan2(r, T(1.0));
      const T t2 = theta * theta;
      const T t4 = t2 * t2;
      const T theta_d =
          theta * (T(1.0) + params[4] * t2 + params[5] * t4 + params[6] * t4 * t2 + params[7] * t4 * t4);
      scale = theta_d / r;
    }
    uv[0] = params[0] * x * scale + params[2];
    uv[1] = params[1] * y * scale + params[3];
    return true;
  }
};

}  // namespace circlecal
