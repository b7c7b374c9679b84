#include "calib/init.hpp"

#include <circlecal/camera_models.hpp>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

namespace circlecal::calib {

double collinearity(const std::vector<Eigen::Vector2d>& points) {
  if (points.size() < 3) return 0.0;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const auto& p : points) scatter += (p - mean) * (p - mean).transpose();
  Eigen::JacobiSVD<Eigen::Matrix2d> svd(scatter);
  const Eigen::Vector2d s = svd.singularValues();
  if (!(s(0) > 0.0)) return 0.0;
  return std::sqrt(s(1) / s(0));
}

FocalInit zhang_focal(const std::vector<Eigen::Matrix3d>& board_to_image, double cx, double cy, double image_scale) {
  FocalInit out;
  Eigen::Matrix3d normalise;
  normalise << 1.0 / image_scale, 0.0, -cx / image_scale, 0.0, 1.0 / image_scale, -cy / image_scale, 0.0, 0.0, 1.0;
  Eigen::MatrixXd a(2 * board_to_image.size(), 3);
  for (size_t v = 0; v < board_to_image.size(); ++v) {
    Eigen::Matrix3d g = normalise * board_to_image[v];
    g /= 0.5 * (g.col(0).norm() + g.col(1).norm());
    const Eigen::Vector3d g1 = g.col(0), g2 = g.col(1);
    a.row(2 * v) << g1(0) * g2(0), g1(1) * g2(1), g1(2) * g2(2);
    a.row(2 * v + 1) << g1(0) * g1(0) - g2(0) * g2(0), g1(1) * g1(1) - g2(1) * g2(1), g1(2) * g1(2) - g2(2) * g2(2);
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector3d s = svd.singularValues();
  out.conditioning = s(0) > 0.0 ? s(1) / s(0) : 0.0;
  // Below this the second-smallest direction is as free as the solution: a fronto-parallel
  // (or near) set, where the homographies only fix the aspect ratio, not the focal length.
  constexpr double kMinConditioning = 1e-3;
  if (out.conditioning < kMinConditioning) {
    out.message = "the views do not constrain the focal length (boards parallel to the image plane?); "
                  "Zhang conditioning " + std::to_string(out.conditioning);
    return out;
  }
  Eigen::Vector3d b = svd.matrixV().col(2);
  if (b(2) < 0.0) b = -b;
  if (!(b(0) > 0.0 && b(1) > 0.0 && b(2) > 0.0)) {
    out.message = "Zhang's closed form gave no positive focal length (degenerate views)";
    return out;
  }
  out.fx = image_scale * std::sqrt(b(2) / b(0));
  out.fy = image_scale * std::sqrt(b(2) / b(1));
  out.ok = std::isfinite(out.fx) && std::isfinite(out.fy);
  if (!out.ok) out.message = "Zhang's closed form gave a non-finite focal length";
  return out;
}

bool board_homography(const std::vector<Eigen::Vector3d>& object, const std::vector<Eigen::Vector2d>& image,
                      Eigen::Matrix3d* homography) {
  std::vector<cv::Point2d> src, dst;
  for (size_t i = 0; i < object.size(); ++i) {
    src.emplace_back(object[i].x(), object[i].y());
    dst.emplace_back(image[i].x(), image[i].y());
  }
  const cv::Mat h = cv::findHomography(src, dst, 0);
  if (h.empty()) return false;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) (*homography)(r, c) = h.at<double>(r, c);
  return homography->allFinite();
}

bool pnp_pose(const std::vector<Eigen::Vector3d>& object, const std::vector<Eigen::Vector2d>& image, double fx,
              double fy, double cx, double cy, Pose* cam_from_board) {
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  for (size_t i = 0; i < object.size(); ++i) {
    obj.emplace_back(object[i].x(), object[i].y(), object[i].z());
    img.emplace_back(image[i].x(), image[i].y());
  }
  const cv::Matx33d k(fx, 0, cx, 0, fy, cy, 0, 0, 1);
  cv::Mat rvec, tvec;
  bool ok = false;
  try {
    ok = cv::solvePnP(obj, img, k, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_IPPE);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) return false;
  for (int i = 0; i < 3; ++i) {
    cam_from_board->rotation_rad(i) = rvec.at<double>(i);
    cam_from_board->translation_m(i) = tvec.at<double>(i);
  }
  return cam_from_board->rotation_rad.allFinite() && cam_from_board->translation_m.allFinite() &&
         cam_from_board->translation_m.z() > 0.0;
}

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

