// rig_bench: the stereo rig calibration (calibrate_rig, circlecal/rig.hpp) against ground
// truth and cv::stereoCalibrate, on images rendered by the exact renderer.
//
// Each scene is a two-camera rig (camera 1 beside camera 0, turned a few degrees; each
// camera its own lens, the second with light dots on dark: a thermal-like polarity). Board
// poses are sampled for camera 0; each camera sees the board through
// cam_from_ref * ref_from_board and renders it; our default locator (detect_grid) finds the
// centres. A camera that does not see the whole grid at an instant leaves that instant out.
// Solves, on the same located centres:
//   floor:  calibrate_rig on the TRUE projected centres plus Gaussian noise of the locator's
//           measured noise (its RMS error against the true region centroids), bias model
//           off: the best any pipeline could do with this locator's noise; RMS over 5 draws;
//   model:  calibrate_rig, bias model on (the default);
//   none:   calibrate_rig, bias model off;
//   opencv: cv::calibrateCamera per camera, then cv::stereoCalibrate with
//           CALIB_FIX_INTRINSIC (OpenCV's usual pipeline; it assumes projected centres),
//           on the instants both cameras saw.
// Ours weights each camera by its noise (RigOptions::weight_by_camera_noise) except in the
// agreement, which needs OpenCV's unweighted problem.
// Reported: the extrinsic errors against the truth (rotation in degrees, translation in
// mm), each camera's projection error against its true camera over its observed region
// (projection_diff.hpp, implied rotation fitted), and the targets' ratios. Agreement:
// with the bias model off, our joint solve and cv::stereoCalibrate with
// CALIB_USE_INTRINSIC_GUESS (the same problem: both cameras' intrinsics, R, T and the board
// poses, on the same float-rounded points of the shared instants) differ by how many of our
// sigmas.
// Every figure is the RMS over --seeds independent rigs (poses, image noise, noise draws).
// Usage: rig_bench [--out docs/rig_benchmark.md] [--instants N] [--seeds N] [--only LABEL-PART]

#include <circlecal/grid_detect.hpp>
#include <circlecal/projection_diff.hpp>
#include <circlecal/rig.hpp>
#include <circlecal/synth.hpp>

#include "bench_util.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <Eigen/Geometry>

#include <cfloat>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace {

using namespace circlecal;
using bench::fmt;

struct Scene {
  std::string label;
  CameraIntrinsics camera[2];
  Pose cam1_from_ref;
  GridSpec grid;
  double max_tilt_deg, min_fill, max_fill;
  double snr_db = 45.0, blur_sigma_px = 0.6;
  PhotometricOptions photometric;  // uneven light etc. (synth.hpp); off by default
};

CameraIntrinsics opencv5(int w, int h, double f, double k1, double k2) {
  return {CameraModel::opencv5, w, h, {f, f * 1.001, 0.5 * (w - 1) + 3.0, 0.5 * (h - 1) - 2.0, k1, k2, 0.0005, -0.0003, 0.0}};
}

// Camera 1 at `centre_m` in camera 0's frame, turned by yaw_deg about y.
Pose mounted(const Eigen::Vector3d& centre_m, double yaw_deg) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::AngleAxisd aa(r);
  return {aa.angle() * aa.axis(), -r * centre_m};
}

GridSpec asymmetric(int cols, int rows, double spacing_m, double radius_m) {
  return {GridKind::asymmetric, cols, rows, spacing_m, radius_m};
}

struct Measured {
  // Per camera, per instant: located centres, true projected centres (empty: not seen).
  std::vector<ViewObservation> located[2], projected[2];
  std::vector<Eigen::Vector2d> region[2];  // located points: the observed region
  double locator_rms_px = 0.0;             // located vs true region centroid, RMS of |error|
  double bias_rms_px = 0.0;                // true centroid vs projected centre, RMS
  int rendered = 0, found[2] = {0, 0}, shared = 0;
};

