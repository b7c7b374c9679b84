// The `circlecal` Python module: NumPy arrays in and out over the library's free functions.
//
// Images are 2-D uint8 / uint16 / float32 / float64 arrays, row-major, pixel (row r, col c)
// centred at (x, y) = (c, r) (docs/conventions.md); uint16 is divided by 257 and floats are
// taken as grey values in 8-bit units, as read_image() does. Points are float64 N x 2 arrays
// of (x, y) pixels. circlecal::Error (files, configs) becomes circlecal.Error (a
// RuntimeError); bad arguments ValueError or TypeError. Long computations release the GIL.

#include "pipeline.hpp"
#include "rig_pipeline.hpp"

#include <circlecal/batch.hpp>
#include <circlecal/calib_io.hpp>
#include <circlecal/calibrate.hpp>
#include <circlecal/camera.hpp>
#include <circlecal/camera_file.hpp>
#include <circlecal/config.hpp>
#include <circlecal/dots.hpp>
#include <circlecal/error.hpp>
#include <circlecal/grid.hpp>
#include <circlecal/grid_detect.hpp>
#include <circlecal/image_io.hpp>
#include <circlecal/locate.hpp>
#include <circlecal/synth.hpp>
#include <circlecal/target_formats.hpp>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace py = pybind11;
using namespace circlecal;

namespace {

// ---- conversions -------------------------------------------------------------------------

template <typename T>
GrayImage image_from(const py::array& a, double scale) {
  const auto c = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(a);
  GrayImage img(static_cast<int>(c.shape(1)), static_cast<int>(c.shape(0)));
  const T* p = c.data();
  for (std::size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = static_cast<float>(static_cast<double>(p[i]) * scale);
  return img;
}

GrayImage to_image(const py::handle& obj) {
  if (!py::isinstance<py::array>(obj)) throw py::type_error("image: expected a 2-D NumPy array, got " + std::string(py::str(py::type::of(obj))));
  const py::array a = py::reinterpret_borrow<py::array>(obj);
  if (a.ndim() != 2) throw py::value_error("image: expected a 2-D (grey) array, got " + std::to_string(a.ndim()) + " dimensions");
  if (a.shape(0) < 1 || a.shape(1) < 1) throw py::value_error("image: empty array");
  if (a.shape(0) > 100000 || a.shape(1) > 100000) throw py::value_error("image: larger than 100000 pixels per side");
  GrayImage img;
  if (a.dtype().is(py::dtype::of<std::uint8_t>())) img = image_from<std::uint8_t>(a, 1.0);
  else if (a.dtype().is(py::dtype::of<std::uint16_t>())) img = image_from<std::uint16_t>(a, 1.0 / 257.0);
  else if (a.dtype().is(py::dtype::of<float>())) img = image_from<float>(a, 1.0);
  else if (a.dtype().is(py::dtype::of<double>())) img = image_from<double>(a, 1.0);
  else throw py::type_error("image: expected dtype uint8, uint16, float32 or float64, got " + std::string(py::str(a.dtype())));
  for (float v : img.pixels)
    if (!std::isfinite(v)) throw py::value_error("image: NaN or infinite pixel value");
  return img;
}

py::array_t<float> from_image(const GrayImage& img) {
  py::array_t<float> a({img.height, img.width});
  std::copy(img.pixels.begin(), img.pixels.end(), a.mutable_data());
  return a;
}

py::array_t<double> points_array(const std::vector<Eigen::Vector2d>& pts) {
  py::array_t<double> a({static_cast<py::ssize_t>(pts.size()), py::ssize_t{2}});
  auto m = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < pts.size(); ++i) m(i, 0) = pts[i].x(), m(i, 1) = pts[i].y();
  return a;
}

std::vector<Eigen::Vector2d> to_points(const py::handle& obj, const std::string& what) {
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  if (!a) throw py::type_error(what + ": expected an N x 2 array of numbers");
  if (a.ndim() != 2 || a.shape(1) != 2) throw py::value_error(what + ": expected an N x 2 array, got shape " + std::string(py::str(py::tuple(py::cast(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()))))));
  std::vector<Eigen::Vector2d> pts;
  const auto r = a.unchecked<2>();
  for (py::ssize_t i = 0; i < a.shape(0); ++i) {
    if (!std::isfinite(r(i, 0)) || !std::isfinite(r(i, 1))) throw py::value_error(what + ": point " + std::to_string(i) + " is not finite");
    pts.emplace_back(r(i, 0), r(i, 1));
  }
  return pts;
}

