#pragma once
// The reprojection residual, templated on the lens model (camera_models.hpp).

#include "calib/circle_image.hpp"

#include <circlecal/camera.hpp>
#include <circlecal/camera_models.hpp>

#include <ceres/rotation.h>

#include <Eigen/Core>
#include <utility>

namespace circlecal::calib {

// The model's parameters from the intrinsics block; when aspect_ratio > 0, fy is replaced
// by fx * aspect_ratio (fix_aspect_ratio).
template <typename Model, typename T>
void model_params(const T* intrinsics, double aspect_ratio, T* params) {
  for (int i = 0; i < Model::kNumParams; ++i) params[i] = intrinsics[i];
  if (aspect_ratio > 0.0) params[1] = params[0] * aspect_ratio;
}

// residual = project(intrinsics, R(pose[0..2]) * X + pose[3..5]) - observed, pixels.
template <typename Model>
struct ReprojectionCost {
  static constexpr int kNumParams = Model::kNumParams;

  ReprojectionCost(const Eigen::Vector2d& observed_px, const Eigen::Vector3d& p_board, double aspect_ratio)
      : observed_px_(observed_px), p_board_(p_board), aspect_ratio_(aspect_ratio) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* cam_from_board, T* residual) const {
    const T p_board[3] = {T(p_board_.x()), T(p_board_.y()), T(p_board_.z())};
    T p_cam[3];
    ceres::AngleAxisRotatePoint(cam_from_board, p_board, p_cam);
    for (int i = 0; i < 3; ++i) p_cam[i] += cam_from_board[3 + i];
    T params[kNumParams];
    model_params<Model>(intrinsics, aspect_ratio_, params);
    T uv[2];
    if (!Model::project(params, p_cam, uv)) return false;
    residual[0] = uv[0] - observed_px_.x();
    residual[1] = uv[1] - observed_px_.y();
    return true;
  }

  Eigen::Vector2d observed_px_;
  Eigen::Vector3d p_board_;
  double aspect_ratio_;
};

// The bias model's residual (circlecal/circle_image.hpp): residual = predicted measured
// centre of the circle (radius_m, centred at p_board) - observed, pixels.
template <typename Model>
struct CircleCentreCost {
  static constexpr int kNumParams = Model::kNumParams;

  CircleCentreCost(const Eigen::Vector2d& observed_px, const Eigen::Vector3d& p_board, double radius_m,
                   double aspect_ratio, int samples)
      : observed_px_(observed_px), p_board_(p_board), radius_m_(radius_m), aspect_ratio_(aspect_ratio),
        samples_(samples) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* cam_from_board, T* residual) const {
    T params[kNumParams];
    model_params<Model>(intrinsics, aspect_ratio_, params);
    T uv[2];
    if (!predicted_circle_centre<Model>(params, cam_from_board, p_board_.x(), p_board_.y(), radius_m_, samples_, uv))
      return false;
    residual[0] = uv[0] - observed_px_.x();
    residual[1] = uv[1] - observed_px_.y();
    return true;
  }

  Eigen::Vector2d observed_px_;
  Eigen::Vector3d p_board_;
  double radius_m_;
  double aspect_ratio_;
  int samples_;
};

// mrcal's calobject_warp: the board bends out of its plane by
//   dz(x, y) = warp[0] * (1 - u^2) + warp[1] * (1 - v^2)   (metres, along the board's z),
// u, v = the point's x, y scaled to [-1, 1] over the board's extent (two parabolic
// cylinders, zero at the edges). Applied to any cost above by moving the board frame by dz
// along its own z axis at this point: p_cam = R (x, y, dz) + t = R (x, y, 0) + (t + R e_z dz),
// so that the bias model's circle sits, flat, at the warped height.
template <typename Inner>
struct WarpedCost {
  static constexpr int kNumParams = Inner::kNumParams;

  WarpedCost(Inner* inner, double u, double v) : inner_(inner), u_(u), v_(v) {}
  ~WarpedCost() { delete inner_; }
  WarpedCost(const WarpedCost&) = delete;
  WarpedCost& operator=(const WarpedCost&) = delete;

  template <typename T>
  bool operator()(const T* intrinsics, const T* cam_from_board, const T* warp, T* residual) const {
    const T dz = warp[0] * T(1.0 - u_ * u_) + warp[1] * T(1.0 - v_ * v_);
    const T ez[3] = {T(0.0), T(0.0), dz};
    T shift[3];
    ceres::AngleAxisRotatePoint(cam_from_board, ez, shift);
    T pose[6];
    for (int i = 0; i < 3; ++i) {
      pose[i] = cam_from_board[i];
      pose[3 + i] = cam_from_board[3 + i] + shift[i];
    }
    return (*inner_)(intrinsics, pose, residual);
  }

  Inner* inner_;
  double u_, v_;
};

// a_from_c = a_from_b * b_from_c for angle-axis + translation poses (6 values each).
template <typename T>
void compose_poses(const T* a_from_b, const T* b_from_c, T* a_from_c) {
  T qa[4], qb[4], q[4];
  ceres::AngleAxisToQuaternion(a_from_b, qa);
  ceres::AngleAxisToQuaternion(b_from_c, qb);
  ceres::QuaternionProduct(qa, qb, q);
  ceres::QuaternionToAngleAxis(q, a_from_c);
  ceres::AngleAxisRotatePoint(a_from_b, b_from_c + 3, a_from_c + 3);
  for (int i = 0; i < 3; ++i) a_from_c[3 + i] += a_from_b[3 + i];
}

// A rig's camera c > 0: any cost above with its cam_from_board block replaced by two,
// cam_from_ref and ref_from_board (the rest, e.g. the warp block, passed on).
template <typename Inner>
struct ComposedPoseCost {
  static constexpr int kNumParams = Inner::kNumParams;

  explicit ComposedPoseCost(Inner* inner) : inner_(inner) {}
  ~ComposedPoseCost() { delete inner_; }
  ComposedPoseCost(const ComposedPoseCost&) = delete;
  ComposedPoseCost& operator=(const ComposedPoseCost&) = delete;

  template <typename T, typename... Rest>
  bool operator()(const T* intrinsics, const T* cam_from_ref, const T* ref_from_board, Rest... rest) const {
    T pose[6];
    compose_poses(cam_from_ref, ref_from_board, pose);
    return (*inner_)(intrinsics, pose, rest...);
  }

  Inner* inner_;
};

}  // namespace circlecal::calib
