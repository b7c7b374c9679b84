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
// false for points at or behind the camera; unprojection is project()'s numerical inverse
// (projection_diff.hpp's unproject), the same for every model.
//
// Each struct is its model's table row: kModel, kName (config, CLI, truth.json), kMrcalName
// (nullptr: mrcal has no exact equivalent), kRosModel (camera_info distortion_model),
// kNumParams and kParamNames, kFixK3Param (the parameter CalibrationOptions::fix_k3 holds,
// OpenCV's CALIB_FIX_K3; -1: none) and project(). LensModels lists them; camera.hpp's
// lens_model_info() is the same table at run time. Adding a model = a struct + one entry
// in LensModels (+ the enum value).

#include <cmath>
#include <utility>

namespace circlecal {

enum class CameraModel { pinhole, opencv4, opencv5, opencv8, fisheye4 };

// The OpenCV models' parameter names: each model's are the first kNumParams of these.
inline constexpr const char* kOpenCVParamNames[] = {"fx", "fy", "cx", "cy", "k1", "k2",
                                                    "p1", "p2", "k3", "k4", "k5", "k6"};
inline constexpr const char* kFisheye4ParamNames[] = {"fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"};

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
  static_assert(NumDist == 0 || NumDist == 4 || NumDist == 5 || NumDist == 8, "OpenCV has 0, 4, 5 or 8 coefficients");
  static constexpr int kNumParams = 4 + NumDist;
  static constexpr CameraModel kModel = NumDist == 0   ? CameraModel::pinhole
                                        : NumDist == 4 ? CameraModel::opencv4
                                        : NumDist == 5 ? CameraModel::opencv5
                                                       : CameraModel::opencv8;
  static constexpr const char* kName = NumDist == 0 ? "pinhole" : NumDist == 4 ? "opencv4" : NumDist == 5 ? "opencv5" : "opencv8";
  static constexpr const char* kMrcalName = NumDist == 0   ? "LENSMODEL_PINHOLE"
                                            : NumDist == 4 ? "LENSMODEL_OPENCV4"
                                            : NumDist == 5 ? "LENSMODEL_OPENCV5"
                                                           : "LENSMODEL_OPENCV8";
  static constexpr const char* kRosModel = NumDist == 8 ? "rational_polynomial" : "plumb_bob";
  static constexpr const char* const* kParamNames = kOpenCVParamNames;
  static constexpr int kFixK3Param = NumDist >= 5 ? 8 : -1;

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
  static constexpr int kNumParams = 8;
  static constexpr CameraModel kModel = CameraModel::fisheye4;
  static constexpr const char* kName = "fisheye4";
  static constexpr const char* kMrcalName = nullptr;  // mrcal has no exact equivalent
  static constexpr const char* kRosModel = "equidistant";
  static constexpr const char* const* kParamNames = kFisheye4ParamNames;
  static constexpr int kFixK3Param = -1;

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

template <typename... Models>
struct ModelList {};

// Every model, in CameraModel's order.
using LensModels = ModelList<PinholeModel, OpenCV4Model, OpenCV5Model, OpenCV8Model, Fisheye4Model>;

namespace detail {
template <typename F, typename First, typename... Rest>
decltype(auto) dispatch_model(CameraModel model, F&& f, ModelList<First, Rest...>) {
  if constexpr (sizeof...(Rest) == 0) {
    return std::forward<F>(f)(First{});  // the last model (an out-of-range value lands here)
  } else {
    if (model == First::kModel) return std::forward<F>(f)(First{});
    return dispatch_model(model, std::forward<F>(f), ModelList<Rest...>{});
  }
}
}  // namespace detail

// The one run-time dispatch on the model: calls f(Model{}) with the model's struct.
template <typename F>
decltype(auto) with_model(CameraModel model, F&& f) {
  return detail::dispatch_model(model, std::forward<F>(f), LensModels{});
}

}  // namespace circlecal
