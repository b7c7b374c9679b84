// calibrate_rig(): every camera calibrated alone (the start), a symmetric board's views
// renumbered to camera 0's numbering, the cameras linked by the median relative pose over
// the instants they share (a maximum spanning tree from camera 0), then one Ceres problem over every camera's intrinsics, cam_from_ref (c > 0) and one
// ref_from_board per instant, through calibrate()'s stages (calib/stages.*).

#include <circlecal/rig.hpp>

#include "calib/reprojection_cost.hpp"
#include "calib/rig_numbering.hpp"
#include "calib/stages.hpp"
#include "util/stats.hpp"

#include <ceres/jet.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <Eigen/Sparse>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <set>
#include <sstream>

namespace circlecal {

namespace {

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
    out.translation()[k] = util::median(&t);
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

// A stage's outcome: ok, or the status and message calibrate_rig() fails with.
struct Check {
  bool ok = true;
  CalibrationStatus status = CalibrationStatus::converged;
  std::string message;
};

Check failure(CalibrationStatus status, const std::string& message) { return {false, status, message}; }

// The rig's unknowns besides the cameras': one board pose per instant, the warp.
struct Instants {
  std::vector<calib::Pose6> ref_from_board;
  std::vector<bool> used;  // some camera's view of it is in the solve
  std::array<double, 2> warp{0.0, 0.0};
};

// The joint problem's observations: one group per camera and instant it used.
struct Joint {
  calib::Observations obs;
  std::vector<std::pair<int, int>> group_of;  // (camera, instant)
};

// The parameter columns of the covariance: intrinsics per camera, cam_from_ref (c > 0),
// ref_from_board per used instant, the warp.
struct Columns {
  calib::CovarianceColumns cov;  // the board poses Schur-eliminated
  std::vector<int> intrinsics_col, ref_col, board_col;
  int warp_col = 0;
  int total = 0;
};

// The joint solution.
struct Solution {
  ceres::Solver::Summary summary;
  CompactCovariance covariance;  // total variables, scaled by the residual variance; empty: none
  double observation_sigma_px = 0.0;
  std::vector<PointIndex> rejected;  // (group, point)
  std::vector<std::vector<Eigen::Vector2d>> residuals;
};

Check check_inputs(const std::vector<RigCameraInput>& inputs, const GridSpec& grid, const RigOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) return failure(CalibrationStatus::invalid_input, "invalid rig options: " + error);
  if (!grid.IsValid(&error)) return failure(CalibrationStatus::invalid_input, "invalid grid: " + error);
  if (inputs.size() < 2)
    return failure(CalibrationStatus::invalid_input,
                   "a rig needs at least 2 cameras, got " + std::to_string(inputs.size()));
  const size_t instants = inputs[0].views.size();
  std::set<std::string> names;
  for (size_t c = 0; c < inputs.size(); ++c) {
    const RigCameraInput& in = inputs[c];
    const std::string who = "camera " + std::to_string(c) + " ('" + in.name + "')";
    if (in.name.empty()) return failure(CalibrationStatus::invalid_input, "camera " + std::to_string(c) + " has no name");
    if (!names.insert(in.name).second)
      return failure(CalibrationStatus::invalid_input, "two cameras are named '" + in.name + "'");
    if (in.views.size() != instants)
      return failure(CalibrationStatus::invalid_input, who + " has " + std::to_string(in.views.size()) +
                                                           " instants, camera 0 ('" + inputs[0].name + "') " +
                                                           std::to_string(instants));
    if (in.width <= 0 || in.height <= 0)
      return failure(CalibrationStatus::invalid_input, who + ": image size must be positive");
    if (!with_lens(options.solve, in.options).IsValid(&error))
      return failure(CalibrationStatus::invalid_input, who + ": invalid options: " + error);
    if (!in.start_params.empty()) {
      const CameraIntrinsics start{in.options.model, in.width, in.height, in.start_params};
      if (!start.IsValid(&error)) return failure(CalibrationStatus::invalid_input, who + ": start_params: " + error);
    }
    for (size_t i = 0; i < instants; ++i) {
      const size_t n = in.views[i].points_px.size();
      const std::string at = who + ", instant " + std::to_string(i) + ": ";
      if (n != 0 && static_cast<int>(n) != grid.num_points())
        return failure(CalibrationStatus::invalid_input,
                       at + std::to_string(n) + " points, the grid has " + std::to_string(grid.num_points()));
      const ViewObservation& v = in.views[i];
      if (!v.present.empty() && v.present.size() != n)
        return failure(CalibrationStatus::invalid_input, at + std::to_string(v.present.size()) +
                                                             " presence flags for " + std::to_string(n) + " points");
      for (size_t k = 0; k < n; ++k)
        if (v.observed(k) && !v.points_px[k].allFinite())
          return failure(CalibrationStatus::invalid_input, at + "point " + std::to_string(k) + " is not finite");
    }
  }
  return {};
}

// The start: each camera alone, over the instants it saw.
Check start_cameras(const std::vector<RigCameraInput>& inputs, const GridSpec& grid, const RigOptions& options,
                    const std::vector<Eigen::Vector3d>& object, std::vector<Camera>* cams) {
  const size_t instants = inputs[0].views.size();
  cams->assign(inputs.size(), Camera{});
  for (size_t c = 0; c < inputs.size(); ++c) {
    Camera& cam = (*cams)[c];
    const RigCameraInput& in = inputs[c];
    cam.options = with_lens(options.solve, in.options);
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
      return failure(cam.start.status, "camera " + std::to_string(c) + " ('" + in.name + "') alone: " + cam.start.message);
    cam.used.assign(instants, false);
    cam.start_pose.assign(instants, Pose{});
    for (size_t k = 0; k < cam.seen.size(); ++k)
      if (cam.start.view_used[k]) cam.used[cam.seen[k]] = true, cam.start_pose[cam.seen[k]] = cam.start.cam_from_board[k];
    cam.intrinsics = in.start_params.empty() ? cam.start.intrinsics.params : in.start_params;
  }
  return {};
}

// One numbering of a symmetric board (rig_numbering.hpp): each view of a camera c > 0 at an
// instant camera 0 used is renumbered to agree with camera 0's, and its start pose turned
// with it (a symmetric board renumbered is the same set of correspondences, so the start's
// intrinsics stand). Into *symmetry per camera and instant the symmetry applied (0: none);
// returns the number of views renumbered.
int align_numbering(const GridSpec& grid, std::vector<RigCameraInput>* rig, std::vector<Camera>* cams,
                    std::vector<std::vector<int>>* symmetry) {
  const size_t instants = (*rig)[0].views.size();
  symmetry->assign(rig->size(), std::vector<int>(instants, 0));
  const calib::BoardSymmetries symmetries = calib::board_symmetries(grid);
  if (symmetries.turn.size() < 2) return 0;
  auto start_poses = [&](const Camera& cam) {
    std::vector<std::optional<Eigen::Isometry3d>> poses(instants);
    for (size_t i = 0; i < instants; ++i)
      if (cam.used[i]) poses[i] = isometry_of(cam.start_pose[i]);
    return poses;
  };
  const auto cam0_from_board = start_poses((*cams)[0]);
  int renumbered = 0;
  for (size_t c = 1; c < rig->size(); ++c) {
    Camera& cam = (*cams)[c];
    (*symmetry)[c] = calib::choose_symmetries(symmetries, cam0_from_board, start_poses(cam));
    for (size_t i = 0; i < instants; ++i) {
      const int s = (*symmetry)[c][i];
      if (s == 0) continue;
      ViewObservation& v = (*rig)[c].views[i];
      v = calib::renumbered(v, symmetries.perm[static_cast<size_t>(s)]);
      cam.start_pose[i] = pose_of_isometry(isometry_of(cam.start_pose[i]) * symmetries.turn[static_cast<size_t>(s)].inverse());
      ++renumbered;
    }
  }
  return renumbered;
}

// Link the cameras: a maximum spanning tree over the number of shared instants, grown
// from camera 0; each new camera's cam_from_ref is the median over the shared instants of
// cam_from_board(new) * inverse(cam_from_board(linked)), times the linked one's. Sets each
// camera's cam_from_ref and returns them in *cam_from_ref.
Check link_cameras(const std::vector<RigCameraInput>& inputs, std::vector<Camera>* cams,
                   std::vector<Eigen::Isometry3d>* cam_from_ref) {
  const size_t instants = inputs[0].views.size();
  auto shared = [&](size_t a, size_t b) {
    std::vector<int> s;
    for (size_t i = 0; i < instants; ++i)
      if ((*cams)[a].used[i] && (*cams)[b].used[i]) s.push_back(static_cast<int>(i));
    return s;
  };
  std::vector<bool> linked(inputs.size(), false);
  cam_from_ref->assign(inputs.size(), Eigen::Isometry3d::Identity());
  linked[0] = true;
  for (size_t step = 1; step < inputs.size(); ++step) {
    size_t best_a = 0, best_b = 0, best_n = 0;
    for (size_t a = 0; a < inputs.size(); ++a)
      for (size_t b = 0; b < inputs.size(); ++b) {
        if (!linked[a] || linked[b]) continue;
        const size_t n = shared(a, b).size();
        if (n > best_n) best_a = a, best_b = b, best_n = n;
      }
    if (best_n == 0) {
      std::string unlinked;
      for (size_t b = 0; b < inputs.size(); ++b)
        if (!linked[b]) unlinked += (unlinked.empty() ? "'" : ", '") + inputs[b].name + "'";
      return failure(CalibrationStatus::invalid_input, "camera(s) " + unlinked +
                                                           " share no usable instant with camera 0 ('" +
                                                           inputs[0].name + "') or a camera linked to it");
    }
    std::vector<Eigen::Isometry3d> candidates;
    for (int i : shared(best_a, best_b))
      candidates.push_back(isometry_of((*cams)[best_b].start_pose[i]) * isometry_of((*cams)[best_a].start_pose[i]).inverse());
    (*cam_from_ref)[best_b] = median_pose(candidates) * (*cam_from_ref)[best_a];
    linked[best_b] = true;
  }
  for (size_t c = 1; c < inputs.size(); ++c) (*cams)[c].cam_from_ref = calib::pose6_of(pose_of_isometry((*cam_from_ref)[c]));
  return {};
}

// One board pose per instant: camera 0's where it saw the board, else the first camera's
// that did, through its cam_from_ref; the warp from camera 0's start.
Instants start_instants(const std::vector<Camera>& cams, const std::vector<Eigen::Isometry3d>& cam_from_ref,
                        size_t instants, const RigOptions& options) {
  Instants out;
  out.ref_from_board.assign(instants, calib::Pose6{});
  out.used.assign(instants, false);
  for (size_t i = 0; i < instants; ++i)
    for (size_t c = 0; c < cams.size() && !out.used[i]; ++c)
      if (cams[c].used[i]) {
        out.ref_from_board[i] = calib::pose6_of(pose_of_isometry(cam_from_ref[c].inverse() * isometry_of(cams[c].start_pose[i])));
        out.used[i] = true;
      }
  if (options.solve.board_warp && cams[0].start.calobject_warp_m.size() == 2)
    out.warp = {cams[0].start.calobject_warp_m[0], cams[0].start.calobject_warp_m[1]};
  return out;
}

// The joint problem's observations, pointing into cams, instants, inputs and object.
Joint joint_observations(const std::vector<RigCameraInput>& inputs, const std::vector<Eigen::Vector3d>& object,
                         std::vector<Camera>* cams, Instants* instants) {
  Joint joint;
  calib::Observations& obs = joint.obs;
  obs.object = &object;
  obs.warp = instants->warp.data();
  for (size_t c = 0; c < inputs.size(); ++c)
    for (size_t i = 0; i < instants->used.size(); ++i) {
      Camera& cam = (*cams)[c];
      if (!cam.used[i]) continue;
      const ViewObservation& v = inputs[c].views[i];
      obs.groups.push_back({&cam.spec, cam.intrinsics.data(), c == 0 ? nullptr : cam.cam_from_ref.data(),
                            instants->ref_from_board[i].data(), &v.points_px});
      std::vector<bool> in(object.size());
      for (size_t k = 0; k < object.size(); ++k) in[k] = v.observed(k);
      obs.inlier.push_back(in);
      joint.group_of.emplace_back(static_cast<int>(c), static_cast<int>(i));
    }
  return joint;
}

Columns parameter_columns(std::vector<Camera>* cams, Instants* instants, const RigOptions& options) {
  Columns k;
  const size_t n_cams = cams->size();
  k.intrinsics_col.assign(n_cams, 0);
  k.ref_col.assign(n_cams, -1);
  k.board_col.assign(instants->used.size(), -1);
  std::vector<bool>& held = k.cov.held;
  auto add = [&](double* block, int size, bool eliminate) {
    k.cov.blocks.push_back(block);
    k.cov.block_size.push_back(size);
    k.cov.eliminate.push_back(eliminate);
  };
  for (size_t c = 0; c < n_cams; ++c) {
    Camera& cam = (*cams)[c];
    k.intrinsics_col[c] = static_cast<int>(held.size());
    add(cam.intrinsics.data(), static_cast<int>(cam.intrinsics.size()), false);
    for (int p = 0; p < static_cast<int>(cam.intrinsics.size()); ++p) held.push_back(cam.fixed.count(p) > 0);
  }
  for (size_t c = 1; c < n_cams; ++c) {
    k.ref_col[c] = static_cast<int>(held.size());
    add((*cams)[c].cam_from_ref.data(), 6, false);
    held.insert(held.end(), 6, false);
  }
  for (size_t i = 0; i < instants->used.size(); ++i) {
    if (!instants->used[i]) continue;
    k.board_col[i] = static_cast<int>(held.size());
    add(instants->ref_from_board[i].data(), 6, true);
    held.insert(held.end(), 6, false);
  }
  k.warp_col = static_cast<int>(held.size());
  if (options.solve.board_warp) {
    add(instants->warp.data(), 2, false);
    held.insert(held.end(), 2, false);
  }
  k.total = static_cast<int>(held.size());
  return k;
}

// With outlier rounds on, a view the start cannot explain (a synchronisation slip, a
// misread grid: its RMS at the start above k times its camera's median view RMS) is
// dropped before the first solve, whose least squares it would otherwise drag away.
// Returns the (group, point) pairs it rejected.
std::vector<PointIndex> screen_start(const RigOptions& options, size_t n_cams, Joint* joint) {
  std::vector<PointIndex> rejected;
  if (!(options.solve.outlier_k_sigma > 0.0 && options.solve.max_outlier_rounds > 0)) return rejected;
  calib::Observations& obs = joint->obs;
  const size_t points = obs.object->size();
  const auto start_residuals = calib::evaluate_residuals(obs);
  std::vector<double> view_rms(obs.groups.size(), 0.0);
  std::vector<std::vector<double>> camera_rms(n_cams);
  for (size_t g = 0; g < obs.groups.size(); ++g) {
    double sq = 0.0;
    int cnt = 0;
    calib::add_group_sum_sq(obs, g, start_residuals, &sq, &cnt);
    view_rms[g] = cnt > 0 && std::isfinite(sq) ? std::sqrt(sq / cnt) : std::numeric_limits<double>::infinity();
    camera_rms[joint->group_of[g].first].push_back(view_rms[g]);
  }
  for (auto& v : camera_rms) std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  for (size_t g = 0; g < obs.groups.size(); ++g) {
    const std::vector<double>& rms = camera_rms[joint->group_of[g].first];
    const double median = rms[rms.size() / 2];
    if (!(view_rms[g] > std::max(options.solve.outlier_k_sigma * median, options.solve.outlier_min_px))) continue;
    for (size_t i = 0; i < points; ++i)
      if (obs.inlier[g][i]) obs.inlier[g][i] = false, rejected.push_back({static_cast<int>(g), static_cast<int>(i)});
  }
  return rejected;
}

// As calibrate(): the covariance (calib::scaled_inverse_jtj), fy tied to fx per camera with
// fix_aspect_ratio; empty when rank-deficient or without dof.
CompactCovariance rig_covariance(const calib::Observations& obs, const RigOptions& options,
                                 const std::vector<Camera>& cams, const Columns& columns, int residual_count,
                                 const std::vector<std::vector<Eigen::Vector2d>>& residuals, double* sigma_px) {
  std::vector<std::pair<int, double>> aspect_ties;
  for (size_t c = 0; c < cams.size(); ++c)
    if (cams[c].spec.aspect > 0.0) aspect_ties.emplace_back(columns.intrinsics_col[c], cams[c].spec.aspect);
  return calib::scaled_inverse_jtj(obs, options.solve, columns.cov, aspect_ties, residual_count, residuals, sigma_px);
}

// Each camera's inliers' RMS in the current solution (0 without inliers).
std::vector<double> joint_camera_rms(const Joint& joint, size_t n_cams) {
  const auto r = calib::evaluate_residuals(joint.obs);
  std::vector<double> sq(n_cams, 0.0);
  std::vector<int> count(n_cams, 0);
  for (size_t g = 0; g < joint.obs.groups.size(); ++g)
    calib::add_group_sum_sq(joint.obs, g, r, &sq[joint.group_of[g].first], &count[joint.group_of[g].first]);
  std::vector<double> rms(n_cams, 0.0);
  for (size_t c = 0; c < n_cams; ++c) rms[c] = count[c] > 0 ? std::sqrt(sq[c] / count[c]) : 0.0;
  return rms;
}

// The joint solve: the outlier rounds, then the last solve (with the covariance when
// asked). Cameras with different noise (RGB and thermal) are weighted by it, relative to
// camera 0's: first from each camera's start RMS, then, after the outlier rounds, from its
// inliers' RMS in the joint solution, for the last solve (and the covariance).
Solution solve_joint(const RigOptions& options, std::vector<Camera>* cams, const Columns& columns, Joint* joint,
                     std::vector<PointIndex> rejected) {
  Solution out;
  calib::Observations& obs = joint->obs;
  const bool bias_model = options.solve.bias == BiasCorrection::model;
  int residual_count = 0;
  auto solve = [&] {
    ceres::Problem problem;
    residual_count = calib::add_residuals(obs, options.solve, false, &problem);
    for (Camera& cam : *cams)
      calib::hold_params(cam.intrinsics.data(), static_cast<int>(cam.intrinsics.size()), cam.fixed, &problem);
    ceres::Solve(calib::solver_options(options.solve, bias_model, calib::Precision::full), &problem, &out.summary);
    return out.summary;
  };
  std::vector<double> camera_rms(cams->size(), 0.0);
  for (size_t c = 0; c < cams->size(); ++c) camera_rms[c] = (*cams)[c].start.rms_reprojection_error_px;
  auto set_weights = [&] {
    if (!options.weight_by_camera_noise) return;
    for (size_t g = 0; g < obs.groups.size(); ++g) {
      const double w = camera_rms[0] / camera_rms[joint->group_of[g].first];
      obs.groups[g].weight = std::isfinite(w) && w > 0.0 ? w : 1.0;
    }
  };
  set_weights();
  const std::vector<PointIndex> rounds =
      calib::refine_with_outlier_rounds(options.solve, &obs, solve);
  rejected.insert(rejected.end(), rounds.begin(), rounds.end());
  camera_rms = joint_camera_rms(*joint, cams->size());
  set_weights();
  solve();
  out.rejected = std::move(rejected);
  out.residuals = calib::evaluate_residuals(obs);
  if (options.solve.compute_covariance)
    out.covariance =
        rig_covariance(obs, options, *cams, columns, residual_count, out.residuals, &out.observation_sigma_px);
  return out;
}

// Whether group g has a residual left (not every point screened or rejected).
bool has_inlier(const Joint& joint, size_t g) {
  const std::vector<bool>& in = joint.obs.inlier[g];
  return std::find(in.begin(), in.end(), true) != in.end();
}

// After the last rejection: an instant no camera's view of which has an inlier left is not
// used (its board pose has no residual; the covariance holds it, inverse_jtj).
void drop_unobserved_instants(const Joint& joint, Instants* instants) {
  std::vector<bool> observed(instants->used.size(), false);
  for (size_t g = 0; g < joint.obs.groups.size(); ++g)
    if (has_inlier(joint, g)) observed[joint.group_of[g].second] = true;
  for (size_t i = 0; i < observed.size(); ++i) instants->used[i] = instants->used[i] && observed[i];
}

// Camera c's covariance over [intrinsics, cam_from_board per used instant, warp]:
// A Sigma A^T with A the derivative of those in the joint parameters; into *r its compact,
// full and intrinsics' covariance and sigmas, the warp's sigma, and into *out the
// cam_from_ref sigmas.
void camera_covariance(size_t c, const Camera& cam, const std::vector<int>& used, const Instants& instants,
                       const Columns& columns, const CompactCovariance& covariance, const RigOptions& options,
                       RigCameraResult* out) {
  CalibrationResult& r = out->calibration;
  const int n = static_cast<int>(cam.intrinsics.size());
  const int m = n + 6 * static_cast<int>(used.size()) + (options.solve.board_warp ? 2 : 0);
  std::vector<Eigen::Triplet<double>> entries;  // A: sparse, at most 12 entries a row
  for (int i = 0; i < n; ++i) entries.emplace_back(i, columns.intrinsics_col[c] + i, 1.0);
  for (size_t k = 0; k < used.size(); ++k) {
    const int row = n + 6 * static_cast<int>(k);
    const int board_col = columns.board_col[used[k]];
    if (c == 0) {
      for (int i = 0; i < 6; ++i) entries.emplace_back(row + i, board_col + i, 1.0);
      continue;
    }
    const Eigen::Matrix<double, 6, 12> j = compose_jacobian(cam.cam_from_ref, instants.ref_from_board[used[k]]);
    for (int i = 0; i < 6; ++i)
      for (int q = 0; q < 6; ++q) {
        entries.emplace_back(row + i, columns.ref_col[c] + q, j(i, q));
        entries.emplace_back(row + i, board_col + q, j(i, 6 + q));
      }
  }
  if (options.solve.board_warp)
    for (int i = 0; i < 2; ++i) entries.emplace_back(m - 2 + i, columns.warp_col + i, 1.0);
  Eigen::SparseMatrix<double, Eigen::RowMajor> a(m, columns.total);
  a.setFromTriplets(entries.begin(), entries.end());
  calib::fill_covariance_results(calib::transformed_covariance(covariance, a), n, options.solve.board_warp, &r);
  if (c > 0) {
    const Eigen::MatrixXd ref = covariance_block(covariance, columns.ref_col[c], 6);
    for (int k = 0; k < 6; ++k) out->cam_from_ref_stddev[k] = std::sqrt(std::max(0.0, ref(k, k)));
  }
}

// The results: the rig's status and figures, and per camera its calibration over the
// instants it used.
RigCameraResult camera_result(size_t c, const RigCameraInput& input, const Camera& cam, const Joint& joint,
                              const Instants& instants, const Columns& columns, const Solution& solution,
                              const GridSpec& grid, const RigOptions& options, const RigResult& rig) {
  const calib::Observations& obs = joint.obs;
  const std::vector<Eigen::Vector3d>& object = *obs.object;
  RigCameraResult out;
  out.name = input.name;
  out.cam_from_ref = c == 0 ? Pose{} : calib::pose_of(cam.cam_from_ref);
  CalibrationResult& r = out.calibration;
  r.status = rig.status;
  r.converged = rig.converged;
  r.intrinsics = {cam.options.model, input.width, input.height, cam.intrinsics};
  if (cam.spec.aspect > 0.0) r.intrinsics.params[1] = r.intrinsics.params[0] * cam.spec.aspect;
  r.solver_summary = rig.solver_summary;
  r.iterations = rig.iterations;
  // The joint sigma is in camera 0's units (the residuals are weighted relative to it).
  for (size_t g = 0; g < obs.groups.size(); ++g)
    if (joint.group_of[g].first == static_cast<int>(c)) {
      r.observation_sigma_px = rig.observation_sigma_px / obs.groups[g].weight;
      break;
    }
  std::vector<int> used;
  std::vector<Pose> poses;
  std::vector<std::vector<Eigen::Vector2d>> res;
  std::vector<std::vector<bool>> inlier;
  for (size_t g = 0; g < obs.groups.size(); ++g) {
    if (joint.group_of[g].first != static_cast<int>(c) || !has_inlier(joint, g)) continue;  // a view dropped whole: unused
    const int i = joint.group_of[g].second;
    used.push_back(i);
    calib::Pose6 p = instants.ref_from_board[i];
    if (c > 0) calib::compose_poses(cam.cam_from_ref.data(), instants.ref_from_board[i].data(), p.data());
    poses.push_back(calib::pose_of(p));
    res.push_back(solution.residuals[g]);
    inlier.push_back(obs.inlier[g]);
  }
  for (const PointIndex& o : solution.rejected)
    if (joint.group_of[o.view].first == static_cast<int>(c)) r.outliers.push_back({joint.group_of[o.view].second, o.point});
  if (!solution.covariance.empty())
    camera_covariance(c, cam, used, instants, columns, solution.covariance, options, &out);
  if (options.solve.board_warp) r.calobject_warp_m = {instants.warp[0], instants.warp[1]};
  calib::fill_view_results(input.views, used, poses, res, inlier, object, grid.radius_m, &r);
  std::ostringstream cm;
  cm << "rig solve: " << used.size() << " of " << instants.used.size() << " instants, RMS "
     << r.rms_reprojection_error_px << " px, " << r.outliers.size() << " outliers";
  r.message = cm.str();
  return out;
}

void fill_results(const std::vector<RigCameraInput>& inputs, const GridSpec& grid, const RigOptions& options,
                  const std::vector<Camera>& cams, const Joint& joint, const Instants& instants,
                  const Columns& columns, const Solution& solution, RigResult* result) {
  std::ostringstream msg;
  result->status = calib::status_of(solution.summary, options.solve.max_iterations, &msg);
  result->converged = result->status == CalibrationStatus::converged;
  result->solver_summary = solution.summary.BriefReport();
  result->iterations = static_cast<int>(solution.summary.iterations.size());
  result->observation_sigma_px = solution.observation_sigma_px;
  result->instant_used = instants.used;
  for (size_t i = 0; i < instants.used.size(); ++i)
    if (instants.used[i]) result->ref_from_board.push_back(calib::pose_of(instants.ref_from_board[i]));
    else result->ref_from_board.push_back(Pose{});
  for (size_t c = 0; c < inputs.size(); ++c)
    result->cameras.push_back(
        camera_result(c, inputs[c], cams[c], joint, instants, columns, solution, grid, options, *result));
  // Over every camera's inliers: the groups are camera-first.
  double total_sq = 0.0;
  int total_n = 0;
  for (size_t g = 0; g < joint.obs.groups.size(); ++g) calib::add_group_sum_sq(joint.obs, g, solution.residuals, &total_sq, &total_n);
  result->rms_reprojection_error_px = total_n > 0 ? std::sqrt(total_sq / total_n) : 0.0;
  int used_instants = 0;
  for (bool u : instants.used) used_instants += u ? 1 : 0;
  msg << "; " << inputs.size() << " cameras, " << used_instants << " of " << instants.used.size() << " instants, RMS "
      << result->rms_reprojection_error_px << " px, " << solution.rejected.size() << " outliers";
  if (options.solve.compute_covariance && solution.covariance.empty()) msg << "; covariance unavailable (rank-deficient)";
  result->message = msg.str();
}

}  // namespace

