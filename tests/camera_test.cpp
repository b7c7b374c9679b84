// Lens models: projection agrees with OpenCV and with libmrcal for the same parameters.
#include <circlecal/camera.hpp>

extern "C" {
#include <mrcal/mrcal.h>
}

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include <random>

using namespace circlecal;

namespace {

// Agreement across implementations: both evaluate the same closed form in double, so only
// rounding differs (~1e-12 px at 1000 px); 1e-9 px is the contract.
constexpr double kAgreementPx = 1e-9;

CameraIntrinsics camera_for(CameraModel model) {
  CameraIntrinsics c;
  c.model = model;
  c.width = 1280;
  c.height = 1024;
  c.params = {1100.0, 1105.0, 641.3, 509.8};
  const std::vector<double> dist = model == CameraModel::fisheye4
                                       ? std::vector<double>{0.05, -0.01, 0.003, -0.0005}
                                       : std::vector<double>{-0.28, 0.11, 0.0012, -0.0007, -0.02, 0.01, -0.005, 0.002};
  for (int i = 4; i < num_params(model); ++i) c.params.push_back(dist[static_cast<std::size_t>(i - 4)]);
  return c;
}

// Camera-frame points whose projections cover the whole image.
std::vector<Eigen::Vector3d> points_over_image() {
  std::vector<Eigen::Vector3d> pts;
  for (double x = -0.55; x <= 0.55; x += 0.05)
    for (double y = -0.45; y <= 0.45; y += 0.05) pts.emplace_back(x * 2.0, y * 2.0, 2.0);
  return pts;
}

}  // namespace

TEST(CameraModels, ProjectionMatchesOpenCV) {
  for (CameraModel model : {CameraModel::pinhole, CameraModel::opencv4, CameraModel::opencv5, CameraModel::opencv8}) {
    const CameraIntrinsics cam = camera_for(model);
    const cv::Mat K = (cv::Mat_<double>(3, 3) << cam.params[0], 0, cam.params[2], 0, cam.params[1], cam.params[3],
                       0, 0, 1);
    const cv::Mat dist(1, num_params(model) - 4, CV_64F, const_cast<double*>(cam.params.data()) + 4);
    std::vector<cv::Point3d> obj;
    for (const auto& p : points_over_image()) obj.emplace_back(p.x(), p.y(), p.z());
    std::vector<cv::Point2d> ref;
    cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, model == CameraModel::pinhole ? cv::Mat() : dist,
                      ref);
    const auto pts = points_over_image();
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const auto uv = project(cam, pts[i]);
      ASSERT_TRUE(uv.has_value());
      EXPECT_NEAR(uv->x(), ref[i].x, kAgreementPx) << to_string(model);
      EXPECT_NEAR(uv->y(), ref[i].y, kAgreementPx) << to_string(model);
    }
  }
}

TEST(CameraModels, FisheyeMatchesCvFisheye) {
  const CameraIntrinsics cam = camera_for(CameraModel::fisheye4);
  const cv::Matx33d K(cam.params[0], 0, cam.params[2], 0, cam.params[1], cam.params[3], 0, 0, 1);
  const cv::Vec4d D(cam.params[4], cam.params[5], cam.params[6], cam.params[7]);
  std::vector<cv::Point3d> obj;
  for (const auto& p : points_over_image()) obj.emplace_back(p.x(), p.y(), p.z());
  std::vector<cv::Point2d> ref;
  cv::fisheye::projectPoints(obj, ref, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D);
  const auto pts = points_over_image();
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const auto uv = project(cam, pts[i]);
    ASSERT_TRUE(uv.has_value());
    EXPECT_NEAR(uv->x(), ref[i].x, kAgreementPx);
    EXPECT_NEAR(uv->y(), ref[i].y, kAgreementPx);
  }
}

TEST(CameraModels, ProjectionMatchesMrcal) {
  const std::pair<CameraModel, mrcal_lensmodel_type_t> pairs[] = {
      {CameraModel::pinhole, MRCAL_LENSMODEL_PINHOLE},
      {CameraModel::opencv4, MRCAL_LENSMODEL_OPENCV4},
      {CameraModel::opencv5, MRCAL_LENSMODEL_OPENCV5},
      {CameraModel::opencv8, MRCAL_LENSMODEL_OPENCV8}};
  for (const auto& [model, mrcal_type] : pairs) {
    const CameraIntrinsics cam = camera_for(model);
    mrcal_lensmodel_t lensmodel{};
    lensmodel.type = mrcal_type;
    const auto pts = points_over_image();
    std::vector<mrcal_point3_t> p(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) p[i] = {{pts[i].x(), pts[i].y(), pts[i].z()}};
    std::vector<mrcal_point2_t> q(pts.size());
    ASSERT_TRUE(mrcal_project(q.data(), nullptr, nullptr, p.data(), static_cast<int>(p.size()), &lensmodel,
                              cam.params.data()));
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const auto uv = project(cam, pts[i]);
      ASSERT_TRUE(uv.has_value());
      EXPECT_NEAR(uv->x(), q[i].x, kAgreementPx) << to_string(model);
      EXPECT_NEAR(uv->y(), q[i].y, kAgreementPx) << to_string(model);
    }
  }
}

TEST(CameraModels, BehindCameraIsRejected) {
  const CameraIntrinsics cam = camera_for(CameraModel::opencv5);
  EXPECT_FALSE(project(cam, {0.1, 0.1, -1.0}).has_value());
  EXPECT_FALSE(project(cam, {0.1, 0.1, 0.0}).has_value());
}

TEST(CameraModels, ValidityNamesTheProblem) {
  CameraIntrinsics cam = camera_for(CameraModel::opencv5);
  std::string why;
  EXPECT_TRUE(cam.IsValid(&why)) << why;
  cam.params.pop_back();
  EXPECT_FALSE(cam.IsValid(&why));
  EXPECT_NE(why.find("9 parameters"), std::string::npos) << why;
}
