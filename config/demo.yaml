# The rendered demo set (data/demo): a 10x8 symmetric board with renderer truth.
# Paths are relative to this file's directory.
images: ["../data/demo/view_*.png"]   # globs or files; a single string is also accepted
grid:
  kind: symmetric      # symmetric | asymmetric | hexagonal (docs/conventions.md)
  cols: 10             # dots per row
  rows: 8              # rows
  spacing_m: 0.025     # centre distance, metres
  radius_m: 0.0075     # dot radius, metres
  warp: false          # optional: true solves mrcal's 2-parameter board warp (calobject_warp), reported in mm
polarity: auto         # dark | light | auto
locator: model_centroid  # see locator_names(); or 'locators: [a, b]' to compare
camera:
  model: opencv5       # pinhole | opencv4 | opencv5 | opencv8 | fisheye4
  fix: []              # e.g. [k3]; principal_point, aspect_ratio, tangential, k1..k6, p1, p2
output: ../out/demo/   # directory for the results
truth: ../data/demo/truth.json   # optional: renderer truth, for error against ground truth
threads: 0             # optional: 0 = all cores
allow_truncated: false # optional: true reads truncated/corrupt images with a warning (docs/errors.md)
outliers: {k_sigma: 4, max_rounds: 5}   # optional: drop points beyond k * RMS (and min_px, default 0.05 px), re-solve
loss: {kind: huber, scale_px: 1.0}      # optional: none | huber | cauchy
bias: model            # optional: model (default; docs/bias_model.md) | none
detection: {partial: true}  # optional: also use views with dots missing where every found dot's index is unambiguous (default true)
uncertainty_range_m: null  # optional: range (m) of the projection uncertainty; null = infinity (mrcal's default)
