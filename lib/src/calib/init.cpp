#include "calib/init.hpp"

#include <Eigen/SVD>
#include <cmath>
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

}  // namespace circlecal::calib
