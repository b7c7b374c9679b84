// calibrate_rig(): every camera calibrated alone (the start), the cameras linked by the
// median relative pose over the instants they share (a maximum spanning tree from camera
// 0), then one Ceres problem over every camera's intrinsics, cam_from_ref (c > 0) and one
// ref_from_board per instant, through calibrate()'s stages (calib/stages.*).

#include <circlecal/rig.hpp>

#include "calib/reprojection_cost.hpp"
#include "calib/stages.hpp"

#include <ceres/jet.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <Eigen/Sparse>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>

namespace circlecal {

namespace {

// The solve settings with this camera's model and held parameters.
CalibrationOptions camera_options(const RigOptions& rig, const RigCameraInput& camera) {
  CalibrationOptions o = rig.solve;
  o.model = camera.options.model;
  o.fixed_params = camera.options.fixed_params;
  o.fix_principal_point = camera.options.fix_principal_point;
  o.fix_aspect_ratio = camera.options.fix_aspect_ratio;
  o.fix_k3 = camera.options.fix_k3;
  return o;
}

Eigen::Isometry3d iso(const Pose& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = rotation_matrix(p.rotation_rad);
  t.translation() = p.translation_m;
  return t;
}

Pose pose_of_iso(const Eigen::Isometry3d& t) {
  const Eigen::AngleAxisd aa(t.rotation());
  return {aa.angle() * aa.axis(), t.translation()};
}

// The robust middle of relative-pose candidates: the rotation with the smallest summed
// angle to the others (a medoid, immune to a minority of bad views), the translation's
// component-wise median.
Eigen::Isometry3d median_pose(const std::vector<Eigen::Isometry3d>& candidates) {
  size_t best = 0;
  double best_sum = std::numeric_limits<double>::infinity();
  for (size_t a = 0; a < candidates.size(); ++a) {
    double sum = 0.0;
    for (size_t b = 0; b < candidates.size(); ++b)
      sum += Eigen::AngleAxisd(candidates[a].rotation().transpose() * candidates[b].rotation()).angle();
    if (sum < best_sum) best_sum = sum, best = a;
  }
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = candidates[best].rotation();
  for (int k = 0; k < 3; ++k) {
    std::vector<double> t;
    for (const auto& c : candidates) t.push_back(c.translation()[k]);
    std::nth_element(t.begin(), t.begin() + t.size() / 2, t.end());
    double m = t[t.size() / 2];
    if (t.size() % 2 == 0) m = 0.5 * (m + *std::max_element(t.begin(), t.begin() + t.size() / 2));
    out.translation()[k] = m;
  }
  return out;
}

// d(compose(a, b)) / d(a, b): 6 x 12, by forward-mode autodiff.
Eigen::Matrix<double, 6, 12> compose_jacobian(const calib::Pose6& a, const calib::Pose6& b) {
  using Jet = ceres::Jet<double, 12>;
  Jet ja[6], jb[6], out[6];
  for (int i = 0; i < 6; ++i) {
    ja[i] = Jet(a[i], i);
    jb[i] = Jet(b[i], 6 + i);
  }
  calib::compose_poses(ja, jb, out);
  Eigen::Matrix<double, 6, 12> j;
  for (int i = 0; i < 6; ++i) j.row(i) = out[i].v.transpose();
  return j;
}

struct Camera {
  CalibrationOptions options;
  calib::CostSpec spec;
  std::set<int> fixed;
  std::vector<int> seen;         // instants with points
  CalibrationResult start;       // calibrate() over the seen instants
  std::vector<bool> used;        // per instant: in the solve
  std::vector<Pose> start_pose;  // per instant: cam_from_board from the start
  std::vector<double> intrinsics;
  calib::Pose6 cam_from_ref{};
};

}  // namespace

bool RigOptions::IsValid(std::string* error) const {
  CalibrationOptions o = solve;  // the model and fix_* are per camera
  o.model = CameraModel::opencv8;
  o.fixed_params.clear();
  o.fix_k3 = false;
  return o.IsValid(error);
}

RigResult calibrate_rig(const std::vector<RigCameraInput>& inputs, const GridSpec& grid, const RigOptions& options) {
  RigResult result;
  auto fail = [&](CalibrationStatus s, const std::string& m) {
    result.status = s;
    result.message = m;
    return result;
  };
  std::string error;
  if (!options.IsValid(&error)) return fail(CalibrationStatus::invalid_input, "invalid rig options: " + error);
  if (!grid.IsValid(&error)) return fail(CalibrationStatus::invalid_input, "invalid grid: " + error);
  if (inputs.size() < 2)
    return fail(CalibrationStatus::invalid_input,
                "a rig needs at least 2 cameras, got " + std::to_string(inputs.size()));
  const size_t instants = inputs[0].views.size();
  std::set<std::string> names;
  for (size_t c = 0; c < inputs.size(); ++c) {
    const RigCameraInput& in = inputs[c];
    const std::string who = "camera " + std::to_string(c) + " ('" + in.name + "')";
    if (in.name.empty()) return fail(CalibrationStatus::invalid_input, "camera " + std::to_string(c) + " has no name");
    if (!names.insert(in.name).second)
      return fail(CalibrationStatus::invalid_input, "two cameras are named '" + in.name + "'");
    if (in.views.size() != instants)
      return fail(CalibrationStatus::invalid_input, who + " has " + std::to_string(in.views.size()) + " instants, camera 0 ('" +
                                                        inputs[0].name + "') " + std::to_string(instants));
    if (in.width <= 0 || in.height <= 0) return fail(CalibrationStatus::invalid_input, who + ": image size must be positive");
    if (!camera_options(options, in).IsValid(&error))
      return fail(CalibrationStatus::invalid_input, who + ": invalid options: " + error);
    if (!in.start_params.empty()) {
      const CameraIntrinsics start{in.options.model, in.width, in.height, in.start_params};
      if (!start.IsValid(&error)) return fail(CalibrationStatus::invalid_input, who + ": start_params: " + error);
    }
    for (size_t i = 0; i < instants; ++i) {
      const size_t n = in.views[i].points_px.size();
      const std::string at = who + ", instant " + std::to_string(i) + ": ";
      if (n != 0 && static_cast<int>(n) != grid.num_points())
        return fail(CalibrationStatus::invalid_input,
                    at + std::to_string(n) + " points, the grid has " + std::to_string(grid.num_points()));
      const ViewObservation& v = in.views[i];
      if (!v.present.empty() && v.present.size() != n)
        return fail(CalibrationStatus::invalid_input, at + std::to_string(v.present.size()) + " presence flags for " +
                                                          std::to_string(n) + " points");
      for (size_t k = 0; k < n; ++k)
        if (v.observed(k) && !v.points_px[k].allFinite())
          return fail(CalibrationStatus::invalid_input, at + "point " + std::to_string(k) + " is not finite");
    }
  }
  const std::vector<Eigen::Vector3d> object = grid_object_points(grid);

  // The start: each camera alone, over the instants it saw.
  std::vector<Camera> cams(inputs.size());
  for (size_t c = 0; c < inputs.size(); ++c) {
    Camera& cam = cams[c];
    const RigCameraInput& in = inputs[c];
    cam.options = camera_options(options, in);
    cam.fixed = calib::held_params(cam.options);
    cam.spec = calib::plain_cost_spec(cam.options, grid, object);
    cam.spec.bias_model = cam.options.bias == BiasCorrection::model;
    std::vector<ViewObservation> seen_views;
    for (size_t i = 0; i < instants; ++i)
      if (!in.views[i].points_px.empty()) cam.seen.push_back(static_cast<int>(i)), seen_views.push_back(in.views[i]);
    CalibrationOptions start_options = cam.options;
    start_options.compute_covariance = false;
    if (!in.start_params.empty()) start_options.fixed_params.clear();  // the start poses from a free solve
    cam.start = calibrate(seen_views, grid, in.width, in.height, start_options);
    if (cam.start.status != CalibrationStatus::converged && cam.start.status != CalibrationStatus::not_converged)
      return fail(cam.start.status, "camera " + std::to_string(c) + " ('" + in.name + "') alone: " + cam.start.message);
    cam.used.assign(instants, false);
    cam.start_pose.assign(instants, Pose{});
    for (size_t k = 0; k < cam.seen.size(); ++k)
      if (cam.start.view_used[k]) cam.used[cam.seen[k]] = true, cam.start_pose[cam.seen[k]] = cam.start.cam_from_board[k];
    cam.intrinsics = in.start_params.empty() ? cam.start.intrinsics.params : in.start_params;
  }

  // Link the cameras: a maximum spanning tree over the number of shared instants, grown
  // from camera 0; each new camera's cam_from_ref is the median over the shared instants of
  // cam_from_board(new) * inverse(cam_from_board(linked)), times the linked one's.
  auto shared = [&](size_t a, size_t b) {
    std::vector<int> s;
    for (size_t i = 0; i < instants; ++i)
      if (cams[a].used[i] && cams[b].used[i]) s.push_back(static_cast<int>(i));
    return s;
  };
  std::vector<bool> linked(inputs.size(), false);
  std::vector<Eigen::Isometry3d> cam_from_ref(inputs.size(), Eigen::Isometry3d::Identity());
  linked[0] = true;
  for (size_t step = 1; step < inputs.size(); ++step) {
    size_t best_a = 0, best_b = 0, best_n = 0;
    for (size_t a = 0; a < inputs.size(); ++a)
      for (size_t b = 0; b < inputs.size(); ++b)
        if (linked[a] && !linked[b] && shared(a, b).size() > best_n) best_a = a, best_b = b, best_n = shared(a, b).size();
    if (best_n == 0) {
      std::string unlinked;
      for (size_t b = 0; b < inputs.size(); ++b)
        if (!linked[b]) unlinked += (unlinked.empty() ? "'" : ", '") + inputs[b].name + "'";
      return fail(CalibrationStatus::invalid_input, "camera(s) " + unlinked + " share no usable instant with camera 0 ('" +
                                                        inputs[0].name + "') or a camera linked to it");
    }
    std::vector<Eigen::Isometry3d> candidates;
    for (int i : shared(best_a, best_b))
      candidates.push_back(iso(cams[best_b].start_pose[i]) * iso(cams[best_a].start_pose[i]).inverse());
    cam_from_ref[best_b] = median_pose(candidates) * cam_from_ref[best_a];
    linked[best_b] = true;
  }
  for (size_t c = 1; c < inputs.size(); ++c) cams[c].cam_from_ref = calib::pose6_of(pose_of_iso(cam_from_ref[c]));

  // One board pose per instant: camera 0's where it saw the board, else the first camera's
  // that did, through its cam_from_ref.
  std::vector<calib::Pose6> ref_from_board(instants, calib::Pose6{});
  result.instant_used.assign(instants, false);
  for (size_t i = 0; i < instants; ++i)
    for (size_t c = 0; c < inputs.size() && !result.instant_used[i]; ++c)
      if (cams[c].used[i]) {
        ref_from_board[i] = calib::pose6_of(pose_of_iso(cam_from_ref[c].inverse() * iso(cams[c].start_pose[i])));
        result.instant_used[i] = true;
      }
  std::array<double, 2> warp{0.0, 0.0};
  if (options.solve.board_warp && cams[0].start.calobject_warp_m.size() == 2)
    warp = {cams[0].start.calobject_warp_m[0], cams[0].start.calobject_warp_m[1]};

  // The joint problem: one group per camera and instant it used.
  calib::Observations obs;
  obs.object = &object;
  obs.warp = warp.data();
  std::vector<std::pair<int, int>> group_of;  // (camera, instant)
  for (size_t c = 0; c < inputs.size(); ++c)
    for (size_t i = 0; i < instants; ++i) {
      if (!cams[c].used[i]) continue;
      const ViewObservation& v = inputs[c].views[i];
      obs.groups.push_back({&cams[c].spec, cams[c].intrinsics.data(), c == 0 ? nullptr : cams[c].cam_from_ref.data(),
                            ref_from_board[i].data(), &v.points_px});
      std::vector<bool> in(object.size());
      for (size_t k = 0; k < object.size(); ++k) in[k] = v.observed(k);
      obs.inlier.push_back(in);
      group_of.emplace_back(static_cast<int>(c), static_cast<int>(i));
    }

  // The parameter columns of the covariance: intrinsics per camera, cam_from_ref (c > 0),
  // ref_from_board per used instant, the warp.
  std::vector<double*> blocks;
  std::vector<int> block_size;
  std::vector<bool> eliminate;  // the board poses: Schur-eliminated in the covariance
  std::vector<bool> held;
  std::vector<int> intrinsics_col(inputs.size()), ref_col(inputs.size(), -1), board_col(instants, -1);
  int free_params = 0;
  for (size_t c = 0; c < inputs.size(); ++c) {
    intrinsics_col[c] = static_cast<int>(held.size());
    blocks.push_back(cams[c].intrinsics.data());
    block_size.push_back(static_cast<int>(cams[c].intrinsics.size()));
    eliminate.push_back(false);
    for (int k = 0; k < static_cast<int>(cams[c].intrinsics.size()); ++k) held.push_back(cams[c].fixed.count(k) > 0);
  }
  for (size_t c = 1; c < inputs.size(); ++c) {
    ref_col[c] = static_cast<int>(held.size());
    blocks.push_back(cams[c].cam_from_ref.data());
    block_size.push_back(6);
    eliminate.push_back(false);
    held.insert(held.end(), 6, false);
  }
  for (size_t i = 0; i < instants; ++i) {
    if (!result.instant_used[i]) continue;
    board_col[i] = static_cast<int>(held.size());
    blocks.push_back(ref_from_board[i].data());
    block_size.push_back(6);
    eliminate.push_back(true);
    held.insert(held.end(), 6, false);
  }
  const int warp_col = static_cast<int>(held.size());
  if (options.solve.board_warp) {
    blocks.push_back(warp.data());
    block_size.push_back(2);
    eliminate.push_back(false);
    held.insert(held.end(), 2, false);
  }
  for (bool h : held) free_params += h ? 0 : 1;
  const int total = static_cast<int>(held.size());

  ceres::Solver::Summary summary;
  CompactCovariance covariance;  // total variables, scaled by the residual variance; empty: none
  const bool bias_model = options.solve.bias == BiasCorrection::model;
  auto solve = [&](bool with_covariance) {
    ceres::Problem problem;
    const int residual_count = calib::add_residuals(obs, options.solve, false, &problem);
    for (Camera& cam : cams)
      calib::hold_params(cam.intrinsics.data(), static_cast<int>(cam.intrinsics.size()), cam.fixed, &problem);
    ceres::Solve(calib::solver_options(options.solve, bias_model, calib::Precision::full), &problem, &summary);
    covariance = {};
    if (!with_covariance) return summary;
    // As calibrate(): the plain residuals' Jacobian, scaled by the residual variance.
    ceres::Problem jacobian_problem;
    calib::add_residuals(obs, options.solve, true, &jacobian_problem);
    // A block every point of which was rejected has no residual: a zero column (no covariance).
    for (size_t b = 0; b < blocks.size(); ++b)
      if (!jacobian_problem.HasParameterBlock(blocks[b]))
        jacobian_problem.AddParameterBlock(blocks[b], block_size[b]);
    CompactCovariance inv = calib::inverse_jtj(&jacobian_problem, blocks, eliminate, held);
    const int dof = residual_count - free_params;
    if (inv.empty() || dof <= 0) return summary;
    const double variance = calib::inlier_sum_sq(obs, calib::evaluate_residuals(obs)) / dof;
    result.observation_sigma_px = std::sqrt(variance);
    for (size_t c = 0; c < inputs.size(); ++c)
      if (cams[c].spec.aspect > 0.0) calib::tie_aspect(&inv, intrinsics_col[c], cams[c].spec.aspect);
    calib::scale_covariance(&inv, variance);
    covariance = std::move(inv);
    return summary;
  };
  // With outlier rounds on, a view the start cannot explain (a synchronisation slip, a
  // misread grid: its RMS at the start above k times its camera's median view RMS) is
  // dropped before the first solve, whose least squares it would otherwise drag away.
  std::vector<PointIndex> rejected;
  if (options.solve.outlier_k_sigma > 0.0 && options.solve.max_outlier_rounds > 0) {
    const auto start_residuals = calib::evaluate_residuals(obs);
    std::vector<double> view_rms(obs.groups.size(), 0.0);
    std::vector<std::vector<double>> camera_rms(inputs.size());
    for (size_t g = 0; g < obs.groups.size(); ++g) {
      double sq = 0.0;
      int cnt = 0;
      for (size_t i = 0; i < object.size(); ++i)
        if (obs.inlier[g][i]) sq += start_residuals[g][i].squaredNorm(), ++cnt;
      view_rms[g] = cnt > 0 && std::isfinite(sq) ? std::sqrt(sq / cnt) : std::numeric_limits<double>::infinity();
      camera_rms[group_of[g].first].push_back(view_rms[g]);
    }
    for (auto& v : camera_rms) std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    for (size_t g = 0; g < obs.groups.size(); ++g) {
      const double median = camera_rms[group_of[g].first][camera_rms[group_of[g].first].size() / 2];
      if (!(view_rms[g] > std::max(options.solve.outlier_k_sigma * median, options.solve.outlier_min_px))) continue;
      for (size_t i = 0; i < object.size(); ++i)
        if (obs.inlier[g][i]) obs.inlier[g][i] = false, rejected.push_back({static_cast<int>(g), static_cast<int>(i)});
    }
  }
  // Cameras with different noise (RGB and thermal) are weighted by it, relative to camera
  // 0's: first from each camera's start RMS, then, after the outlier rounds, from its
  // inliers' RMS in the joint solution, for the last solve (and the covariance).
  std::vector<double> camera_rms(inputs.size(), 0.0);
  for (size_t c = 0; c < inputs.size(); ++c) camera_rms[c] = cams[c].start.rms_reprojection_error_px;
  auto set_weights = [&] {
    if (!options.weight_by_camera_noise) return;
    for (size_t g = 0; g < obs.groups.size(); ++g) {
      const double w = camera_rms[0] / camera_rms[group_of[g].first];
      obs.groups[g].weight = std::isfinite(w) && w > 0.0 ? w : 1.0;
    }
  };
  set_weights();
  const std::vector<PointIndex> rounds =
      calib::refine_with_outlier_rounds(options.solve, &obs, [&](bool) { return solve(false); });
  rejected.insert(rejected.end(), rounds.begin(), rounds.end());
  {
    const auto r = calib::evaluate_residuals(obs);
    std::vector<double> sq(inputs.size(), 0.0);
    std::vector<int> count(inputs.size(), 0);
    for (size_t g = 0; g < obs.groups.size(); ++g)
      for (size_t i = 0; i < object.size(); ++i)
        if (obs.inlier[g][i]) sq[group_of[g].first] += r[g][i].squaredNorm(), ++count[group_of[g].first];
    for (size_t c = 0; c < inputs.size(); ++c) camera_rms[c] = count[c] > 0 ? std::sqrt(sq[c] / count[c]) : 0.0;
  }
  set_weights();
  solve(options.solve.compute_covariance);
  const auto residuals = calib::evaluate_residuals(obs);

  // Results per camera.
  std::ostringstream msg;
  result.status = calib::status_of(summary, options.solve.max_iterations, &msg);
  result.converged = result.status == CalibrationStatus::converged;
  result.solver_summary = summary.BriefReport();
  result.iterations = static_cast<int>(summary.iterations.size());
  for (size_t i = 0; i < instants; ++i)
    if (result.instant_used[i]) result.ref_from_board.push_back(calib::pose_of(ref_from_board[i]));
    else result.ref_from_board.push_back(Pose{});
  double total_sq = 0.0;
  int total_n = 0;
  for (size_t c = 0; c < inputs.size(); ++c) {
    Camera& cam = cams[c];
    RigCameraResult out;
    out.name = inputs[c].name;
    out.cam_from_ref = c == 0 ? Pose{} : calib::pose_of(cam.cam_from_ref);
    CalibrationResult& r = out.calibration;
    r.status = result.status;
    r.converged = result.converged;
    r.intrinsics = {cam.options.model, inputs[c].width, inputs[c].height, cam.intrinsics};
    if (cam.spec.aspect > 0.0) r.intrinsics.params[1] = r.intrinsics.params[0] * cam.spec.aspect;
    r.solver_summary = result.solver_summary;
    r.iterations = result.iterations;
    // The joint sigma is in camera 0's units (the residuals are weighted relative to it).
    for (size_t g = 0; g < obs.groups.size(); ++g)
      if (group_of[g].first == static_cast<int>(c)) {
        r.observation_sigma_px = result.observation_sigma_px / obs.groups[g].weight;
        break;
      }
    std::vector<int> used;
    std::vector<Pose> poses;
    std::vector<calib::Pose6> poses6;
    std::vector<std::vector<Eigen::Vector2d>> res;
    std::vector<std::vector<bool>> inlier;
    for (size_t g = 0; g < obs.groups.size(); ++g) {
      if (group_of[g].first != static_cast<int>(c)) continue;
      const int i = group_of[g].second;
      used.push_back(i);
      calib::Pose6 p = ref_from_board[i];
      if (c > 0) calib::compose_poses(cam.cam_from_ref.data(), ref_from_board[i].data(), p.data());
      poses6.push_back(p);
      poses.push_back(calib::pose_of(p));
      res.push_back(residuals[g]);
      inlier.push_back(obs.inlier[g]);
    }
    for (const PointIndex& o : rejected)
      if (group_of[o.view].first == static_cast<int>(c)) r.outliers.push_back({group_of[o.view].second, o.point});
    const int n = static_cast<int>(cam.intrinsics.size());
    if (!covariance.empty()) {
      // This camera's covariance over [intrinsics, cam_from_board per used instant, warp]:
      // A Sigma A^T with A the derivative of those in the joint parameters.
      const int m = n + 6 * static_cast<int>(used.size()) + (options.solve.board_warp ? 2 : 0);
      std::vector<Eigen::Triplet<double>> entries;  // A: sparse, at most 12 entries a row
      for (int i = 0; i < n; ++i) entries.emplace_back(i, intrinsics_col[c] + i, 1.0);
      for (size_t k = 0; k < used.size(); ++k) {
        const int row = n + 6 * static_cast<int>(k);
        if (c == 0) {
          for (int i = 0; i < 6; ++i) entries.emplace_back(row + i, board_col[used[k]] + i, 1.0);
          continue;
        }
        const Eigen::Matrix<double, 6, 12> j = compose_jacobian(cam.cam_from_ref, ref_from_board[used[k]]);
        for (int i = 0; i < 6; ++i)
          for (int q = 0; q < 6; ++q) {
            entries.emplace_back(row + i, ref_col[c] + q, j(i, q));
            entries.emplace_back(row + i, board_col[used[k]] + q, j(i, 6 + q));
          }
      }
      if (options.solve.board_warp)
        for (int i = 0; i < 2; ++i) entries.emplace_back(m - 2 + i, warp_col + i, 1.0);
      Eigen::SparseMatrix<double, Eigen::RowMajor> a(m, total);
      a.setFromTriplets(entries.begin(), entries.end());
      r.compact_covariance = calib::transformed_covariance(covariance, a);
      r.full_covariance = calib::full_covariance_of(r.compact_covariance);
      const Eigen::MatrixXd cov = covariance_block(r.compact_covariance, 0, n);
      r.param_covariance.resize(static_cast<size_t>(n) * n);
      r.param_stddev.resize(n);
      for (int i = 0; i < n; ++i) {
        for (int k = 0; k < n; ++k) r.param_covariance[static_cast<size_t>(i) * n + k] = cov(i, k);
        r.param_stddev[i] = std::sqrt(std::max(0.0, cov(i, i)));
      }
      if (c > 0) {
        const Eigen::MatrixXd ref = covariance_block(covariance, ref_col[c], 6);
        for (int k = 0; k < 6; ++k) out.cam_from_ref_stddev[k] = std::sqrt(std::max(0.0, ref(k, k)));
      }
      if (options.solve.board_warp) {
        const Eigen::MatrixXd w = covariance_block(r.compact_covariance, m - 2, 2);
        for (int k = 0; k < 2; ++k) r.calobject_warp_sigma_m.push_back(std::sqrt(std::max(0.0, w(k, k))));
      }
    }
    if (options.solve.board_warp) r.calobject_warp_m = {warp[0], warp[1]};
    calib::fill_view_results(inputs[c].views, used, poses, res, inlier, object, grid.radius_m, &r);
    for (size_t k = 0; k < res.size(); ++k)
      for (size_t i = 0; i < object.size(); ++i)
        if (inlier[k][i]) total_sq += res[k][i].squaredNorm(), ++total_n;
    std::ostringstream cm;
    cm << "rig solve: " << used.size() << " of " << instants << " instants, RMS " << r.rms_reprojection_error_px
       << " px, " << r.outliers.size() << " outliers";
    r.message = cm.str();
    result.cameras.push_back(std::move(out));
  }
  result.rms_reprojection_error_px = total_n > 0 ? std::sqrt(total_sq / total_n) : 0.0;
  int used_instants = 0;
  for (bool u : result.instant_used) used_instants += u ? 1 : 0;
  msg << "; " << inputs.size() << " cameras, " << used_instants << " of " << instants << " instants, RMS "
      << result.rms_reprojection_error_px << " px, " << rejected.size() << " outliers";
  if (options.solve.compute_covariance && covariance.empty()) msg << "; covariance unavailable (rank-deficient)";
  result.message = msg.str();
  return result;
}

}  // namespace circlecal
