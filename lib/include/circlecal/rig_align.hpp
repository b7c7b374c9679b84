#pragma once
// The same board numbered the same way in every camera of a rig. order_grid() picks point
// 0 per image among the orders the pattern's rotational symmetry allows (docs/conventions.md),
// so at one instant two cameras may number the same board differently (a symmetric grid's
// 180 degree turn): a rig solve would then see an impossible board. align_rig_views()
// renumbers each camera's views to agree with camera 0's.

#include <circlecal/rig.hpp>

#include <vector>

namespace circlecal {

struct RigAlignment {
  std::vector<RigCameraInput> cameras;  // the input, views renumbered
  // Per camera, per instant: the index into grid_symmetries() applied (0: unchanged).
  std::vector<std::vector<int>> symmetry;
  int renumbered = 0;  // views renumbered
};

// For a grid with symmetry: calibrates each camera alone (calibrate(), no covariance, no
// bias model: only its board poses are used) (grid_symmetries(), grid.hpp), then for each camera c > 0 and each instant
// it shares with camera 0 chooses the symmetry under which the relative pose
// cam_c_from_cam_0 agrees with the consensus over the shared instants (the candidate that
// most instants agree with: rotation within 5 degrees, translation within 10% of the
// board's size), and renumbers that view (point k becomes point perm[k]). Views of
// instants camera 0 did not see, and cameras a calibration alone fails for, stay as they
// are (calibrate_rig then reports them). Without symmetry it returns the input unchanged
// and solves nothing.
RigAlignment align_rig_views(const std::vector<RigCameraInput>& cameras, const GridSpec& grid,
                             const CalibrationOptions& solve);

}  // namespace circlecal
