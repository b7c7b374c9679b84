#pragma once
// One numbering of a symmetric board across a rig's cameras. order_grid() picks point 0
// per image among the orders the pattern's rotational symmetry allows (docs/conventions.md),
// so at one instant two cameras may number the same board differently (a symmetric grid's
// 180 degree turn): a rig solve would then see an impossible board. calibrate_rig() renumbers
// each camera's views to agree with camera 0's, from the cameras' start poses.

#include <circlecal/calibrate.hpp>
#include <circlecal/camera.hpp>
#include <circlecal/grid.hpp>

#include <Eigen/Geometry>

#include <optional>
#include <vector>

namespace circlecal::calib {

// The board's symmetries (grid_symmetries()) as permutations and as board-frame turns:
// turn[s] maps object point k to object point perm[s][k]. perm[0] is the identity.
struct BoardSymmetries {
  std::vector<std::vector<int>> perm;
  std::vector<Eigen::Isometry3d> turn;
  double board_size_m = 0.0;  // the grid's diameter
};
BoardSymmetries board_symmetries(const GridSpec& grid);

// Per instant, the symmetry to renumber camera c's view by so that it agrees with camera
// 0's numbering (0: as it is), given both cameras' cam_from_board from their own
// calibrations (nullopt: not seen or not used). The consensus cam_c_from_cam_0 is the
// candidate (instant x symmetry) that most instants agree with under some symmetry
// (rotation within 5 degrees, translation within 10% of the board's size); each shared
// instant takes the symmetry nearest it. Instants either camera lacks stay 0.
std::vector<int> choose_symmetries(const BoardSymmetries& symmetries,
                                   const std::vector<std::optional<Eigen::Isometry3d>>& cam0_from_board,
                                   const std::vector<std::optional<Eigen::Isometry3d>>& cam_from_board);

// The view renumbered by a symmetry: the point it called k becomes point perm[k].
ViewObservation renumbered(const ViewObservation& view, const std::vector<int>& perm);

}  // namespace circlecal::calib
