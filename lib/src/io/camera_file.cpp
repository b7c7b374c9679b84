// Camera files -> CameraIntrinsics (camera_file.hpp): OpenCV FileStorage and ROS
// camera_info YAML through yaml-cpp (for located messages), mrcal .cameramodel through
// libmrcal's own parser.
#include <circlecal/camera_file.hpp>

#include <circlecal/error.hpp>

extern "C" {
#include <mrcal/mrcal.h>
}
#include "io/yaml_located.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace circlecal {
namespace {

using io_detail::describe;

namespace fs = std::filesystem;


std::string read_text(const std::string& path) {
  const std::string what = "cannot read camera file '" + path + "': ";
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(what + "no such file");
  if (fs::is_directory(path, ec)) throw Error(what + "it is a directory");
  const auto size = fs::file_size(path, ec);
  if (!ec && size > (std::uintmax_t{64} << 20)) throw Error(what + "larger than 64 MiB, not a camera file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(what + "permission denied or unreadable");
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw Error(what + "read error");
  return s.str();
}

class YamlReader {
 public:
  explicit YamlReader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const YAML::Mark& mark, const std::string& key, const std::string& what) const {
    io_detail::throw_at(file_, mark, key, what);
  }

  // root[key]; a missing key fails at the mapping's mark.
  YAML::Node required(const YAML::Node& map, const std::string& key) const {
    const YAML::Node n = map[key];
    if (!n.IsDefined() || n.IsNull()) fail(map.Mark(), key, "missing required key");
    return n;
  }

  int get_int(const YAML::Node& n, const std::string& key, int min, int max) const {
    int v = 0;
    if (!n.IsScalar() || !YAML::convert<int>::decode(n, v) || v < min || v > max)
      fail(n.Mark(), key, "expected an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " +
                              describe(n));
    return v;
  }

  double get_double(const YAML::Node& n, const std::string& key) const {
    double v = 0.0;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v))
      fail(n.Mark(), key, "expected a finite number, got " + describe(n));
    return v;
  }

  // A matrix as an OpenCV !!opencv-matrix / ROS {rows, cols, data} mapping, or a plain
  // (possibly nested) list; returned row-major.
  std::vector<double> get_matrix(const YAML::Node& n, const std::string& key) const {
    // (No Node is assigned to another: yaml-cpp's operator= rewrites the node referred to.)
    std::vector<double> out;
    if (n.IsMap()) {
      const YAML::Node data = required(n, "data");
      const YAML::Node rows = n["rows"], cols = n["cols"];
      if (rows.IsDefined() != cols.IsDefined()) fail(n.Mark(), key, "expected both rows and cols, or neither");
      flatten(data, key + ".data", &out);
      if (rows.IsDefined()) {
        const int r = get_int(rows, key + ".rows", 0, 1000), c = get_int(cols, key + ".cols", 0, 1000);
        if (static_cast<std::size_t>(r) * static_cast<std::size_t>(c) != out.size())
          fail(data.Mark(), key + ".data",
               "expected rows x cols = " + std::to_string(r * c) + " numbers, got " + std::to_string(out.size()));
      }
      return out;
    }
    if (!n.IsSequence()) fail(n.Mark(), key, "expected a matrix ({rows, cols, data} or a list), got " + describe(n));
    flatten(n, key, &out);
    return out;
  }

 private:
  // A list of numbers, or of rows of numbers (no deeper: an alias may make a list its own
  // element).
  void flatten(const YAML::Node& n, const std::string& key, std::vector<double>* out, int depth = 0) const {
    if (!n.IsSequence() || depth > 1) fail(n.Mark(), key, "expected a list of numbers, got " + describe(n));
    for (std::size_t i = 0; i < n.size(); ++i) {
      const YAML::Node e = n[i];
      if (e.IsSequence()) flatten(e, key, out, depth + 1);
      else out->push_back(get_double(e, key + "[" + std::to_string(out->size()) + "]"));
    }
  }

  std::string file_;
};

bool all_zero(const std::vector<double>& v) {
  for (double d : v)
    if (d != 0.0) return false;
  return true;
}

CameraIntrinsics read_cameramodel(const std::string& path) {
  const std::string text = read_text(path);
  if (text.empty()) throw Error("cannot read camera file '" + path + "': the file is empty");
  if (text.size() > static_cast<std::size_t>(INT32_MAX)) throw Error("cannot read camera file '" + path + "': too large");
  mrcal_cameramodel_t* m = mrcal_read_cameramodel_string(text.data(), static_cast<int>(text.size()));
  if (!m)
    throw Error("camera file '" + path +
                "': not a valid mrcal .cameramodel (libmrcal's parser refused it; its reason, if any, is printed above)");
  CameraIntrinsics c;
  // The model whose mrcal name is the file's (lens_models(): the table).
  const char* name = mrcal_lensmodel_name_unconfigured(&m->lensmodel);
  const std::string model = name ? name : "?";
  bool supported = false;
  std::string readable;
  for (const LensModelInfo& info : lens_models()) {
    if (!info.mrcal_name) continue;
    readable += (readable.empty() ? "" : ", ") + std::string(info.mrcal_name);
    if (model == info.mrcal_name) c.model = info.model, supported = true;
  }
  if (!supported) {
    mrcal_free_cameramodel(&m);
    throw Error("camera file '" + path + "': lens model " + model +
                " is not supported (circlecal reads " + readable + ")");
  }
  c.width = static_cast<int>(m->imagersize[0]);
  c.height = static_cast<int>(m->imagersize[1]);
  c.params.assign(m->intrinsics, m->intrinsics + num_params(c.model));
  mrcal_free_cameramodel(&m);
  std::string why;
  if (!c.IsValid(&why)) throw Error("camera file '" + path + "': " + why);
  return c;
}

}  // namespace

