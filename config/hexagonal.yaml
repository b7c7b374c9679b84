# BoofCV's CIRCLE_HEXAGONAL target (numRows 24, numCols 28) is hexagonal:12x28 here:
# 28 rows of 12 dots. spacing_m is the distance between neighbouring centres.
images: ["boofcv/*.jpg"]
grid:
  kind: hexagonal
  cols: 12
  rows: 28
  spacing_m: 0.024
  radius_m: 0.009
polarity: dark
camera:
  model: fisheye4      # a wide lens
  fix: []              # estimate everything
output: out/hexagonal
outliers: {k_sigma: 4}
bias: model            # default: model the measured centre (docs/bias_model.md); none: the projected centre