Measured render_and_detect(const Scene& s, int instants, std::uint64_t seed) {
  PoseSamplingOptions po = bench::scene_poses(s, instants, seed);
  po.border_margin_px = 80.0;
  const std::vector<Pose> ref_from_board = sample_board_poses(s.camera[0], s.grid, po);
  const GridLocators locators = make_grid_locators("");
  GridDetectOptions det;
  det.candidates.polarity = Polarity::automatic;
  Measured m;
  double loc_sq = 0.0, bias_sq = 0.0;
  int n = 0;
  for (size_t i = 0; i < ref_from_board.size(); ++i) {
    bool both = true;
    for (int c = 0; c < 2; ++c) {
      ViewRenderOptions ro;
      ro.blur_sigma_px = s.blur_sigma_px;
      ro.noise.snr_db = s.snr_db;
      ro.noise.seed = seed * 7919 + 2 * i + c;
      ro.photometric = s.photometric;
      if (c == 1) std::swap(ro.dot_grey, ro.board_grey);  // light dots on dark
      const Pose cam_from_board = c == 0 ? ref_from_board[i] : compose(s.cam1_from_ref, ref_from_board[i]);
      const RenderedView v = render_grid_view(s.camera[c], cam_from_board, s.grid, ro);
      ++m.rendered;
      bool seen = !v.dots.empty();
      for (const RenderedDot& d : v.dots) seen = seen && d.in_frame;
      GridObservation obs;
      if (seen) obs = detect_grid(v.image, s.grid, det, *locators.locator, locators.fallback.get());
      // An asymmetric grid with an odd number of rows has no symmetry: the canonical order
      // is the board's. A point more than 2 px from its true centroid means a misordered view.
      bool ok = seen && obs.found();
      for (size_t k = 0; ok && k < v.dots.size(); ++k) ok = (obs.points_px[k] - v.dots[k].region_centroid_px).norm() < 2.0;
      ViewObservation loc, proj;
      if (ok) {
        ++m.found[c];
        for (size_t k = 0; k < v.dots.size(); ++k) {
          loc_sq += (obs.points_px[k] - v.dots[k].region_centroid_px).squaredNorm();
          bias_sq += (v.dots[k].region_centroid_px - v.dots[k].projected_center_px).squaredNorm();
          ++n;
          // Float-rounded, as OpenCV sees them: every solve gets the same points.
          loc.points_px.emplace_back(static_cast<float>(obs.points_px[k].x()), static_cast<float>(obs.points_px[k].y()));
          proj.points_px.push_back(v.dots[k].projected_center_px);
          m.region[c].push_back(obs.points_px[k]);
        }
      }
      both = both && ok;
      m.located[c].push_back(loc);
      m.projected[c].push_back(proj);
    }
    m.shared += both ? 1 : 0;
  }
  m.locator_rms_px = n ? std::sqrt(loc_sq / n) : 0.0;
  m.bias_rms_px = n ? std::sqrt(bias_sq / n) : 0.0;
  return m;
}

struct Errors {
  bool ok = false;
  double rot_deg = 0.0, trans_mm = 0.0, proj_px[2] = {0.0, 0.0};
};

Errors errors_of(const Scene& s, const Measured& m, const Pose& cam1_from_ref, const CameraIntrinsics est[2]) {
  Errors e;
  e.ok = true;
  const Eigen::Matrix3d d = rotation_matrix(cam1_from_ref.rotation_rad) * rotation_matrix(s.cam1_from_ref.rotation_rad).transpose();
  e.rot_deg = Eigen::AngleAxisd(d).angle() * 180.0 / M_PI;
  e.trans_mm = 1e3 * (cam1_from_ref.translation_m - s.cam1_from_ref.translation_m).norm();
  for (int c = 0; c < 2; ++c) e.proj_px[c] = projection_difference(est[c], s.camera[c], m.region[c]).rms_px;
  return e;
}

std::vector<RigCameraInput> rig_inputs(const Scene& s, const std::vector<ViewObservation> views[2]) {
  std::vector<RigCameraInput> in(2);
  for (int c = 0; c < 2; ++c) {
    in[c].name = c == 0 ? "left" : "right";
    in[c].width = s.camera[c].width;
    in[c].height = s.camera[c].height;
    in[c].options.model = CameraModel::opencv5;
    in[c].views = views[c];
  }
  return in;
}