using Views = std::vector<std::vector<Eigen::Vector2d>>;

// Observed pixels of an equidistant lens (r = f theta about (cx, cy)) mapped to the pinhole
// image of the same focal length (r = f tan theta). False when a point lies at or beyond
// 89 degrees off the axis, where a board point cannot be (it would be behind the camera).
bool undistort_equidistant(const Views& views, double f, double cx, double cy, Views* out) {
  constexpr double kMaxTheta = 89.0 * kPi / 180.0;
  out->assign(views.size(), {});
  for (size_t v = 0; v < views.size(); ++v) {
    (*out)[v].reserve(views[v].size());
    for (const auto& p : views[v]) {
      const Eigen::Vector2d d = (p - Eigen::Vector2d(cx, cy)) / f;
      const double theta = d.norm();
      if (theta >= kMaxTheta) return false;
      const double scale = theta > 1e-12 ? std::tan(theta) / theta : 1.0;
      (*out)[v].push_back(Eigen::Vector2d(cx, cy) + f * scale * d);
    }
  }
  return true;
}

bool pnp_all(const std::vector<Eigen::Vector3d>& object, const Views& views, double fx, double fy, double cx,
             double cy, std::vector<Pose>* poses) {
  poses->assign(views.size(), Pose{});
  for (size_t v = 0; v < views.size(); ++v)
    if (!pnp_pose(object, views[v], fx, fy, cx, cy, &(*poses)[v])) return false;
  return true;
}

bool zhang_on(const std::vector<Eigen::Vector3d>& object, const Views& views, double cx, double cy, double scale,
              FocalInit* focal) {
  std::vector<Eigen::Matrix3d> hs;
  for (const auto& pts : views) {
    Eigen::Matrix3d h;
    if (!board_homography(object, pts, &h)) return false;
    hs.push_back(h);
  }
  *focal = zhang_focal(hs, cx, cy, scale);
  return focal->ok;
}

// One trial focal length f: undistort, PnP with f, score through the equidistant lens.
struct Trial {
  double f = 0.0;
  double rms = kInf;
  std::vector<Pose> poses;
};

Trial try_focal(const std::vector<Eigen::Vector3d>& object, const Views& views, double f, double cx, double cy) {
  Trial t;
  t.f = f;
  Views undistorted;
  if (!(f > 0.0) || !undistort_equidistant(views, f, cx, cy, &undistorted)) return t;
  if (!pnp_all(object, undistorted, f, f, cx, cy, &t.poses)) return t;
  t.rms = equidistant_rms(object, views, f, f, cx, cy, t.poses);
  return t;
}

}  // namespace

double equidistant_rms(const std::vector<Eigen::Vector3d>& object, const Views& views, double fx, double fy, double cx,
                       double cy, const std::vector<Pose>& cam_from_board) {
  const double params[8] = {fx, fy, cx, cy, 0.0, 0.0, 0.0, 0.0};
  double sum_sq = 0.0;
  size_t n = 0;
  for (size_t v = 0; v < views.size(); ++v) {
    const Eigen::Matrix3d r = rotation_matrix(cam_from_board[v].rotation_rad);
    for (size_t i = 0; i < object.size(); ++i) {
      const Eigen::Vector3d pc = r * object[i] + cam_from_board[v].translation_m;
      double uv[2];
      if (!Fisheye4Model::project(params, pc.data(), uv)) return kInf;
      sum_sq += (Eigen::Vector2d(uv[0], uv[1]) - views[v][i]).squaredNorm();
      ++n;
    }
  }
  return n > 0 ? std::sqrt(sum_sq / n) : kInf;
}

StartValues pinhole_start(const std::vector<Eigen::Vector3d>& object, const Views& views, double cx, double cy,
                          double image_scale) {
  StartValues s;
  FocalInit focal;
  if (!zhang_on(object, views, cx, cy, image_scale, &focal)) {
    s.message = focal.message.empty() ? "no homography" : focal.message;
    return s;
  }
  s.fx = focal.fx;
  s.fy = focal.fy;
  if (!pnp_all(object, views, s.fx, s.fy, cx, cy, &s.cam_from_board)) {
    s.message = "PnP failed";
    return s;
  }
  const double params[4] = {s.fx, s.fy, cx, cy};
  double sum_sq = 0.0;
  size_t n = 0;
  for (size_t v = 0; v < views.size(); ++v)
    for (size_t i = 0; i < object.size(); ++i) {
      const Eigen::Vector3d pc = transform(s.cam_from_board[v], object[i]);
      double uv[2];
      if (!PinholeModel::project(params, pc.data(), uv)) {
        sum_sq = kInf;
        break;
      }
      sum_sq += (Eigen::Vector2d(uv[0], uv[1]) - views[v][i]).squaredNorm();
      ++n;
    }
  s.rms_px = n > 0 ? std::sqrt(sum_sq / n) : kInf;
  s.ok = true;
  return s;
}

