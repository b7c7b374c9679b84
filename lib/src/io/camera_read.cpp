#include <circlecal/camera_read.hpp>

#include <circlecal/error.hpp>

#include <opencv2/core.hpp>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <vector>

namespace circlecal {

namespace {

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot read camera file '" + path + "': cannot open it");
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw Error("cannot read camera file '" + path + "': read error");
  return s.str();
}

[[noreturn]] void bad(const std::string& path, const std::string& key, const std::string& why) {
  throw Error("camera file '" + path + "'" + (key.empty() ? "" : ": '" + key + "'") + ": " + why);
}

void check_camera(const std::string& path, const CameraIntrinsics& c) {
  if (c.width <= 0 || c.height <= 0)
    bad(path, "image size", "must be positive, got " + std::to_string(c.width) + "x" + std::to_string(c.height));
  for (double p : c.params)
    if (!std::isfinite(p)) bad(path, "intrinsics", "non-finite value");
  if (!(c.params[0] > 0.0) || !(c.params[1] > 0.0)) bad(path, "fx/fy", "focal lengths must be positive");
}

// --- a small reader of Python literals, enough for .cameramodel files.
struct Value {
  enum Kind { string, number, list, dict } kind = number;
  std::string text;
  double num = 0.0;
  std::vector<Value> items;
  std::map<std::string, Value> fields;
};

class LiteralParser {
 public:
  LiteralParser(const std::string& text, const std::string& path) : s_(text), path_(path) {}
  Value parse_top() {
    Value v = parse_value();
    skip();
    if (i_ < s_.size()) fail("unexpected text after the closing '}'");
    if (v.kind != Value::dict) fail("expected a '{' dict");
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& why) const {
    throw Error("camera file '" + path_ + "': line " + std::to_string(line()) + ": " + why);
  }
  int line() const {
    int n = 1;
    for (std::size_t k = 0; k < i_ && k < s_.size(); ++k) n += s_[k] == '\n';
    return n;
  }
  void skip() {
    while (i_ < s_.size()) {
      if (std::isspace(static_cast<unsigned char>(s_[i_]))) {
        ++i_;
      } else if (s_[i_] == '#') {
        while (i_ < s_.size() && s_[i_] != '\n') ++i_;
      } else {
        break;
      }
    }
  }
  Value parse_value() {
    if (++depth_ > 64) fail("nested too deeply");
    skip();
    if (i_ >= s_.size()) fail("unexpected end of file");
    Value v;
    const char c = s_[i_];
    if (c == '{' || c == '[' || c == '(') {
      const char close = c == '{' ? '}' : c == '[' ? ']' : ')';
      v.kind = c == '{' ? Value::dict : Value::list;
      ++i_;
      for (;;) {
        skip();
        if (i_ >= s_.size()) fail(std::string("missing '") + close + "'");
        if (s_[i_] == close) {
          ++i_;
          break;
        }
        if (v.kind == Value::dict) {
          const Value key = parse_value();
          if (key.kind != Value::string) fail("a dict key must be a string");
          skip();
          if (i_ >= s_.size() || s_[i_] != ':') fail("expected ':' after '" + key.text + "'");
          ++i_;
          v.fields[key.text] = parse_value();
        } else {
          v.items.push_back(parse_value());
        }
        skip();
        if (i_ < s_.size() && s_[i_] == ',') {
          ++i_;
        } else if (i_ >= s_.size() || s_[i_] != close) {
          fail(std::string("expected ',' or '") + close + "'");
        }
      }
    } else if (c == '\'' || c == '"') {
      v.kind = Value::string;
      ++i_;
      while (i_ < s_.size() && s_[i_] != c) {
        if (s_[i_] == '\\' && i_ + 1 < s_.size()) ++i_;
        v.text += s_[i_++];
      }
      if (i_ >= s_.size()) fail("unterminated string");
      ++i_;
    } else {
      const std::size_t start = i_;
      while (i_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[i_])) || s_[i_] == '.' || s_[i_] == '-' ||
                                s_[i_] == '+'))
        ++i_;
      const std::string token = s_.substr(start, i_ - start);
      if (token.empty()) fail(std::string("unexpected character '") + c + "'");
      char* end = nullptr;
      v.num = std::strtod(token.c_str(), &end);
      if (token == "True" || token == "False" || token == "None") {
        v.num = token == "True" ? 1.0 : 0.0;
      } else if (end != token.c_str() + token.size()) {
        fail("'" + token + "' is not a number");
      }
    }
    --depth_;
    return v;
  }
  const std::string& s_;
  const std::string& path_;
  std::size_t i_ = 0;
  int depth_ = 0;
};

std::vector<double> numbers(const std::string& path, const Value& v, const std::string& key) {
  if (v.kind != Value::list) bad(path, key, "expected a list of numbers");
  std::vector<double> out;
  for (const Value& x : v.items) {
    if (x.kind != Value::number) bad(path, key, "expected a list of numbers");
    out.push_back(x.num);
  }
  return out;
}

}  // namespace