py::array_t<double> vector_array(const std::vector<double>& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

Polarity to_polarity(const std::string& s) {
  if (s == "dark") return Polarity::dark;
  if (s == "light") return Polarity::light;
  if (s == "auto") return Polarity::automatic;
  throw py::value_error("polarity: expected 'dark', 'light' or 'auto', got '" + s + "'");
}

const char* polarity_name(Polarity p) { return p == Polarity::dark ? "dark" : p == Polarity::light ? "light" : "auto"; }

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

std::string to_method(const std::optional<std::string>& method) {
  if (!method) return default_locator_name();
  if (!make_locator(*method)) throw py::value_error("method: unknown locator '" + *method + "' (" + join(locator_names()) + ")");
  return *method;
}

CameraModel to_model(const std::string& s) {
  const auto m = camera_model_from_string(s);
  if (!m) throw py::value_error("model: expected pinhole, opencv4, opencv5, opencv8 or fisheye4, got '" + s + "'");
  return *m;
}

BiasCorrection to_bias(const std::string& s) {
  if (s == "model") return BiasCorrection::model;
  if (s == "none") return BiasCorrection::none;
  throw py::value_error("bias: expected 'model' or 'none', got '" + s + "'");
}

GridSpec to_grid(const std::string& text, double spacing_m, double radius_m, bool need_size) {
  std::string why;
  const auto pattern = parse_grid_notation(text, &why);
  if (!pattern) throw py::value_error("grid: " + why);
  const GridSpec g{*pattern, spacing_m, radius_m};
  if (need_size && !g.IsValid(&why)) throw py::value_error("grid: " + why + " (spacing_m " + std::to_string(spacing_m) + ", radius_m " + std::to_string(radius_m) + ")");
  return g;
}

std::string grid_text(const GridSpec& g) {
  return std::string(to_string(g.kind)) + ":" + std::to_string(g.cols) + "x" + std::to_string(g.rows);
}

// ---- result objects ----------------------------------------------------------------------

struct PyLocate {  // locate(): every candidate dot
  py::array_t<double> centers, radii;
  py::array_t<bool> ok;
  std::vector<std::string> status, messages;
  std::string polarity;
};

struct PyDot {  // locate_dot(): one dot
  py::array_t<double> center;
  double radius = 0.0;
  bool ok = false;
  std::string status, message, polarity;
  double contrast = 0.0;
};

struct PyDetect {
  bool found = false;
  py::array_t<double> points;
  std::string status, message;
  int candidates = 0;
  std::string grid;
};

struct PyCalibration {
  CalibrationResult result;
  std::vector<std::string> images, rejected_images, rejected_reasons;
};

py::dict pose_dict(const Pose& p) {
  py::dict d;
  d["rotation_rad"] = vector_array({p.rotation_rad.x(), p.rotation_rad.y(), p.rotation_rad.z()});
  d["translation_m"] = vector_array({p.translation_m.x(), p.translation_m.y(), p.translation_m.z()});
  return d;
}

// ---- functions ---------------------------------------------------------------------------

PyLocate locate(const py::handle& image_obj, std::optional<std::string> method, const std::string& polarity,
                double min_radius_px, double max_radius_px) {
  const GrayImage image = to_image(image_obj);
  DotCandidateOptions opt;
  opt.polarity = to_polarity(polarity);
  opt.min_radius_px = min_radius_px;
  opt.max_radius_px = max_radius_px;
  std::string why;
  if (!opt.IsValid(&why)) throw py::value_error(why);
  const std::string name = to_method(method);
  std::vector<LocateResult> located;
  Polarity resolved = opt.polarity;
  {
    py::gil_scoped_release release;
    const DotCandidateResult cands = find_dot_candidates(image, opt);
    const auto locator = make_locator(name);
    for (const DotCandidate& d : cands.dots) located.push_back(locator->locate(image, d.hint));
    if (!cands.dots.empty()) resolved = cands.dots.front().hint.polarity;
  }
  PyLocate out;
  const auto n = static_cast<py::ssize_t>(located.size());
  out.centers = py::array_t<double>({n, py::ssize_t{2}});
  out.radii = py::array_t<double>(n);
  out.ok = py::array_t<bool>(n);
  auto c = out.centers.mutable_unchecked<2>();
  for (py::ssize_t i = 0; i < n; ++i) {
    const LocateResult& r = located[static_cast<std::size_t>(i)];
    c(i, 0) = r.ok() ? r.center_px.x() : std::numeric_limits<double>::quiet_NaN();
    c(i, 1) = r.ok() ? r.center_px.y() : std::numeric_limits<double>::quiet_NaN();
    out.radii.mutable_data()[i] = r.ok() ? r.radius_px : std::numeric_limits<double>::quiet_NaN();
    out.ok.mutable_data()[i] = r.ok();
    out.status.emplace_back(to_string(r.status));
    out.messages.push_back(r.message);
  }
  out.polarity = polarity_name(resolved);
  return out;
}

PyDot locate_dot(const py::handle& image_obj, double x, double y, double radius, std::optional<std::string> method,
                 const std::string& polarity) {
  const GrayImage image = to_image(image_obj);
  if (!std::isfinite(x) || !std::isfinite(y)) throw py::value_error("x, y: expected finite numbers");
  if (!(radius > 0.0) || !std::isfinite(radius)) throw py::value_error("radius: expected a positive number of pixels");
  DotHint hint;
  hint.center_px = {x, y};
  hint.radius_px = radius;
  hint.polarity = to_polarity(polarity);
  const std::string name = to_method(method);
  LocateResult r;
  {
    py::gil_scoped_release release;
    r = make_locator(name)->locate(image, hint);
  }
  PyDot out;
  out.center = vector_array({r.center_px.x(), r.center_px.y()});
  out.radius = r.radius_px;
  out.ok = r.ok();
  out.status = to_string(r.status);
  out.message = r.message;
  out.polarity = polarity_name(r.polarity);
  out.contrast = r.contrast;
  return out;
}

PyDetect detect(const py::handle& image_obj, const std::string& grid_str, const std::string& polarity,
                std::optional<std::string> method) {
  const GrayImage image = to_image(image_obj);
  const GridSpec grid = to_grid(grid_str, 0.0, 0.0, false);
  GridDetectOptions opt;
  opt.candidates.polarity = to_polarity(polarity);
  const GridLocators locators = make_grid_locators(to_method(method));
  GridObservation obs;
  {
    py::gil_scoped_release release;
    obs = detect_grid(image, grid, opt, *locators.locator, locators.fallback.get());
  }
  PyDetect out;
  out.found = obs.found();
  out.points = points_array(obs.found() ? obs.points_px : std::vector<Eigen::Vector2d>{});
  out.status = to_string(obs.status);
  out.message = obs.message;
  out.candidates = obs.candidates;
  out.grid = grid_text(grid);
  return out;
}

CalibrationOptions calibration_options(const std::string& model, const std::string& bias, bool fix_k3,
                                       bool fix_principal_point, bool fix_aspect_ratio, double outlier_k_sigma) {
  CalibrationOptions opt;
  opt.model = to_model(model);
  opt.bias = to_bias(bias);
  opt.fix_k3 = fix_k3;
  opt.fix_principal_point = fix_principal_point;
  opt.fix_aspect_ratio = fix_aspect_ratio;
  opt.outlier_k_sigma = outlier_k_sigma;
  std::string why;
  if (!opt.IsValid(&why)) throw py::value_error(why);
  return opt;
}

PyCalibration calibrate_points(const py::object& views_obj, const std::string& grid_str, double spacing_m, double radius_m,
                               std::pair<int, int> image_size, const std::string& model, const std::string& bias,
                               bool fix_k3, bool fix_principal_point, bool fix_aspect_ratio, double outlier_k_sigma) {
  const GridSpec grid = to_grid(grid_str, spacing_m, radius_m, true);
  if (image_size.first <= 0 || image_size.second <= 0) throw py::value_error("image_size: expected (width, height) > 0");
  if (py::isinstance<py::str>(views_obj) || !py::hasattr(views_obj, "__iter__"))
    throw py::type_error("views: expected a list of N x 2 point arrays (or a V x N x 2 array)");
  std::vector<ViewObservation> views;
  std::size_t v = 0;
  for (const py::handle view : views_obj) {
    ViewObservation obs{to_points(view, "views[" + std::to_string(v) + "]")};
    if (static_cast<int>(obs.points_px.size()) != grid.num_points())
      throw py::value_error("views[" + std::to_string(v) + "]: " + std::to_string(obs.points_px.size()) +
                            " points, the grid " + grid_text(grid) + " has " + std::to_string(grid.num_points()));
    views.push_back(std::move(obs));
    ++v;
  }
  const CalibrationOptions opt =
      calibration_options(model, bias, fix_k3, fix_principal_point, fix_aspect_ratio, outlier_k_sigma);
  PyCalibration out;
  py::gil_scoped_release release;
  out.result = calibrate(views, grid, image_size.first, image_size.second, opt);
  return out;
}

// The config's overrides from the keyword arguments: the locator, the bias (a rig's cameras
// take it from the top level: app/rig_pipeline.cpp), the threads.
RunConfig load_config_with(const std::string& config_path, const std::optional<std::string>& locator,
                           const std::optional<std::string>& bias, std::optional<int> threads) {
  RunConfig cfg = load_config(config_path);
  if (locator) cfg.locators = {to_method(locator)};
  if (bias) cfg.calibration.bias = to_bias(*bias);
  if (threads) {
    if (*threads < 0 || *threads > 256) throw py::value_error("threads: expected 0 (all cores) to 256");
    cfg.threads = *threads;
  }
  return cfg;
}

// `calib_circles calibrate` for one camera (app/pipeline.hpp, the CLI's own code): the
// config, detection over its images, the calibration; with `out`, every output the CLI
// writes, all together or none.
PyCalibration calibrate_config(const std::string& config_path, std::optional<std::string> locator,
                               std::optional<std::string> bias, std::optional<int> threads, std::optional<std::string> out) {
  RunConfig cfg = load_config_with(config_path, locator, bias, threads);
  if (cfg.is_rig()) throw Error(cfg.source + " lists cameras (a rig): use circlecal.calibrate_rig");
  PyCalibration r;
  py::gil_scoped_release release;
  const app::CalibrationRun run = app::run_calibration(cfg, std::string());
  if (out) app::write_outputs(run, cfg.grid, *out, "out");
  r.result = run.result;
  r.images = run.detection.used_paths;
  for (const RejectedImage& x : run.detection.rejected) r.rejected_images.push_back(x.path), r.rejected_reasons.push_back(x.reason);
  return r;
}

struct PyRigCamera {
  std::string name;
  PyCalibration calibration;
  Pose cam_from_ref;
  std::array<double, 6> cam_from_ref_stddev{};
};

struct PyRig {
  RigResult result;
  std::vector<PyRigCamera> cameras;
};

// `calib_circles calibrate` for a config that lists `cameras` (app/rig_pipeline.hpp).
PyRig calibrate_rig_config(const std::string& config_path, std::optional<std::string> locator,
                           std::optional<std::string> bias, std::optional<int> threads, std::optional<std::string> out) {
  RunConfig cfg = load_config_with(config_path, locator, bias, threads);
  if (!cfg.is_rig()) throw Error(cfg.source + " lists no cameras (one camera): use circlecal.calibrate");
  PyRig r;
  py::gil_scoped_release release;
  const app::RigRun run = app::run_rig_calibration(cfg);
  if (out) app::write_rig_outputs(run, cfg.grid, *out, "out");
  r.result = run.result;
  for (std::size_t c = 0; c < run.cameras.size(); ++c) {
    PyRigCamera cam;
    cam.name = run.result.cameras[c].name;
    cam.calibration.result = run.cameras[c].result;
    cam.calibration.images = run.cameras[c].detection.used_paths;
    cam.cam_from_ref = run.result.cameras[c].cam_from_ref;
    cam.cam_from_ref_stddev = run.result.cameras[c].cam_from_ref_stddev;
    r.cameras.push_back(std::move(cam));
  }
  return r;
}

CameraIntrinsics make_camera(const std::string& model, int width, int height, const std::vector<double>& params) {
  CameraIntrinsics c;
  c.model = to_model(model);
  c.width = width;
  c.height = height;
  c.params = params;
  std::string why;
  if (!c.IsValid(&why)) throw py::value_error("camera: " + why);
  return c;
}

void write_camera(const std::string& path, const CameraIntrinsics& camera, std::optional<double> rms_px) {
  std::string why;
  if (!camera.IsValid(&why)) throw py::value_error("camera: " + why);
  CalibrationResult r;
  r.intrinsics = camera;
  r.rms_reprojection_error_px = rms_px ? *rms_px : std::numeric_limits<double>::quiet_NaN();
  write_opencv_yaml(path, r);
}

py::list render_grid(const CameraIntrinsics& camera, const std::string& grid_str, double spacing_m, double radius_m,
                     int views, std::uint64_t seed, double snr_db, double max_tilt_deg, double blur_sigma_px) {
  std::string why;
  if (!camera.IsValid(&why)) throw py::value_error("camera: " + why);
  const GridSpec grid = to_grid(grid_str, spacing_m, radius_m, true);
  if (views < 1 || views > 1000) throw py::value_error("views: expected 1..1000");
  PoseSamplingOptions poses_opt;
  poses_opt.count = views;
  poses_opt.seed = seed;
  poses_opt.max_tilt_deg = max_tilt_deg;
  ViewRenderOptions render;
  render.noise.snr_db = snr_db;
  render.blur_sigma_px = blur_sigma_px;
  std::vector<Pose> poses;
  std::vector<RenderedView> rendered;
  {
    py::gil_scoped_release release;
    poses = sample_board_poses(camera, grid, poses_opt);
    for (std::size_t v = 0; v < poses.size(); ++v) {
      ViewRenderOptions o = render;
      o.noise.seed = seed * 1000003u + v;
      rendered.push_back(render_grid_view(camera, poses[v], grid, o));
    }
  }
  py::list out;
  for (std::size_t v = 0; v < rendered.size(); ++v) {
    std::vector<Eigen::Vector2d> projected, centroid;
    std::vector<bool> in_frame;
    for (const RenderedDot& d : rendered[v].dots) {
      projected.push_back(d.projected_center_px);
      centroid.push_back(d.region_centroid_px);
      in_frame.push_back(d.in_frame);
    }
    py::dict d;
    d["image"] = from_image(rendered[v].image);
    d["projected_centers"] = points_array(projected);
    d["region_centroids"] = points_array(centroid);
    d["in_frame"] = in_frame;
    d["cam_from_board"] = pose_dict(poses[v]);
    out.append(d);
  }
  return out;
}

py::array_t<float> render_disk_py(int width, int height, std::pair<double, double> center, double radius,
                                  double dot_grey, double background_grey, double snr_db, std::uint64_t seed,
                                  double blur_sigma_px) {
  if (width < 1 || height < 1 || width > 20000 || height > 20000) throw py::value_error("width, height: expected 1..20000");
  if (!(radius > 0.0)) throw py::value_error("radius: expected a positive number of pixels");
  DiskRenderOptions o;
  o.width = width;
  o.height = height;
  o.center_px = {center.first, center.second};
  o.radius_px = radius;
  o.dot_grey = dot_grey;
  o.background_grey = background_grey;
  o.noise.snr_db = snr_db;
  o.noise.seed = seed;
  o.blur_sigma_px = blur_sigma_px;
  GrayImage img;
  {
    py::gil_scoped_release release;
    img = render_disk(o);
  }
  return from_image(img);
}

py::dict read_target(const std::string& path) {
  const TargetFile t = read_target_file(path);
  py::dict d;
  d["format"] = t.format == TargetFormat::boofcv ? "boofcv" : "kalibr";
  d["grid"] = grid_text(t.grid);
  d["spacing"] = t.grid.spacing_m;
  d["radius"] = t.grid.radius_m;
  d["metric"] = t.metric;
  d["summary"] = t.summary;
  return d;
}

}  // namespace