bool RigOptions::IsValid(std::string* error) const {
  CalibrationOptions lens;  // the model and fix_* are per camera: checked there
  lens.model = CameraModel::opencv8;
  return with_lens(solve, lens).IsValid(error);
}

RigResult calibrate_rig(const std::vector<RigCameraInput>& inputs, const GridSpec& grid, const RigOptions& options) {
  RigResult result;
  auto fail = [&](const Check& check) {
    result.status = check.status;
    result.message = check.message;
    return result;
  };
  const Check inputs_ok = check_inputs(inputs, grid, options);
  if (!inputs_ok.ok) return fail(inputs_ok);
  const std::vector<Eigen::Vector3d> object = grid_object_points(grid);

  std::vector<Camera> cams;
  const Check started = start_cameras(inputs, grid, options, object, &cams);
  if (!started.ok) return fail(started);
  std::vector<RigCameraInput> rig = inputs;  // the views as solved: renumbered where the board is symmetric
  std::vector<std::vector<int>> symmetry;
  result.renumbered = align_numbering(grid, &rig, &cams, &symmetry);
  std::vector<Eigen::Isometry3d> cam_from_ref;
  const Check linked = link_cameras(rig, &cams, &cam_from_ref);
  if (!linked.ok) return fail(linked);
  Instants instants = start_instants(cams, cam_from_ref, rig[0].views.size(), options);

  // The joint problem; cams and instants hold its parameters, which joint and columns
  // point into.
  Joint joint = joint_observations(rig, object, &cams, &instants);
  const Columns columns = parameter_columns(&cams, &instants, options);
  std::vector<PointIndex> rejected = screen_start(options, cams.size(), &joint);
  const Solution solution = solve_joint(options, &cams, columns, &joint, std::move(rejected));
  drop_unobserved_instants(joint, &instants);

  fill_results(rig, grid, options, cams, joint, instants, columns, solution, &result);
  for (size_t c = 0; c < rig.size(); ++c) {
    result.cameras[c].views = std::move(rig[c].views);
    result.cameras[c].view_symmetry = std::move(symmetry[c]);
  }
  return result;
}

}  // namespace circlecal