CameraIntrinsics read_mrcal_cameramodel(const std::string& path) {
  const std::string text = read_text(path);
  const Value top = LiteralParser(text, path).parse_top();
  auto field = [&](const char* key) -> const Value& {
    const auto it = top.fields.find(key);
    if (it == top.fields.end()) bad(path, key, "missing");
    return it->second;
  };
  const Value& lens = field("lensmodel");
  if (lens.kind != Value::string) bad(path, "lensmodel", "expected a string");
  CameraIntrinsics c;
  if (lens.text == "LENSMODEL_PINHOLE") c.model = CameraModel::pinhole;
  else if (lens.text == "LENSMODEL_OPENCV4") c.model = CameraModel::opencv4;
  else if (lens.text == "LENSMODEL_OPENCV5") c.model = CameraModel::opencv5;
  else if (lens.text == "LENSMODEL_OPENCV8") c.model = CameraModel::opencv8;
  else
    bad(path, "lensmodel",
        "'" + lens.text + "' is not supported (LENSMODEL_PINHOLE, LENSMODEL_OPENCV4, LENSMODEL_OPENCV5, LENSMODEL_OPENCV8)");
  c.params = numbers(path, field("intrinsics"), "intrinsics");
  if (static_cast<int>(c.params.size()) != num_params(c.model))
    bad(path, "intrinsics",
        lens.text + " has " + std::to_string(num_params(c.model)) + " values, got " + std::to_string(c.params.size()));
  const std::vector<double> size = numbers(path, field("imagersize"), "imagersize");
  if (size.size() != 2 || size[0] != std::floor(size[0]) || size[1] != std::floor(size[1]) || size[0] > 1e6 ||
      size[1] > 1e6)
    bad(path, "imagersize", "expected [width, height] in whole pixels");
  c.width = static_cast<int>(size[0]);
  c.height = static_cast<int>(size[1]);
  check_camera(path, c);
  return c;
}

CameraIntrinsics read_camera_yaml(const std::string& path) {
  const std::string text = read_text(path);
  CameraIntrinsics c;
  try {
    cv::FileStorage fs(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) bad(path, "", "not an OpenCV FileStorage YAML file");
    auto integer = [&](const char* key) {
      const cv::FileNode n = fs[key];
      if (n.empty() || n.isNone()) bad(path, key, "missing");
      if (!n.isInt()) bad(path, key, "expected an integer");
      return static_cast<int>(n);
    };
    auto matrix = [&](const char* key) {
      const cv::FileNode n = fs[key];
      if (n.empty() || n.isNone()) bad(path, key, "missing");
      cv::Mat m;
      n >> m;
      if (m.empty()) bad(path, key, "expected an !!opencv-matrix");
      cv::Mat d;
      m.convertTo(d, CV_64F);
      return d;
    };
    c.width = integer("image_width");
    c.height = integer("image_height");
    const cv::Mat k = matrix("camera_matrix");
    if (k.rows != 3 || k.cols != 3) bad(path, "camera_matrix", "expected 3x3");
    if (k.at<double>(0, 1) != 0.0) bad(path, "camera_matrix", "has skew (element (0,1) non-zero): not supported");
    if (k.at<double>(1, 0) != 0.0 || k.at<double>(2, 0) != 0.0 || k.at<double>(2, 1) != 0.0 || k.at<double>(2, 2) != 1.0)
      bad(path, "camera_matrix", "expected [fx 0 cx; 0 fy cy; 0 0 1]");
    const cv::Mat d = matrix("distortion_coefficients");
    if (d.rows != 1 && d.cols != 1) bad(path, "distortion_coefficients", "expected 1xN or Nx1");
    std::vector<double> dist(d.begin<double>(), d.end<double>());
    const cv::FileNode model = fs["model"];
    if (!model.empty() && !model.isNone()) {
      if (!model.isString()) bad(path, "model", "expected a string");
      const auto m = camera_model_from_string(static_cast<std::string>(model));
      if (!m) bad(path, "model", "unknown model '" + static_cast<std::string>(model) + "'");
      c.model = *m;
    } else if (dist.size() == 4) {
      c.model = CameraModel::opencv4;
    } else if (dist.size() == 5) {
      c.model = CameraModel::opencv5;
    } else if (dist.size() == 8) {
      c.model = CameraModel::opencv8;
    } else {
      bad(path, "distortion_coefficients",
          std::to_string(dist.size()) + " coefficients: expected 4, 5 or 8 (or a 'model' key)");
    }
    if (c.model == CameraModel::pinhole) {
      for (double x : dist)
        if (x != 0.0) bad(path, "distortion_coefficients", "must be zero for the pinhole model");
      dist.clear();
    }
    const int want = num_params(c.model) - 4;
    if (static_cast<int>(dist.size()) != want)
      bad(path, "distortion_coefficients",
          std::string(to_string(c.model)) + " has " + std::to_string(want) + ", got " + std::to_string(dist.size()));
    c.params = {k.at<double>(0, 0), k.at<double>(1, 1), k.at<double>(0, 2), k.at<double>(1, 2)};
    c.params.insert(c.params.end(), dist.begin(), dist.end());
  } catch (const cv::Exception& e) {
    bad(path, "", std::string("not a readable OpenCV YAML file: ") + e.err);
  }
  check_camera(path, c);
  return c;
}

CameraIntrinsics read_camera_file(const std::string& path) {
  const std::string text = read_text(path);
  std::size_t i = 0;
  for (;;) {
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    if (i < text.size() && text[i] == '#') {
      while (i < text.size() && text[i] != '\n') ++i;
      continue;
    }
    break;
  }
  if (i < text.size() && text[i] == '{') return read_mrcal_cameramodel(path);
  if (text.compare(i, 5, "%YAML") == 0 || text.find("camera_matrix") != std::string::npos) return read_camera_yaml(path);
  bad(path, "", "neither an OpenCV YAML camera (camera_matrix, ...) nor an mrcal .cameramodel ('{ ... }')");
}

}  // namespace circlecal