StartValues fisheye_start(const std::vector<Eigen::Vector3d>& object, const Views& views, double cx, double cy,
                          int width, int height) {
  StartValues s;
  const double half_diagonal = 0.5 * std::hypot(width, height);
  const double scale = std::max(width, height);
  // The search runs on at most 8 views spread over the set (each trial is a PnP per view);
  // the poses of all views come from the chosen f at the end.
  constexpr size_t kSearchViews = 8;
  Views search;
  if (views.size() <= kSearchViews) {
    search = views;
  } else {
    for (size_t k = 0; k < kSearchViews; ++k) search.push_back(views[k * (views.size() - 1) / (kSearchViews - 1)]);
  }
  Trial best;
  auto consider = [&](const Trial& t) {
    if (t.rms < best.rms) best = t;
  };
  // Candidates: f = half diagonal / half field of view, for diagonal fields of view of 40..250
  // degrees, each scored. From the best, Zhang on the undistorted points proposes a better f;
  // follow it to a fixed point (a few steps; homographies cost more than PnP), scoring every
  // f visited.
  for (double fov_deg = 40.0; fov_deg <= 250.0; fov_deg += 15.0)
    consider(try_focal(object, search, half_diagonal / (0.5 * fov_deg * kPi / 180.0), cx, cy));
  if (std::isfinite(best.rms)) {
    double f = best.f;
    for (int step = 0; step < 4; ++step) {
      Views undistorted;
      FocalInit focal;
      if (!undistort_equidistant(search, f, cx, cy, &undistorted) ||
          !zhang_on(object, undistorted, cx, cy, scale, &focal))
        break;
      const double next = std::sqrt(focal.fx * focal.fy);
      if (!(next > 0.0) || std::abs(next - f) < 1e-3 * f) break;
      f = next;
      consider(try_focal(object, search, f, cx, cy));
    }
  }
  if (!std::isfinite(best.rms)) {
    s.message = "fisheye start: no equidistant focal length puts every point in front of the camera";
    return s;
  }
  // Golden-section search on log f about the best trial (the score is smooth near it).
  double lo = std::log(best.f / 1.25), hi = std::log(best.f * 1.25);
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double a = hi - g * (hi - lo), b = lo + g * (hi - lo);
  Trial ta = try_focal(object, search, std::exp(a), cx, cy), tb = try_focal(object, search, std::exp(b), cx, cy);
  // To 0.2% in f: Ceres takes it from there.
  for (int it = 0; it < 30 && hi - lo > 2e-3; ++it) {
    if (ta.rms < tb.rms) {
      hi = b;
      b = a;
      tb = ta;
      a = hi - g * (hi - lo);
      ta = try_focal(object, search, std::exp(a), cx, cy);
    } else {
      lo = a;
      a = b;
      ta = tb;
      b = lo + g * (hi - lo);
      tb = try_focal(object, search, std::exp(b), cx, cy);
    }
  }
  consider(ta);
  consider(tb);
  // A set the focal length is not constrained by (boards parallel to the image plane) is
  // reported as such, as the pinhole path does: Zhang's conditioning at the chosen f.
  {
    Views undistorted;
    FocalInit focal;
    if (undistort_equidistant(views, best.f, cx, cy, &undistorted) &&
        !zhang_on(object, undistorted, cx, cy, scale, &focal) && focal.conditioning < 1e-3 &&
        !focal.message.empty()) {
      s.message = focal.message;
      return s;
    }
  }
  if (search.size() < views.size()) {
    const Trial all = try_focal(object, views, best.f, cx, cy);
    if (!std::isfinite(all.rms)) {
      s.message = "fisheye start: PnP failed on some view at the chosen focal length";
      return s;
    }
    best = all;
  }
  s.fx = s.fy = best.f;
  s.cam_from_board = best.poses;
  s.rms_px = best.rms;
  s.ok = true;
  return s;
}

}  // namespace circlecal::calib
