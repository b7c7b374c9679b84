# A rendered stereo rig (docs/rigs.md). Render its images first, from the project root:
#   calib_circles render rig --out out/stereo_render --views 12 --snr 40
# then calibrate:
#   calib_circles calibrate --config config/stereo_demo.yaml
# Paths are relative to this file's directory.
cameras:                      # a rig: images and lens per camera; camera 0 is the reference
  - name: left                # unique, usable in file names: camera-left.yaml, camera-left.cameramodel, ...
    images: "../out/stereo_render/left/*.png"
    camera: {model: opencv5}  # the keys of a single camera's `camera:` (model, fix)
  - name: right
    images: "../out/stereo_render/right/*.png"
    camera: {model: opencv5, fix: []}
    polarity: dark            # optional: this camera's own polarity (default: the top level's)
pair_by: stem                 # order (default: the i-th images pair) | stem (left_07.png pairs with right_07.png)
grid: {kind: symmetric, cols: 9, rows: 7, spacing_m: 0.02, radius_m: 0.006}   # render's defaults
polarity: auto
output: ../out/stereo_demo/   # camera-NAME.*, stereo.yaml, report.json
truth: ../out/stereo_render/truth.json   # optional: the rig's truth (render rig), for the errors against it
max_iterations: 100           # optional: the joint solve's (a rig's cameras have none of their own)
outliers: {k_sigma: 4, max_rounds: 5}
bias: model