CameraIntrinsics parse_camera_yaml(const std::string& text_in, const std::string& path) {
  // OpenCV writes "%YAML:1.0", which is not a YAML 1.2 directive: blank it, keeping the
  // line numbers.
  std::string text = text_in;
  if (text.rfind("%YAML:", 0) == 0) text.replace(0, text.find('\n') == std::string::npos ? text.size() : text.find('\n'), "");
  const YamlReader r(path);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    r.fail(e.mark, "", "YAML syntax error: " + e.msg);
  } catch (const YAML::Exception& e) {
    r.fail(e.mark, "", "YAML error: " + e.msg);
  }
  if (!root.IsMap())
    r.fail(root.Mark(), "",
           "expected a mapping with image_width, image_height, camera_matrix and distortion_coefficients, got " +
               describe(root));
  try {
    CameraIntrinsics c;
    c.width = r.get_int(r.required(root, "image_width"), "image_width", 1, 1000000);
    c.height = r.get_int(r.required(root, "image_height"), "image_height", 1, 1000000);
    const YAML::Node km = r.required(root, "camera_matrix");
    const std::vector<double> k = r.get_matrix(km, "camera_matrix");
    if (k.size() != 9) r.fail(km.Mark(), "camera_matrix", "expected 3x3 = 9 numbers, got " + std::to_string(k.size()));
    if (k[1] != 0.0 || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0)
      r.fail(km.Mark(), "camera_matrix", "expected [fx 0 cx; 0 fy cy; 0 0 1] (no skew)");
    const YAML::Node dm = r.required(root, "distortion_coefficients");
    const std::vector<double> d = r.get_matrix(dm, "distortion_coefficients");
    const std::string count = std::to_string(d.size()) + " coefficients";

    const YAML::Node ros = root["distortion_model"];
    const YAML::Node ours = root["model"];
    if (ros.IsDefined()) {
      if (!ros.IsScalar()) r.fail(ros.Mark(), "distortion_model", "expected a name, got " + describe(ros));
      const std::string name = ros.Scalar();
      if (name == "plumb_bob") {
        if (d.empty() || all_zero(d)) c.model = CameraModel::pinhole;
        else if (d.size() == 4) c.model = CameraModel::opencv4;
        else if (d.size() == 5) c.model = CameraModel::opencv5;
        else r.fail(dm.Mark(), "distortion_coefficients", "plumb_bob takes 4 or 5 coefficients, got " + count);
      } else if (name == "rational_polynomial") {
        if (d.size() != 8) r.fail(dm.Mark(), "distortion_coefficients", "rational_polynomial takes 8 coefficients here, got " + count);
        c.model = CameraModel::opencv8;
      } else if (name == "equidistant") {
        if (d.size() != 4) r.fail(dm.Mark(), "distortion_coefficients", "equidistant takes 4 coefficients, got " + count);
        c.model = CameraModel::fisheye4;
      } else {
        r.fail(ros.Mark(), "distortion_model",
               "expected plumb_bob, rational_polynomial or equidistant, got '" + name + "'");
      }
    } else if (ours.IsDefined()) {
      const std::optional<CameraModel> m = ours.IsScalar() ? camera_model_from_string(ours.Scalar()) : std::nullopt;
      if (!m) r.fail(ours.Mark(), "model", "expected one of pinhole, opencv4, opencv5, opencv8, fisheye4, got " + describe(ours));
      c.model = *m;
      const std::size_t n = static_cast<std::size_t>(num_params(c.model) - 4);
      if (c.model == CameraModel::pinhole ? !all_zero(d)
                                          : d.size() != n)
        r.fail(dm.Mark(), "distortion_coefficients",
               c.model == CameraModel::pinhole
                   ? "model pinhole has no distortion; expected zeros, got non-zero coefficients"
                   : "model " + ours.Scalar() + " takes " + std::to_string(n) + " coefficients, got " + count);
    } else if (d.empty() || all_zero(d)) {
      c.model = CameraModel::pinhole;
    } else if (d.size() == 4 || d.size() == 5 || d.size() == 8) {
      c.model = d.size() == 4 ? CameraModel::opencv4 : d.size() == 5 ? CameraModel::opencv5 : CameraModel::opencv8;
    } else {
      r.fail(dm.Mark(), "distortion_coefficients",
             "expected 4, 5 or 8 coefficients (OpenCV's 12 and 14 are not supported), got " + count);
    }
    c.params = {k[0], k[4], k[2], k[5]};
    if (c.model != CameraModel::pinhole) c.params.insert(c.params.end(), d.begin(), d.end());
    std::string why;
    if (!c.IsValid(&why)) r.fail(km.Mark(), "camera_matrix", why);
    return c;
  } catch (const YAML::Exception& e) {
    r.fail(e.mark, "", "YAML error: " + e.msg);
  }
}

CameraIntrinsics read_camera_file(const std::string& path) {
  if (fs::path(path).extension() == ".cameramodel") return read_cameramodel(path);
  const std::string text = read_text(path);
  if (text.find_first_not_of(" \t\r\n") == std::string::npos)
    throw Error("camera file '" + path + "': the file is empty");
  return parse_camera_yaml(text, path);
}

}  // namespace circlecal
