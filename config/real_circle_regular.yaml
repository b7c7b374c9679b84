# BoofCV's Sony DSC-HX5V photographs of a symmetric 10x8 circle grid (640x480 JPEG, 6
# views), from ../shared/data/real beside the project (not part of the repository; see
# ../shared/data/real/README.md for the licence and the known facts).
images: ["../../shared/data/real/boofcv-sony-hx5v/circle_regular/*.jpg"]
grid: {kind: symmetric, cols: 10, rows: 8, spacing_m: 0.025, radius_m: 0.0075}  # 1.5 cm dots, 2.5 cm apart
polarity: dark
camera: {model: opencv5}
bias: model
output: ../out/real_circle_regular/
