"""The circlecal Python module against ground truth: the renderer, data/demo's truth.json and
round trips. Run by ctest (python_pytest) with PYTHONPATH=build/python."""

import json
import subprocess
import math
import os
from pathlib import Path

import numpy as np
import pytest

import circlecal

SOURCE = Path(os.environ.get("CIRCLECAL_SOURCE_DIR", Path(__file__).resolve().parents[2]))
# As in the C++ tests (tests/test_util.hpp): CIRCLECAL_DATA_DIR names the folder that holds
# real/ (what ../shared/data is); by default ../shared/data beside the project.
DATA = Path(os.environ.get("CIRCLECAL_DATA_DIR") or SOURCE.parent / "shared" / "data")
SONY = DATA / "real" / "boofcv-sony-hx5v"

# Tolerances, stated once.
NOISELESS_CENTRE_PX = 1e-3   # default locator on an exact, noise-free disk (measured ~1e-8 float, ~1e-4 uint8)
NOISY_CENTRE_PX = 0.05        # at SNR 40 dB (sigma 1 grey level for a contrast of 100)
DETECTED_VS_CENTROID_PX = 0.05  # detected grid points vs the rendered dots' true centroids
FX_REL = 2e-4                # calibrated fx vs the truth, relative (measured ~1e-5)


def opencv5_camera():
    return circlecal.Camera("opencv5", 640, 480, [560.0, 555.0, 322.0, 238.0, -0.2, 0.05, 0.0005, -0.0003, 0.0])


def test_errors_are_runtime_errors_and_locators_are_listed():
    assert issubclass(circlecal.Error, RuntimeError)
    assert circlecal.__version__.count(".") == 2
    names = circlecal.locator_names()
    assert circlecal.default_locator() in names
    assert "blob" in names


@pytest.mark.parametrize("dtype", ["float32", "float64", "uint8", "uint16"])
def test_locate_finds_a_rendered_disk_at_its_true_centre(dtype):
    centre = (31.37, 30.81)
    img = circlecal.render_disk(64, 64, centre, 12.0)  # 8-bit units, exact area sampling
    if dtype == "uint8":
        img = np.round(img).astype(np.uint8)
    elif dtype == "uint16":
        img = np.round(img * 257).astype(np.uint16)
    else:
        img = img.astype(dtype)
    r = circlecal.locate(img)
    assert len(r) == 1 and r.status == ["ok"] and r.ok.tolist() == [True]
    assert r.centers.shape == (1, 2) and r.centers.dtype == np.float64
    tol = NOISELESS_CENTRE_PX if dtype != "uint8" else 2 * NOISELESS_CENTRE_PX  # 8-bit rounding
    assert np.hypot(*(r.centers[0] - centre)) < tol
    assert abs(r.radii[0] - 12.0) < 0.05
    assert r.polarity == "dark"


def test_locate_reads_strided_and_fortran_order_arrays_by_their_indices():
    centre = (31.37, 25.81)
    img = circlecal.render_disk(64, 48, centre, 10.0)  # 48 rows x 64 columns
    transposed = circlecal.locate(img.T).centers[0]     # a strided view: x and y swap
    assert np.hypot(transposed[0] - centre[1], transposed[1] - centre[0]) < NOISELESS_CENTRE_PX
    fortran = circlecal.locate(np.asfortranarray(img)).centers[0]
    assert np.hypot(*(fortran - centre)) < NOISELESS_CENTRE_PX


def test_locate_every_method_on_a_noisy_disk():
    centre = (40.3, 41.7)
    img = circlecal.render_disk(80, 80, centre, 15.0, snr_db=40.0, seed=7)
    for method in ("model_fit", "ellipse_moment", "centroid"):
        r = circlecal.locate(img, method=method, polarity="dark")
        assert r.ok.all(), (method, r.messages)
        assert np.hypot(*(r.centers[0] - centre)) < NOISY_CENTRE_PX, method


def test_locate_dot_with_a_hint():
    centre = (30.6, 33.2)
    img = circlecal.render_disk(64, 64, centre, 10.0, dot_grey=200.0, background_grey=60.0)
    d = circlecal.locate_dot(img, 31.0, 33.0, 10.0, polarity="light")
    assert d.ok and d.status == "ok" and d.polarity == "light"
    assert np.hypot(*(d.center - centre)) < NOISELESS_CENTRE_PX
    assert abs(d.contrast - 140.0) < 1.0
    # A hint on a flat image is a status, not an exception.
    flat = np.full((64, 64), 100.0, dtype=np.float32)
    bad = circlecal.locate_dot(flat, 31.0, 33.0, 10.0)
    assert not bad.ok and bad.status != "ok" and bad.message