PYBIND11_MODULE(circlecal, m) {
  m.doc() = "circlecal: circle-grid camera calibration (NumPy in, NumPy out). See README.md.";
  m.attr("__version__") = CIRCLECAL_VERSION;
  py::register_exception<Error>(m, "Error", PyExc_RuntimeError);

  py::class_<CameraIntrinsics>(m, "Camera", "A camera: model, image size and params (fx fy cx cy, then distortion, OpenCV order)")
      .def(py::init(&make_camera), py::arg("model"), py::arg("width"), py::arg("height"), py::arg("params"))
      .def_property_readonly("model", [](const CameraIntrinsics& c) { return std::string(to_string(c.model)); })
      .def_readonly("width", &CameraIntrinsics::width)
      .def_readonly("height", &CameraIntrinsics::height)
      .def_property_readonly("params", [](const CameraIntrinsics& c) { return vector_array(c.params); })
      .def_property_readonly("param_names", [](const CameraIntrinsics& c) { return parameter_names(c.model); })
      .def("__repr__", [](const CameraIntrinsics& c) {
        std::string s = "circlecal.Camera('" + std::string(to_string(c.model)) + "', " + std::to_string(c.width) + ", " +
                        std::to_string(c.height) + ", [";
        for (std::size_t i = 0; i < c.params.size(); ++i) s += (i ? ", " : "") + std::string(py::str(py::float_(c.params[i])));
        return s + "])";
      });

  py::class_<PyLocate>(m, "LocateResult", "Every candidate dot of an image, located")
      .def_readonly("centers", &PyLocate::centers, "N x 2 float64 (x, y) px; NaN where the locator failed")
      .def_readonly("radii", &PyLocate::radii)
      .def_readonly("ok", &PyLocate::ok)
      .def_readonly("status", &PyLocate::status)
      .def_readonly("messages", &PyLocate::messages)
      .def_readonly("polarity", &PyLocate::polarity)
      .def("__len__", [](const PyLocate& r) { return r.status.size(); });

  py::class_<PyDot>(m, "DotResult", "One located dot")
      .def_readonly("center", &PyDot::center)
      .def_readonly("radius", &PyDot::radius)
      .def_readonly("ok", &PyDot::ok)
      .def_readonly("status", &PyDot::status)
      .def_readonly("message", &PyDot::message)
      .def_readonly("polarity", &PyDot::polarity)
      .def_readonly("contrast", &PyDot::contrast);

  py::class_<PyDetect>(m, "DetectResult", "A grid detection; unpacks as (found, points)")
      .def_readonly("found", &PyDetect::found)
      .def_readonly("points", &PyDetect::points, "N x 2 float64 in canonical order (docs/conventions.md); 0 x 2 when not found")
      .def_readonly("status", &PyDetect::status)
      .def_readonly("message", &PyDetect::message)
      .def_readonly("candidates", &PyDetect::candidates)
      .def_readonly("grid", &PyDetect::grid)
      .def("__iter__", [](const PyDetect& r) { return py::iter(py::make_tuple(r.found, r.points)); })
      .def("__bool__", [](const PyDetect& r) { return r.found; });

  py::class_<PyCalibration>(m, "CalibrationResult", "A calibration: parameters, sigmas, residuals and status")
      .def_property_readonly("ok", [](const PyCalibration& r) { return r.result.ok(); })
      .def_property_readonly("status", [](const PyCalibration& r) { return std::string(to_string(r.result.status)); })
      .def_property_readonly("message", [](const PyCalibration& r) { return r.result.message; })
      .def_property_readonly("converged", [](const PyCalibration& r) { return r.result.converged; })
      .def_property_readonly("camera", [](const PyCalibration& r) { return r.result.intrinsics; })
      .def_property_readonly("model", [](const PyCalibration& r) { return std::string(to_string(r.result.intrinsics.model)); })
      .def_property_readonly("params", [](const PyCalibration& r) { return vector_array(r.result.intrinsics.params); })
      .def_property_readonly("param_names", [](const PyCalibration& r) { return parameter_names(r.result.intrinsics.model); })
      .def_property_readonly("stddev", [](const PyCalibration& r) { return vector_array(r.result.param_stddev); })
      .def_property_readonly("rms_px", [](const PyCalibration& r) { return r.result.rms_reprojection_error_px; })
      .def_property_readonly("view_rms_px", [](const PyCalibration& r) { return vector_array(r.result.view_rms_px); })
      .def_property_readonly("view_used", [](const PyCalibration& r) { return r.result.view_used; })
      .def_property_readonly("residuals", [](const PyCalibration& r) {
        py::list l;
        for (const auto& v : r.result.residuals_px) l.append(points_array(v));
        return l;
      }, "per view, N x 2 px (projected - observed)")
      .def_property_readonly("cam_from_board", [](const PyCalibration& r) {
        py::list l;
        for (const Pose& p : r.result.cam_from_board) l.append(pose_dict(p));
        return l;
      })
      .def_property_readonly("outliers", [](const PyCalibration& r) {
        std::vector<std::pair<int, int>> o;
        for (const PointIndex& p : r.result.outliers) o.emplace_back(p.view, p.point);
        return o;
      })
      .def_property_readonly("iterations", [](const PyCalibration& r) { return r.result.iterations; })
      .def_readonly("images", &PyCalibration::images, "calibrate(config): the images used, per view")
      .def_property_readonly("rejected", [](const PyCalibration& r) {
        std::vector<std::pair<std::string, std::string>> o;
        for (std::size_t i = 0; i < r.rejected_images.size(); ++i) o.emplace_back(r.rejected_images[i], r.rejected_reasons[i]);
        return o;
      }, "calibrate(config): (image, reason) of the listed images not used");

  py::class_<PyRigCamera>(m, "RigCamera", "One camera of a rig calibration")
      .def_readonly("name", &PyRigCamera::name)
      .def_readonly("calibration", &PyRigCamera::calibration, "its part of the joint solve (a CalibrationResult, views = instants)")
      .def_property_readonly("cam_from_ref", [](const PyRigCamera& c) { return pose_dict(c.cam_from_ref); },
                             "mrcal's rt_cam_ref: x_cam = R x_ref + t, camera 0 the reference")
      .def_property_readonly("cam_from_ref_stddev", [](const PyRigCamera& c) {
        return vector_array(std::vector<double>(c.cam_from_ref_stddev.begin(), c.cam_from_ref_stddev.end()));
      }, "sigma: rotation_rad x y z, translation_m x y z");

  py::class_<PyRig>(m, "RigResult", "A rig calibration: every camera, one status")
      .def_property_readonly("ok", [](const PyRig& r) { return r.result.ok(); })
      .def_property_readonly("status", [](const PyRig& r) { return std::string(to_string(r.result.status)); })
      .def_property_readonly("message", [](const PyRig& r) { return r.result.message; })
      .def_property_readonly("rms_px", [](const PyRig& r) { return r.result.rms_reprojection_error_px; })
      .def_property_readonly("renumbered", [](const PyRig& r) { return r.result.renumbered; },
                             "views renumbered to camera 0's numbering of a symmetric board")
      .def_readonly("cameras", &PyRig::cameras)
      .def("__getitem__", [](const PyRig& r, const std::string& name) {
        for (const PyRigCamera& c : r.cameras)
          if (c.name == name) return c;
        throw py::key_error("no camera named '" + name + "'");
      });

  m.def("locator_names", &locator_names, "The registered centre locators (the `method` names)");
  m.def("default_locator", &default_locator_name);
  m.def("locate", &locate, py::arg("image"), py::arg("method") = py::none(), py::arg("polarity") = "auto",
        py::arg("min_radius_px") = 3.0, py::arg("max_radius_px") = 0.0,
        "Finds the candidate dots of a 2-D image and locates each with `method` (default: the default locator).");
  m.def("locate_dot", &locate_dot, py::arg("image"), py::arg("x"), py::arg("y"), py::arg("radius"),
        py::arg("method") = py::none(), py::arg("polarity") = "auto", "Locates one dot near (x, y) px of about `radius` px.");
  m.def("detect", &detect, py::arg("image"), py::arg("grid"), py::arg("polarity") = "auto", py::arg("method") = py::none(),
        "Detects the grid 'KIND:COLSxROWS' (or boofcv-grid:/boofcv-hexagonal:ROWSxCOLS); unpacks as (found, points).");
  m.def("calibrate", &calibrate_config, py::arg("config_path"), py::arg("locator") = py::none(), py::arg("bias") = py::none(),
        py::arg("threads") = py::none(), py::arg("out") = py::none(),
        "Runs `calib_circles calibrate` for a one-camera config file (the CLI's own pipeline); with `out`, writes "
        "every output the CLI writes (camera.yaml, camera.cameramodel, report.json, plots, report.html, ...) into "
        "`out`, all together or none. Raises circlecal.Error when the calibration fails.");
  m.def("calibrate_rig", &calibrate_rig_config, py::arg("config_path"), py::arg("locator") = py::none(),
        py::arg("bias") = py::none(), py::arg("threads") = py::none(), py::arg("out") = py::none(),
        "Runs `calib_circles calibrate` for a rig config (one with `cameras:`); with `out`, writes the rig's outputs "
        "(camera-NAME.*, stereo.yaml for two cameras, report.json) into `out`, all together or none.");
  m.def("calibrate_points", &calibrate_points, py::arg("views"), py::arg("grid"), py::arg("spacing_m"), py::arg("radius_m"),
        py::arg("image_size"), py::arg("model") = "opencv5", py::arg("bias") = "model", py::arg("fix_k3") = false,
        py::arg("fix_principal_point") = false, py::arg("fix_aspect_ratio") = false, py::arg("outlier_k_sigma") = 0.0,
        "Calibrates from a list of N x 2 point arrays in canonical order; image_size = (width, height).");
  m.def("read_camera", [](const std::string& path) { return read_camera_file(path); }, py::arg("path"),
        "Reads an OpenCV FileStorage camera.yaml (ours, or OpenCV's with 0/4/5/8 coefficients).");
  m.def("write_camera", &write_camera, py::arg("path"), py::arg("camera"), py::arg("rms_px") = py::none(),
        "Writes camera.yaml as `calib_circles calibrate` does (atomically).");
  m.def("write_camera", [](const std::string& path, const PyCalibration& r) { write_opencv_yaml(path, r.result); },
        py::arg("path"), py::arg("result"));
  m.def("read_image", [](const std::string& path) { return from_image(read_image(path)); }, py::arg("path"),
        "Reads an image file as float32 grey values in 8-bit units (image_io.hpp).");
  m.def("grid_object_points", [](const std::string& grid, double spacing_m) {
    const GridSpec g = to_grid(grid, spacing_m, spacing_m / 4.0, true);
    const auto pts = grid_object_points(g);
    py::array_t<double> a({static_cast<py::ssize_t>(pts.size()), py::ssize_t{3}});
    auto w = a.mutable_unchecked<2>();
    for (std::size_t i = 0; i < pts.size(); ++i) w(i, 0) = pts[i].x(), w(i, 1) = pts[i].y(), w(i, 2) = pts[i].z();
    return a;
  }, py::arg("grid"), py::arg("spacing_m"), "Board-frame centres (N x 3, metres) in canonical order.");
  m.def("read_target", &read_target, py::arg("path"),
        "Reads a BoofCV calibration_target.yaml or a Kalibr circlegrid target as our grid (target_formats.hpp).");
  m.def("render_grid", &render_grid, py::arg("camera"), py::arg("grid"), py::arg("spacing_m"), py::arg("radius_m"),
        py::arg("views") = 12, py::arg("seed") = 1, py::arg("snr_db") = std::numeric_limits<double>::infinity(),
        py::arg("max_tilt_deg") = 45.0, py::arg("blur_sigma_px") = 0.0,
        "Renders seeded views of the grid with exact truth: a list of dicts (image, projected_centers, region_centroids, in_frame, cam_from_board).");
  m.def("render_disk", &render_disk_py, py::arg("width"), py::arg("height"), py::arg("center"), py::arg("radius"),
        py::arg("dot_grey") = 50.0, py::arg("background_grey") = 150.0,
        py::arg("snr_db") = std::numeric_limits<double>::infinity(), py::arg("seed") = 1, py::arg("blur_sigma_px") = 0.0,
        "Renders one exactly area-sampled disk (float32, 8-bit units).");
}
