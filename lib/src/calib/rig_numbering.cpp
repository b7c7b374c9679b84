// One numbering of a symmetric board across a rig's cameras (rig_numbering.hpp).
#include "calib/rig_numbering.hpp"

#include <algorithm>
#include <cmath>

namespace circlecal::calib {

BoardSymmetries board_symmetries(const GridSpec& grid) {
  BoardSymmetries out;
  out.perm = grid_symmetries(grid);
  const std::vector<Eigen::Vector3d> obj = grid_object_points(grid);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : obj) centre += p;
  centre /= static_cast<double>(obj.size());
  for (const auto& p : obj) out.board_size_m = std::max(out.board_size_m, 2.0 * (p - centre).norm());
  for (const auto& perm : out.perm) {
    // The angle of this symmetry, from where it sends a point off the centre; the turn by
    // it about the grid's centre, in the board's plane.
    std::size_t k = 0;
    while (k + 1 < obj.size() && (obj[k] - centre).norm() < 1e-9) ++k;
    const Eigen::Vector3d a = obj[k] - centre, b = obj[static_cast<std::size_t>(perm[k])] - centre;
    const double angle = std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b));
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    t.translation() = centre - t.linear() * centre;
    out.turn.push_back(t);
  }
  return out;
}

std::vector<int> choose_symmetries(const BoardSymmetries& symmetries,
                                   const std::vector<std::optional<Eigen::Isometry3d>>& cam0_from_board,
                                   const std::vector<std::optional<Eigen::Isometry3d>>& cam_from_board) {
  const std::size_t instants = cam0_from_board.size();
  std::vector<int> out(instants, 0);
  if (symmetries.turn.size() < 2 || cam_from_board.size() != instants) return out;
  auto distance = [&](const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
    const double angle = Eigen::AngleAxisd(a.rotation().transpose() * b.rotation()).angle();
    const double shift = (a.translation() - b.translation()).norm();
    return std::max(angle / (5.0 * M_PI / 180.0), shift / (0.1 * symmetries.board_size_m));  // <= 1: agree
  };
  // Candidates cam_c_from_cam_0 per shared instant and symmetry.
  std::vector<std::size_t> shared;
  std::vector<std::vector<Eigen::Isometry3d>> cand;
  for (std::size_t i = 0; i < instants; ++i) {
    if (!cam0_from_board[i] || !cam_from_board[i]) continue;
    shared.push_back(i);
    std::vector<Eigen::Isometry3d> per;
    for (const Eigen::Isometry3d& s : symmetries.turn) per.push_back(*cam_from_board[i] * s.inverse() * cam0_from_board[i]->inverse());
    cand.push_back(per);
  }
  if (shared.empty()) return out;
  // The consensus: the candidate most instants agree with under some symmetry.
  std::size_t best_i = 0, best_s = 0;
  int best_votes = -1;
  for (std::size_t i = 0; i < cand.size(); ++i)
    for (std::size_t s = 0; s < symmetries.turn.size(); ++s) {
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
    double d_pick = INFINITY;
    for (std::size_t s = 0; s < symmetries.turn.size(); ++s)
      if (const double d = distance(consensus, cand[j][s]); d < d_pick) d_pick = d, out[shared[j]] = static_cast<int>(s);
  }
  return out;
}

ViewObservation renumbered(const ViewObservation& view, const std::vector<int>& perm) {
  ViewObservation out = view;
  for (std::size_t k = 0; k < perm.size() && k < view.points_px.size(); ++k) {
    out.points_px[static_cast<std::size_t>(perm[k])] = view.points_px[k];
    if (!view.present.empty()) out.present[static_cast<std::size_t>(perm[k])] = view.present[k];
  }
  return out;
}

}  // namespace circlecal::calib