def test_detect_and_calibrate_points_recover_the_true_camera():
    cam = opencv5_camera()
    views = circlecal.render_grid(cam, "symmetric:10x8", 0.025, 0.0075, views=8, seed=3, snr_db=45.0, max_tilt_deg=50)
    assert len(views) == 8
    points = []
    for v in views:
        found, pts = circlecal.detect(v["image"], "symmetric:10x8", polarity="dark")
        if not found:  # small, steeply tilted dots may be missed; never a wrong order
            assert pts.shape == (0, 2)
            continue
        assert pts.shape == (80, 2)
        # canonical order: point k is the rendered dot k (up to the grid's 180-degree symmetry)
        err = np.hypot(*(pts - v["region_centroids"]).T)
        if err.max() > 5:
            err = np.hypot(*(pts[::-1] - v["region_centroids"]).T)
        assert err.max() < DETECTED_VS_CENTROID_PX
        points.append(pts)
    assert len(points) >= 6
    res = circlecal.calibrate_points(points, "symmetric:10x8", spacing_m=0.025, radius_m=0.0075,
                                     image_size=(640, 480), model="opencv5", bias="model")
    assert res.ok and res.status == "converged", res.message
    assert res.param_names[:4] == ["fx", "fy", "cx", "cy"]
    assert res.params.shape == (9,) and res.stddev.shape == (9,)
    truth = cam.params
    assert abs(res.params[0] / truth[0] - 1) < FX_REL
    assert abs(res.params[1] / truth[1] - 1) < FX_REL
    # sigma is honest: fx within 4 sigma of the truth
    assert abs(res.params[0] - truth[0]) < 4 * res.stddev[0] + 1e-9
    assert len(res.residuals) == len(points) and res.residuals[0].shape == (80, 2)
    # a V x N x 2 array is the same list of views
    again = circlecal.calibrate_points(np.stack(points), "symmetric:10x8", 0.025, 0.0075, (640, 480))
    np.testing.assert_array_equal(again.params, res.params)
    rms = math.sqrt(np.mean(np.concatenate([np.sum(r ** 2, axis=1) for r in res.residuals])))
    assert abs(rms - res.rms_px) < 1e-9 and res.rms_px < 0.05


def test_detect_reports_why_it_found_nothing():
    blank = np.full((120, 160), 128, dtype=np.uint8)
    r = circlecal.detect(blank, "symmetric:10x8")
    found, pts = r
    assert not found and not r and pts.shape == (0, 2)
    assert r.status == "no_dots" and r.message


def test_calibrate_config_runs_the_demo_against_its_truth(tmp_path):
    truth = json.loads((SOURCE / "data/demo/truth.json").read_text())
    res = circlecal.calibrate(str(SOURCE / "config/demo.yaml"), threads=2)
    assert res.ok, res.message
    assert len(res.images) == 12 and res.rejected == []
    true_params = truth["camera"]["params"]
    assert abs(res.params[0] / true_params[0] - 1) < FX_REL
    assert abs(res.params[1] / true_params[1] - 1) < FX_REL
    assert len(res.residuals) == 12
    assert not any(tmp_path.iterdir())  # nothing written unless asked
    out = tmp_path / "out"
    res2 = circlecal.calibrate(str(SOURCE / "config/demo.yaml"), threads=2, bias="none", out=str(out))
    # The CLI's outputs (the same pipeline), all together.
    names = sorted(p.name for p in out.iterdir())
    for f in ("camera.cameramodel", "camera.yaml", "camera_info.yaml", "report.json", "report.html", "detections.vnl",
              "residuals.png"):
        assert f in names, names
    assert not [n for n in names if ".tmp" in n or "staged" in n], names
    report = json.loads((out / "report.json").read_text())
    assert report["rms_reprojection_error_px"] == pytest.approx(res2.rms_px, rel=1e-12)
    assert report["rejected_images"] == []
    back = circlecal.read_camera(str(out / "camera.yaml"))
    np.testing.assert_array_equal(back.params, res2.params)


def test_camera_yaml_round_trip(tmp_path):
    cam = circlecal.Camera("opencv8", 1280, 1024, [1000.123456789012, 999.5, 640.25, 511.75,
                                                    -0.11, 0.021, 1e-4, -2e-4, 3e-3, 0.01, -0.002, 1e-5])
    path = tmp_path / "camera.yaml"
    circlecal.write_camera(str(path), cam, rms_px=0.25)
    back = circlecal.read_camera(str(path))
    assert back.model == "opencv8" and (back.width, back.height) == (1280, 1024)
    np.testing.assert_array_equal(back.params, cam.params)  # full precision


