# A symmetric circle grid (OpenCV CALIB_CB_SYMMETRIC_GRID), comparing two locators.
images:
  - imgs/*.png
  - extra/view_01.png
grid: {kind: symmetric, cols: 10, rows: 7, spacing_m: 0.025, radius_m: 0.008}
polarity: dark                     # dark dots on a light background
locators: [model_fit, ellipse_moment]   # run both, for comparison
camera:
  model: opencv4
  fix: [tangential, principal_point]
output: out/symmetric
