// align_rig_views(): one numbering of the board across a rig's cameras (rig_align.hpp).
#include <circlecal/rig_align.hpp>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <optional>

namespace circlecal {
namespace {

Eigen::Isometry3d iso(const Pose& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = rotation_matrix(p.rotation_rad);
  t.translation() = p.translation_m;
  return t;
}

// The board-frame rotation of symmetry `s`: by `angle` about the grid's centre, in its plane.
Eigen::Isometry3d board_turn(const Eigen::Vector3d& centre, double angle) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = centre - t.linear() * centre;
  return t;
}

Eigen::Vector3d grid_centre(const std::vector<Eigen::Vector3d>& obj) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : obj) mean += p;
  return mean / static_cast<double>(obj.size());
}

}  // namespace

RigAlignment align_rig_views(const std::vector<RigCameraInput>& cameras, const GridSpec& grid,
                             const CalibrationOptions& solve) {
  RigAlignment out;
  out.cameras = cameras;
  for (const RigCameraInput& c : cameras) out.symmetry.emplace_back(c.views.size(), 0);
  if (cameras.size() < 2 || !grid.IsValid(nullptr)) return out;
  const std::vector<std::vector<int>> syms = grid_symmetries(grid);
  if (syms.size() < 2) return out;
  const std::vector<Eigen::Vector3d> obj = grid_object_points(grid);
  const Eigen::Vector3d centre = grid_centre(obj);
  std::vector<Eigen::Isometry3d> turns;  // S_s: obj[k] -> obj[perm_s[k]]
  for (const auto& perm : syms) {
    // The angle of this symmetry, from where it sends a point off the centre.
    std::size_t k = 0;
    while (k + 1 < obj.size() && (obj[k] - centre).norm() < 1e-9) ++k;
    const Eigen::Vector3d a = obj[k] - centre, b = obj[static_cast<std::size_t>(perm[k])] - centre;
    turns.push_back(board_turn(centre, std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b))));
  }
  double board_size = 0.0;
  for (const auto& p : obj) board_size = std::max(board_size, (p - centre).norm());
  board_size *= 2.0;

  // Board poses per camera and instant, each camera alone.
  const std::size_t instants = cameras[0].views.size();
  std::vector<std::vector<std::optional<Eigen::Isometry3d>>> pose(cameras.size());
  for (std::size_t c = 0; c < cameras.size(); ++c) {
    pose[c].assign(instants, std::nullopt);
    if (cameras[c].views.size() != instants) return out;  // calibrate_rig reports it
    CalibrationOptions o = solve;
    o.model = cameras[c].options.model;
    o.fixed_params = cameras[c].options.fixed_params;
    o.fix_principal_point = cameras[c].options.fix_principal_point;
    o.fix_aspect_ratio = cameras[c].options.fix_aspect_ratio;
    o.fix_k3 = cameras[c].options.fix_k3;
    o.compute_covariance = false;
    o.bias = BiasCorrection::none;
    o.outlier_k_sigma = 0.0;
    std::vector<ViewObservation> seen;
    std::vector<std::size_t> at;
    for (std::size_t i = 0; i < instants; ++i)
      if (!cameras[c].views[i].points_px.empty()) seen.push_back(cameras[c].views[i]), at.push_back(i);
    const CalibrationResult r = calibrate(seen, grid, cameras[c].width, cameras[c].height, o);
    if (r.status != CalibrationStatus::converged && r.status != CalibrationStatus::not_converged) continue;
    for (std::size_t k = 0; k < at.size(); ++k)
      if (r.view_used[k]) pose[c][at[k]] = iso(r.cam_from_board[k]);
  }

  auto distance = [&](const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
    const double angle = Eigen::AngleAxisd(a.rotation().transpose() * b.rotation()).angle();
    const double shift = (a.translation() - b.translation()).norm();
    return std::max(angle / (5.0 * M_PI / 180.0), shift / (0.1 * board_size));  // <= 1: agree
  };
  for (std::size_t c = 1; c < cameras.size(); ++c) {
    // Candidates cam_c_from_cam_0 per shared instant and symmetry.
    std::vector<std::size_t> shared;
    std::vector<std::vector<Eigen::Isometry3d>> cand;
    for (std::size_t i = 0; i < instants; ++i) {
      if (!pose[0][i] || !pose[c][i]) continue;
      shared.push_back(i);
      std::vector<Eigen::Isometry3d> per;
      for (const Eigen::Isometry3d& S : turns) per.push_back(*pose[c][i] * S.inverse() * pose[0][i]->inverse());
      cand.push_back(per);
    }
    if (shared.empty()) continue;
    // The consensus: the candidate most instants agree with under some symmetry.
    std::size_t best_i = 0, best_s = 0;
    int best_votes = -1;
    for (std::size_t i = 0; i < cand.size(); ++i)
      for (std::size_t s = 0; s < turns.size(); ++s) {
        int votes = 0;
        for (std::size_t j = 0; j < cand.size(); ++j) {
          double d = INFINITY;
          for (const auto& q : cand[j]) d = std::min(d, distance(cand[i][s], q));
          votes += d <= 1.0 ? 1 : 0;
        }
        if (votes > best_votes) best_votes = votes, best_i = i, best_s = s;
      }
    const Eigen::Isometry3d consensus = cand[best_i][best_s];
    for (std::size_t j = 0; j < shared.size(); ++j) {
      std::size_t pick = 0;
      double d_pick = INFINITY;
      for (std::size_t s = 0; s < turns.size(); ++s)
        if (const double d = distance(consensus, cand[j][s]); d < d_pick) d_pick = d, pick = s;
      if (pick == 0) continue;
      // Renumber: the point this camera called k is camera 0's perm[k].
      ViewObservation& v = out.cameras[c].views[shared[j]];
      const ViewObservation old = v;
      const std::vector<int>& perm = syms[pick];
      for (std::size_t k = 0; k < perm.size(); ++k) {
        v.points_px[static_cast<std::size_t>(perm[k])] = old.points_px[k];
        if (!old.present.empty()) v.present[static_cast<std::size_t>(perm[k])] = old.present[k];
      }
      out.symmetry[c][shared[j]] = static_cast<int>(pick);
      ++out.renumbered;
    }
  }
  return out;
}

}  // namespace circlecal