def test_read_camera_of_an_opencv_file_without_model(tmp_path):
    path = tmp_path / "cv.yaml"
    path.write_text("%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
                    "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                    "   data: [ 500., 0., 320., 0., 501., 240., 0., 0., 1. ]\n"
                    "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
                    "   data: [ -0.1, 0.01, 0., 0., 0.002 ]\n")
    cam = circlecal.read_camera(str(path))
    assert cam.model == "opencv5"
    np.testing.assert_array_equal(cam.params, [500, 501, 320, 240, -0.1, 0.01, 0, 0, 0.002])
    path.write_text("%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n")
    with pytest.raises(circlecal.Error, match=r"cv\.yaml(:\d+:\d+)?: camera_matrix: missing required key"):
        circlecal.read_camera(str(path))


def test_missing_files_raise_circlecal_error_naming_the_file(tmp_path):
    missing = str(tmp_path / "nothere.yaml")
    for call in (circlecal.read_camera, circlecal.calibrate, circlecal.read_image, circlecal.read_target):
        with pytest.raises(circlecal.Error) as e:
            call(missing)
        assert missing in str(e.value)


def test_bad_arguments_are_value_and_type_errors():
    img = np.zeros((32, 32), dtype=np.uint8)
    with pytest.raises(ValueError, match="2-D"):
        circlecal.locate(np.zeros((4, 4, 3), dtype=np.uint8))
    with pytest.raises(TypeError, match="dtype"):
        circlecal.locate(np.zeros((4, 4), dtype=bool))
    with pytest.raises(TypeError):
        circlecal.locate([[1, 2], [3, 4]])
    with pytest.raises(ValueError, match="NaN"):
        circlecal.locate(np.full((8, 8), np.nan))
    with pytest.raises(ValueError, match="unknown locator 'nope'"):
        circlecal.locate(img, method="nope")
    with pytest.raises(ValueError, match="polarity"):
        circlecal.detect(img, "symmetric:10x8", polarity="grey")
    with pytest.raises(ValueError, match="grid"):
        circlecal.detect(img, "square:3x3")
    with pytest.raises(ValueError, match=r"views\[0\]: 3 points, the grid symmetric:10x8 has 80"):
        circlecal.calibrate_points([np.zeros((3, 2))], "symmetric:10x8", 0.025, 0.0075, (640, 480))
    with pytest.raises(ValueError, match="N x 2"):
        circlecal.calibrate_points([np.zeros((80, 3))], "symmetric:10x8", 0.025, 0.0075, (640, 480))
    with pytest.raises(TypeError, match="views"):
        circlecal.calibrate_points(3, "symmetric:10x8", 0.025, 0.0075, (640, 480))
    with pytest.raises(ValueError, match="bias"):
        circlecal.calibrate_points([], "symmetric:10x8", 0.025, 0.0075, (640, 480), bias="maybe")
    with pytest.raises(ValueError, match="model"):
        circlecal.Camera("opencv6", 640, 480, [1, 1, 1, 1])
    with pytest.raises(ValueError, match="camera"):
        circlecal.Camera("opencv5", 640, 480, [1, 1, 1, 1])


def test_too_few_views_is_a_status_not_an_exception():
    pts = circlecal.grid_object_points("symmetric:4x3", 0.01)[:, :2] * 1000 + 100
    res = circlecal.calibrate_points([pts, pts], "symmetric:4x3", 0.01, 0.002, (640, 480))
    assert not res.ok and res.status == "too_few_views" and res.message


def test_boofcv_target_file_and_notation(tmp_path):
    path = tmp_path / "calibration_target.yaml"
    path.write_text("boofcv.alg.fiducial.calib.ConfigCalibrationTarget:\n  grid:\n    numRows: 24\n"
                    "    shapeDistance: 1.2\n    shapeSize: 1.0\n    numCols: 28\n  type: CIRCLE_HEXAGONAL\n")
    t = circlecal.read_target(str(path))
    assert t["format"] == "boofcv" and t["grid"] == "hexagonal:12x28"
    assert t["spacing"] == pytest.approx(1.2) and t["radius"] == pytest.approx(0.5) and not t["metric"]
    a = circlecal.grid_object_points("boofcv-hexagonal:24x28", 0.012)
    b = circlecal.grid_object_points("hexagonal:12x28", 0.012)
    np.testing.assert_array_equal(a, b)