// known: every camera's intrinsics held there, only the poses solved (what
// stereoCalibrate(CALIB_FIX_INTRINSIC) solves).
RigResult solve_rig(const Scene& s, const std::vector<ViewObservation> views[2], BiasCorrection bias,
                    bool weight_by_camera_noise = true, const CameraIntrinsics* known = nullptr) {
  RigOptions o;
  o.solve.bias = bias;
  o.weight_by_camera_noise = weight_by_camera_noise;
  std::vector<RigCameraInput> in = rig_inputs(s, views);
  for (int c = 0; known && c < 2; ++c) {
    in[c].start_params = known[c].params;
    for (int k = 0; k < num_params(in[c].options.model); ++k) in[c].options.fixed_params.push_back(k);
  }
  return calibrate_rig(in, s.grid, o);
}

Errors rig_errors(const Scene& s, const Measured& m, const RigResult& r) {
  if (!r.ok()) return {};
  const CameraIntrinsics est[2] = {r.cameras[0].calibration.intrinsics, r.cameras[1].calibration.intrinsics};
  return errors_of(s, m, r.cameras[1].cam_from_ref, est);
}

struct OpenCVRig {
  bool ok = false;
  CameraIntrinsics camera[2];
  Pose cam1_from_ref;
};

// calibrateCamera per camera (or the intrinsics `given`), then stereoCalibrate with `flags`
// (CALIB_FIX_INTRINSIC: the usual pipeline; CALIB_USE_INTRINSIC_GUESS: the joint problem), on
// the shared instants.
OpenCVRig opencv_rig(const Scene& s, const Measured& m, int flags, const CameraIntrinsics* given = nullptr) {
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image[2];
  std::vector<cv::Point3f> o;
  for (const auto& p : grid_object_points(s.grid)) o.emplace_back(p.x(), p.y(), p.z());
  for (size_t i = 0; i < m.located[0].size(); ++i) {
    if (m.located[0][i].points_px.empty() || m.located[1][i].points_px.empty()) continue;
    object.push_back(o);
    for (int c = 0; c < 2; ++c) {
      std::vector<cv::Point2f> pts;
      for (const auto& p : m.located[c][i].points_px) pts.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
      image[c].push_back(pts);
    }
  }
  OpenCVRig out;
  if (object.size() < 3) return out;
  const cv::TermCriteria crit(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 300, DBL_EPSILON);
  cv::Mat k[2], d[2];
  for (int c = 0; c < 2; ++c) {
    if (given) {
      const std::vector<double>& q = given[c].params;
      k[c] = (cv::Mat_<double>(3, 3) << q[0], 0, q[2], 0, q[1], q[3], 0, 0, 1);
      d[c] = cv::Mat(1, static_cast<int>(q.size()) - 4, CV_64F);
      for (size_t i = 4; i < q.size(); ++i) d[c].at<double>(static_cast<int>(i - 4)) = q[i];
      continue;
    }
    std::vector<cv::Mat> rv, tv;
    cv::calibrateCamera(object, image[c], cv::Size(s.camera[c].width, s.camera[c].height), k[c], d[c], rv, tv, 0, crit);
  }
  cv::Mat r, t, e, f;
  cv::stereoCalibrate(object, image[0], image[1], k[0], d[0], k[1], d[1], cv::Size(s.camera[0].width, s.camera[0].height),
                      r, t, e, f, flags, crit);
  cv::Mat rvec;
  cv::Rodrigues(r, rvec);
  for (int c = 0; c < 2; ++c) out.camera[c] = bench::opencv5_from_cv(k[c], d[c], s.camera[c].width, s.camera[c].height);
  out.cam1_from_ref.rotation_rad = Eigen::Vector3d(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
  out.cam1_from_ref.translation_m = Eigen::Vector3d(t.at<double>(0), t.at<double>(1), t.at<double>(2));
  out.ok = true;
  return out;
}

struct Row {
  Scene scene;
  Measured m;
  Errors floor, model, none, opencv;
  double agreement_sigma = 0.0;  // max |ours - OpenCV| / sigma over the 6 extrinsic parameters, bias off
  double agreement_fixed_sigma = 0.0;  // the same, intrinsics fixed at our per-camera solve (CALIB_FIX_INTRINSIC)
  double t_model_s = 0.0;
};

Row run_scene(const Scene& s, int instants, std::uint64_t seed) {
  Row row;
  row.scene = s;
  row.m = render_and_detect(s, instants, seed);
  const Measured& m = row.m;
  // The floor: true projected centres + the locator's noise (per axis RMS / sqrt 2), bias
  // off, the errors' RMS over 5 draws.
  double sq[4] = {0, 0, 0, 0};
  int draws = 0;
  for (std::uint64_t draw = 0; draw < 5; ++draw) {
    std::mt19937_64 rng(seed * 31 + draw);
    std::normal_distribution<double> noise(0.0, m.locator_rms_px / std::sqrt(2.0));
    std::vector<ViewObservation> noisy[2] = {m.projected[0], m.projected[1]};
    for (auto& views : noisy)
      for (auto& v : views)
        for (auto& p : v.points_px) {
          const double nx = noise(rng);
          const double ny = noise(rng);
          p += Eigen::Vector2d(nx, ny);
        }
    const Errors e = rig_errors(s, m, solve_rig(s, noisy, BiasCorrection::none));
    if (!e.ok) continue;
    sq[0] += e.rot_deg * e.rot_deg, sq[1] += e.trans_mm * e.trans_mm;
    sq[2] += e.proj_px[0] * e.proj_px[0], sq[3] += e.proj_px[1] * e.proj_px[1];
    ++draws;
  }
  if (draws > 0) {
    row.floor = {true, std::sqrt(sq[0] / draws), std::sqrt(sq[1] / draws), {std::sqrt(sq[2] / draws), std::sqrt(sq[3] / draws)}};
  }
  const double t0 = bench::now_s();
  const RigResult model = solve_rig(s, m.located, BiasCorrection::model);
  row.t_model_s = bench::now_s() - t0;
  row.model = rig_errors(s, m, model);
  row.none = rig_errors(s, m, solve_rig(s, m.located, BiasCorrection::none));
  const OpenCVRig cv_fixed = opencv_rig(s, m, cv::CALIB_FIX_INTRINSIC);
  if (cv_fixed.ok) row.opencv = errors_of(s, m, cv_fixed.cam1_from_ref, cv_fixed.camera);

  // Agreement, bias off: the same joint problem on the shared instants only.
  std::vector<ViewObservation> shared[2] = {m.located[0], m.located[1]};
  for (size_t i = 0; i < shared[0].size(); ++i)
    if (shared[0][i].points_px.empty() || shared[1][i].points_px.empty()) shared[0][i] = shared[1][i] = {};
  // max |ours - OpenCV| / our sigma over camera 1's six cam_from_ref parameters; NaN if either failed.
  auto agreement = [](const RigResult& ours, const OpenCVRig& cv_rig) {
    if (!ours.ok() || !cv_rig.ok) return std::nan("");
    double worst = 0.0;
    const Pose& a = ours.cameras[1].cam_from_ref;
    for (int k = 0; k < 3; ++k) {
      worst = std::max(worst, std::abs(a.rotation_rad[k] - cv_rig.cam1_from_ref.rotation_rad[k]) /
                                  ours.cameras[1].cam_from_ref_stddev[k]);
      worst = std::max(worst, std::abs(a.translation_m[k] - cv_rig.cam1_from_ref.translation_m[k]) /
                                  ours.cameras[1].cam_from_ref_stddev[3 + k]);
    }
    return worst;
  };
  row.agreement_sigma = agreement(solve_rig(s, shared, BiasCorrection::none, false),
                                  opencv_rig(s, m, cv::CALIB_USE_INTRINSIC_GUESS));
  // The brief's set-up: our per-camera solve (bias off), then the extrinsics alone on both sides.
  row.agreement_fixed_sigma = std::nan("");
  CameraIntrinsics alone[2];
  bool alone_ok = true;
  for (int c = 0; c < 2; ++c) {
    std::vector<ViewObservation> seen;
    for (const ViewObservation& v : shared[c])
      if (!v.points_px.empty()) seen.push_back(v);
    CalibrationOptions co;
    co.model = CameraModel::opencv5;
    co.bias = BiasCorrection::none;
    co.compute_covariance = false;
    const CalibrationResult r = calibrate(seen, s.grid, s.camera[c].width, s.camera[c].height, co);
    alone_ok = alone_ok && r.ok();
    alone[c] = r.intrinsics;
  }
  if (alone_ok)
    row.agreement_fixed_sigma = agreement(solve_rig(s, shared, BiasCorrection::none, false, alone),
                                          opencv_rig(s, m, cv::CALIB_FIX_INTRINSIC, alone));
  return row;
}

// RMS over the seeds' rows of each error; the agreement's max; the counts summed.
Row combine(const std::vector<Row>& rows) {
  Row out = rows.front();
  auto rms = [&](Errors Row::*field) {
    Errors e;
    e.ok = true;
    double sq[4] = {0, 0, 0, 0};
    for (const Row& r : rows) {
      const Errors& x = r.*field;
      e.ok = e.ok && x.ok;
      sq[0] += x.rot_deg * x.rot_deg, sq[1] += x.trans_mm * x.trans_mm;
      sq[2] += x.proj_px[0] * x.proj_px[0], sq[3] += x.proj_px[1] * x.proj_px[1];
    }
    const double n = static_cast<double>(rows.size());
    e.rot_deg = std::sqrt(sq[0] / n), e.trans_mm = std::sqrt(sq[1] / n);
    e.proj_px[0] = std::sqrt(sq[2] / n), e.proj_px[1] = std::sqrt(sq[3] / n);
    return e;
  };
  out.floor = rms(&Row::floor);
  out.model = rms(&Row::model);
  out.none = rms(&Row::none);
  out.opencv = rms(&Row::opencv);
  out.m.rendered = out.m.found[0] = out.m.found[1] = out.m.shared = 0;
  double loc_sq = 0.0, bias_sq = 0.0;
  out.agreement_sigma = out.agreement_fixed_sigma = 0.0;
  out.t_model_s = 0.0;
  for (const Row& r : rows) {
    out.m.rendered += r.m.rendered, out.m.found[0] += r.m.found[0], out.m.found[1] += r.m.found[1];
    out.m.shared += r.m.shared;
    loc_sq += r.m.locator_rms_px * r.m.locator_rms_px, bias_sq += r.m.bias_rms_px * r.m.bias_rms_px;
    for (double Row::*a : {&Row::agreement_sigma, &Row::agreement_fixed_sigma}) {
      out.*a = std::max(out.*a, r.*a);  // NaN (a failed solve) stays out
      if (!(r.*a == r.*a)) out.*a = r.*a;
    }
    out.t_model_s += r.t_model_s / static_cast<double>(rows.size());
  }
  out.m.locator_rms_px = std::sqrt(loc_sq / static_cast<double>(rows.size()));
  out.m.bias_rms_px = std::sqrt(bias_sq / static_cast<double>(rows.size()));
  return out;
}

std::string cell(const Errors& e, const char* what) {
  if (!e.ok) return "failed";
  const std::string w = what;
  if (w == "rot") return fmt(e.rot_deg, "%.5f");
  if (w == "trans") return fmt(e.trans_mm, "%.4f");
  return fmt(e.proj_px[0], "%.3f") + " / " + fmt(e.proj_px[1], "%.3f");
}

}  // namespace

