# BoofCV's Sony DSC-HX5V photographs of a hexagonal circle grid (640x480 JPEG, 7 views):
# The grid is BoofCV's own calibration_target.yaml (CIRCLE_HEXAGONAL, numRows 24, numCols 28,
# read as our hexagonal:12x28; docs/conventions.md). Its dot diameter 1.0 and centre
# distance 1.2 are in BoofCV's arbitrary unit, here centimetres (unit_m); the scale only
# sets the poses. Ours, equivalently:
#   grid: {kind: hexagonal, cols: 12, rows: 28, spacing_m: 0.012, radius_m: 0.005}
images: ["../../shared/data/real/boofcv-sony-hx5v/circle_hexagonal/*.jpg"]
grid: {from: ../../shared/data/real/boofcv-sony-hx5v/circle_hexagonal/calibration_target.yaml, unit_m: 0.01}
polarity: dark
camera: {model: opencv5}
bias: model
output: ../out/real_circle_hexagonal/