@pytest.mark.skipif(not SONY.is_dir(), reason=f"no shared data at {SONY}")
def test_real_hexagonal_photograph_in_boofcv_notation():
    img = circlecal.read_image(str(SONY / "circle_hexagonal/image01.jpg"))
    r = circlecal.detect(img, "boofcv-hexagonal:24x28", polarity="dark")
    assert r.found, r.message
    assert r.points.shape == (336, 2) and r.grid == "hexagonal:12x28"


@pytest.mark.skipif(not SONY.is_dir(), reason=f"no shared data at {SONY}")
def test_real_calibration_with_boofcvs_own_target_file_agrees_with_its_chessboard(tmp_path):
    # BoofCV's calibration_target.yaml used as it is (unit_m: its unit is the centimetre;
    # the focal length does not depend on it), calibrated through calibrate(config). The
    # reference is BoofCV's own chessboard calibration of the same camera (chess/intrinsic.yaml);
    # tolerance: 2 sigma + 1% for zoom and focus drift between the sessions, as in
    # tests/real_calib_test.cpp.
    chess = (SONY / "chess/intrinsic.yaml").read_text()
    ref = {k: float(v) for k, v in (l.strip().split(": ") for l in chess.splitlines() if l.strip()[:3] in ("fx:", "fy:"))}
    target = SONY / "circle_hexagonal/calibration_target.yaml"
    cfg = tmp_path / "hex.yaml"
    cfg.write_text(f'images: ["{SONY}/circle_hexagonal/*.jpg"]\n'
                   f'grid: {{from: "{target}", unit_m: 0.01}}\n'
                   "polarity: dark\ncamera: {model: opencv5}\noutput: out\n")
    res = circlecal.calibrate(str(cfg), threads=2)
    assert res.ok, res.message
    assert len(res.images) == 7 and res.rms_px < 0.25
    for i, key in ((0, "fx"), (1, "fy")):
        assert abs(res.params[i] - ref[key]) < 2 * res.stddev[i] + 0.01 * ref[key], (key, res.params[i], ref[key])
    assert not (tmp_path / "out").exists()


def test_calibrate_rig_recovers_a_rendered_stereo_rig(tmp_path):
    # The CLI renders the rig (the module has no rig renderer); calibrate_rig runs the CLI's rig
    # pipeline on its rig.yaml. The right camera sits 0.08 m along the left's x, turned 4 deg.
    exe = Path(circlecal.__file__).resolve().parent.parent / "app" / "calib_circles"
    if not exe.exists():
        pytest.skip(f"calib_circles is not built beside the module ({exe})")
    rig = tmp_path / "rig"
    subprocess.run([str(exe), "render", "rig", "--out", str(rig), "--size", "640x480", "--views", "8",
                    "--grid", "symmetric:7x5", "--spacing-m", "0.02", "--radius-m", "0.006", "--baseline-m", "0.08",
                    "--toe-in-deg", "4", "--snr", "40", "--seed", "3"], check=True, capture_output=True)
    truth = json.loads((rig / "truth.json").read_text())
    out = tmp_path / "out"
    r = circlecal.calibrate_rig(str(rig / "rig.yaml"), threads=2, out=str(out))
    assert r.ok, r.message
    assert [c.name for c in r.cameras] == ["left", "right"]
    right = r["right"]
    true_t = np.array(truth["cameras"][1]["cam_from_ref"]["translation_m"])
    t = right.cam_from_ref["translation_m"]
    assert np.linalg.norm(t - true_t) < 1e-3  # 1 mm of an 80 mm baseline
    sigma = right.cam_from_ref_stddev
    assert sigma.shape == (6,) and np.all(sigma > 0) and np.all(np.isfinite(sigma))
    assert abs(np.linalg.norm(t - true_t)) < 10 * np.linalg.norm(sigma[3:]) + 1e-4
    assert r["left"].calibration.ok and r.rms_px < 0.2
    names = sorted(p.name for p in out.iterdir())
    for f in ("camera-left.cameramodel", "camera-right.yaml", "stereo.yaml", "report.json"):
        assert f in names, names
    with pytest.raises(KeyError):
        r["middle"]
    with pytest.raises(circlecal.Error, match="calibrate_rig"):
        circlecal.calibrate(str(rig / "rig.yaml"))
    with pytest.raises(circlecal.Error, match="calibrate"):
        circlecal.calibrate_rig(str(SOURCE / "config/demo.yaml"))
