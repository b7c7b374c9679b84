# A stereo rig (docs/rigs.md): images and lens per camera, everything else shared.
cameras:
  - name: left
    images: "left/*.png"
    camera: {model: opencv5, fix: [k3]}
    polarity: dark
  - {name: right, images: ["right/*.png"], camera: {model: fisheye4, fix: [principal_point]}}
pair_by: stem
grid: {kind: symmetric, cols: 7, rows: 5, spacing_m: 0.02, radius_m: 0.006}
polarity: auto
output: calib
truth: truth.json
max_iterations: 50
outliers: {k_sigma: 4}
loss: {kind: huber, scale_px: 1.0}
