# An asymmetric grid as OpenCV's acircles_pattern.png: 4 dots per row, 11 rows.
# spacing_m is OpenCV's squareSize (row pitch); dots in a row are 2*spacing apart.
images: "photos/acircles_*.jpg"    # a single pattern
grid: {kind: asymmetric, cols: 4, rows: 11, spacing_m: 0.02, radius_m: 0.007}
polarity: dark
locator: ellipse_moment
camera: {model: opencv5, fix: [k3, aspect_ratio]}
output: out/asymmetric
threads: 4
loss: {kind: cauchy, scale_px: 0.5}
