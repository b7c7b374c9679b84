# BoofCV's Sony DSC-HX5V photographs of a hexagonal circle grid (640x480 JPEG, 7 views):
# BoofCV's 24 x 28 CIRCLE_HEXAGONAL target is our hexagonal:12x28 (docs/conventions.md).
# Dot diameter 1.0, centre distance 1.2 in BoofCV's units; the scale only sets the poses.
images: ["../../shared/data/real/boofcv-sony-hx5v/circle_hexagonal/*.jpg"]
grid: {kind: hexagonal, cols: 12, rows: 28, spacing_m: 0.012, radius_m: 0.005}
polarity: dark
camera: {model: opencv5}
bias: model
output: ../out/real_circle_hexagonal/