int main(int argc, char** argv) {
  std::string out;
  std::string only;  // run only the scenes whose label contains it
  int instants = 16, seeds = 6;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) out = argv[++i];
    else if (a == "--instants" && i + 1 < argc) instants = std::max(4, std::atoi(argv[++i]));
    else if (a == "--seeds" && i + 1 < argc) seeds = std::max(1, std::atoi(argv[++i]));
    else if (a == "--only" && i + 1 < argc) only = argv[++i];
    else {
      std::fprintf(stderr, "usage: rig_bench [--out FILE.md] [--instants N] [--seeds N] [--only LABEL-PART]\n");
      return 2;
    }
  }
  // Two opencv5 cameras (focal, k1, k2 each), camera 1 0.06 m beside camera 0 and turned 5
  // deg towards it, an asymmetric 4x11 grid of 2 cm pitch.
  auto scene = [](const char* label, const double (&lens)[2][3], double radius_m, double max_tilt_deg) {
    Scene s;
    s.label = label;
    for (int c = 0; c < 2; ++c) s.camera[c] = opencv5(1280, 1024, lens[c][0], lens[c][1], lens[c][2]);
    s.cam1_from_ref = mounted({0.06, 0.0, 0.0}, 5.0);
    s.grid = asymmetric(4, 11, 0.02, radius_m);
    s.max_tilt_deg = max_tilt_deg;
    s.min_fill = 0.35;
    s.max_fill = 0.6;
    return s;
  };
  std::vector<Scene> scenes;
  scenes.push_back(scene("large bias: tilt <= 60 deg, big dots, k1 -0.3", {{1000.0, -0.30, 0.10}, {1040.0, -0.25, 0.08}},
                         0.0075, 60.0));
  scenes.push_back(scenes.back());
  scenes.back().label = "large bias, noisy images: as above, SNR 25 dB, blur 1 px";
  scenes.back().snr_db = 25.0;
  scenes.back().blur_sigma_px = 1.0;
  scenes.push_back(scene("small bias: tilt <= 25 deg, small dots, k1 -0.1", {{1100.0, -0.10, 0.03}, {1120.0, -0.08, 0.02}},
                         0.004, 25.0));
  // Real light: vignetting, a straight light ramp across the board (3% per dot diameter:
  // +-20% over this board), a camera's tone curve, JPEG and defocus. Harsh light:
  // stress_bench's "real light" effect, whose ramp of 20% per dot diameter is folded
  // between the dots (each dot sees the full slope; the slope flips half-way between dots).
  auto lit = [](Scene s, const std::string& label, double gradient, bool folded) {
    s.label = label;
    s.photometric.vignetting = 0.25;
    s.photometric.gradient = gradient;
    s.photometric.gradient_folded = folded;
    s.photometric.gamma = 0.45;
    s.photometric.jpeg_quality = 95;
    s.photometric.defocus_radius_px = 1.0;
    return s;
  };
  const char* real = "real light: vignetting 25% + gradient 3% per dot diameter + gamma 0.45 + JPEG 95 + defocus 1 px";
  scenes.push_back(lit(scenes[0], std::string("large bias, ") + real, 0.03, false));
  scenes.push_back(lit(scenes[2], std::string("small bias, ") + real, 0.03, false));
  scenes.push_back(lit(scenes[0], "large bias, harsh light: as real light, gradient 20% per dot diameter folded between dots", 0.2, true));
  scenes.push_back(lit(scenes[2], "small bias, harsh light: the same", 0.2, true));
  std::ostringstream md;
  md << "# Rig benchmark\n\nGenerated by `build/bench/rig_bench --out docs/rig_benchmark.md` (" << seeds
     << " rigs per scene, every error the RMS over them; " << instants << " instants per rig, two cameras, 1280x1024, opencv5, asymmetric 4x11 grid, camera 1 0.06 m beside camera 0 "
        "and turned 5 deg towards it; camera 1 sees light dots on dark). Errors against the truth: rotation (deg), translation "
        "(mm) of camera 1's cam_from_ref, and each camera's projection error (px, RMS over its observed region, "
        "left / right). The floor: the true projected centres plus the locator's measured noise, bias model off "
        "(RMS over 5 draws). OpenCV: calibrateCamera per camera + stereoCalibrate(CALIB_FIX_INTRINSIC) on our located "
        "centres (the instants both cameras saw).\n\n";
  std::ostringstream targets;
  for (const Scene& s : scenes) {
    if (s.label.find(only) == std::string::npos) continue;
    const double t0 = bench::now_s();
    std::vector<Row> rows;
    for (int seed = 0; seed < seeds; ++seed) rows.push_back(run_scene(s, instants, 11 + static_cast<std::uint64_t>(seed)));
    const Row r = combine(rows);
    const double dt = bench::now_s() - t0;
    md << "## " << s.label << "\n\n"
       << r.m.rendered << " images rendered (all rigs), grids found: left " << r.m.found[0] << ", right " << r.m.found[1] << ", both "
       << r.m.shared << "; locator RMS error " << fmt(r.m.locator_rms_px, "%.4f") << " px, bias (centroid - projected) RMS "
       << fmt(r.m.bias_rms_px, "%.3f") << " px; ours with the bias model took " << fmt(r.t_model_s, "%.2f")
       << " s per rig (scene: " << fmt(dt, "%.1f") << " s); images " << fmt(s.snr_db, "%.0f") << " dB SNR, blur "
       << fmt(s.blur_sigma_px, "%.1f") << " px.\n\n"
       << "| solve | rotation (deg) | translation (mm) | projection (px) |\n|---|---|---|---|\n"
       << "| floor | " << cell(r.floor, "rot") << " | " << cell(r.floor, "trans") << " | " << cell(r.floor, "proj") << " |\n"
       << "| ours, bias model | " << cell(r.model, "rot") << " | " << cell(r.model, "trans") << " | " << cell(r.model, "proj") << " |\n"
       << "| ours, bias off | " << cell(r.none, "rot") << " | " << cell(r.none, "trans") << " | " << cell(r.none, "proj") << " |\n"
       << "| OpenCV stereoCalibrate | " << cell(r.opencv, "rot") << " | " << cell(r.opencv, "trans") << " | "
       << cell(r.opencv, "proj") << " |\n\n";
    const double floor_ratio = r.model.trans_mm / r.floor.trans_mm;
    const double cv_ratio = r.opencv.trans_mm / r.model.trans_mm;
    targets << "| " << s.label << " | " << fmt(floor_ratio, "%.2f") << (floor_ratio <= 2.0 ? " (met)" : " (missed)")
            << " | " << fmt(cv_ratio, "%.1f") << (cv_ratio >= 5.0 ? " (met)" : " (missed)") << " | " << fmt(r.agreement_sigma, "%.4f")
            << (r.agreement_sigma <= 0.1 ? " (met)" : " (missed)") << " | " << fmt(r.agreement_fixed_sigma, "%.4f")
            << (r.agreement_fixed_sigma <= 0.1 ? " (met)" : " (missed)") << " |\n";
    std::fprintf(stderr, "rig_bench: %s done in %.1f s\n", s.label.c_str(), dt);
  }
  md << "## Targets\n\n| scene | translation / floor (goal <= 2) | OpenCV translation / ours (goal >= 5 where the bias is "
        "large) | bias off, joint: max abs(ours - stereoCalibrate) / sigma (goal <= 0.1) | bias off, intrinsics fixed: the same "
        "(goal <= 0.1) |\n|---|---|---|---|---|\n"
     << targets.str()
     << "\nThe agreement compares our joint bias-off solve with stereoCalibrate(CALIB_USE_INTRINSIC_GUESS) started "
        "from calibrateCamera: the same problem (both cameras' intrinsics, R, T, the board poses, every residual "
        "weighing the same: weight_by_camera_noise off) on the same float-rounded points of the shared instants; "
        "sigma is our cam_from_ref sigma. The intrinsics-fixed agreement is the usual pipeline's: every camera "
        "calibrated alone by us (bias off), then only the extrinsics and board poses solved, by calibrate_rig with "
        "every intrinsic held and by stereoCalibrate(CALIB_FIX_INTRINSIC) given the same intrinsics; sigma is then "
        "the conditional sigma (intrinsics known), a stricter yardstick.\n\n"
        "Notes. The floor's noise is white, per axis the locator's RMS error / sqrt 2; a ratio below 1 is within "
        "the scatter of a few rigs (each figure is an RMS over them). With the bias model off, ours and OpenCV "
        "solve the same problem and land together; the bias (0.14 px RMS in the tilted scenes) then dominates "
        "their errors. The bias model removes it: what is left is the locator's noise.\n";
  std::printf("%s", md.str().c_str());
  return bench::write_report(out, md.str());
}
