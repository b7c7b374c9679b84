#include <circlecal/error.hpp>
#include <circlecal/truth.hpp>

#include <circlecal/atomic_file.hpp>

#include "io/writer_detail.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <limits>

namespace circlecal {

using nlohmann::json;

namespace {

json vec(const Eigen::Vector2d& v) { return json::array({v.x(), v.y()}); }

using io_detail::pose_json;

// The body of a truth file (everything but "format").
json truth_json(const RenderTruth& truth) {
  json j;
  j["camera"] = {{"model", to_string(truth.camera.model)},
                 {"image_width", truth.camera.width},
                 {"image_height", truth.camera.height},
                 {"params", truth.camera.params}};
  j["grid"] = {{"kind", to_string(truth.grid.kind)},
               {"cols", truth.grid.cols},
               {"rows", truth.grid.rows},
               {"spacing_m", truth.grid.spacing_m},
               {"radius_m", truth.grid.radius_m}};
  j["polarity"] = truth.polarity == Polarity::light ? "light" : "dark";
  j["blur_sigma_px"] = truth.blur_sigma_px;
  j["snr_db"] = std::isfinite(truth.snr_db) ? json(truth.snr_db) : json(nullptr);
  const PhotometricOptions& p = truth.photometric;
  j["photometric"] = {{"vignetting", p.vignetting},
                      {"gradient_per_dot_diameter", p.gradient},
                      {"gradient_angle_deg", p.gradient_angle_deg},
                      {"gradient_folded", p.gradient_folded},
                      {"gamma", p.gamma},
                      {"gain", p.gain},
                      {"print_texture", p.print_texture},
                      {"texture_seed", p.texture_seed},
                      {"defocus_radius_px", p.defocus_radius_px},
                      {"jpeg_quality", p.jpeg_quality}};
  j["views"] = json::array();
  for (const ViewTruth& v : truth.views) {
    json jv;
    jv["image"] = v.image;
    jv["cam_from_board"] = pose_json(v.cam_from_board);
    jv["dots"] = json::array();
    for (const RenderedDot& d : v.dots)
      jv["dots"].push_back({{"projected_center_px", vec(d.projected_center_px)},
                            {"region_centroid_px", vec(d.region_centroid_px)},
                            {"in_frame", d.in_frame}});
    j["views"].push_back(jv);
  }
  return j;
}

json read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error("cannot read truth file '" + path + "': no such file or unreadable");
  json j;
  try {
    in >> j;
  } catch (const json::exception& e) {
    throw Error("truth file '" + path + "': not valid JSON (" + e.what() + ")");
  }
  return j;
}

Eigen::Vector2d v2(const json& a) { return Eigen::Vector2d(a.at(0).get<double>(), a.at(1).get<double>()); }
Eigen::Vector3d v3(const json& a) { return Eigen::Vector3d(a.at(0).get<double>(), a.at(1).get<double>(), a.at(2).get<double>()); }
Pose pose_of(const json& j) { return {v3(j.at("rotation_rad")), v3(j.at("translation_m"))}; }

// The body of a truth file (truth_json()); json::exception on a missing or mistyped field.
RenderTruth truth_of(const json& j, const std::string& path) {
  RenderTruth t;
  const auto model = camera_model_from_string(j.at("camera").at("model").get<std::string>());
  if (!model) throw Error("truth file '" + path + "': unknown camera model");
  t.camera.model = *model;
  t.camera.width = j.at("camera").at("image_width").get<int>();
  t.camera.height = j.at("camera").at("image_height").get<int>();
  t.camera.params = j.at("camera").at("params").get<std::vector<double>>();
  std::string why;
  if (!t.camera.IsValid(&why)) throw Error("truth file '" + path + "': camera: " + why);
  const auto kind = grid_kind_from_string(j.at("grid").at("kind").get<std::string>());
  if (!kind) throw Error("truth file '" + path + "': unknown grid kind");
  t.grid.kind = *kind;
  t.grid.cols = j.at("grid").at("cols").get<int>();
  t.grid.rows = j.at("grid").at("rows").get<int>();
  t.grid.spacing_m = j.at("grid").at("spacing_m").get<double>();
  t.grid.radius_m = j.at("grid").at("radius_m").get<double>();
  if (!t.grid.IsValid(&why)) throw Error("truth file '" + path + "': grid: " + why);
  t.polarity = j.value("polarity", "dark") == "light" ? Polarity::light : Polarity::dark;
  t.blur_sigma_px = j.value("blur_sigma_px", 0.0);
  t.snr_db = j.at("snr_db").is_null() ? std::numeric_limits<double>::infinity() : j.at("snr_db").get<double>();
  if (j.contains("photometric")) {
    const json& jp = j.at("photometric");
    PhotometricOptions& p = t.photometric;
    p.vignetting = jp.value("vignetting", 0.0);
    p.gradient = jp.value("gradient_per_dot_diameter", 0.0);
    p.gradient_angle_deg = jp.value("gradient_angle_deg", 0.0);
    p.gradient_folded = jp.value("gradient_folded", true);
    p.gamma = jp.value("gamma", 1.0);
    p.gain = jp.value("gain", 1.0);
    p.print_texture = jp.value("print_texture", 0.0);
    p.texture_seed = jp.value("texture_seed", std::uint64_t{1});
    p.defocus_radius_px = jp.value("defocus_radius_px", 0.0);
    p.jpeg_quality = jp.value("jpeg_quality", 0);
    if (!p.IsValid(&why)) throw Error("truth file '" + path + "': photometric: " + why);
  }
  for (const json& jv : j.at("views")) {
    ViewTruth v;
    v.image = jv.at("image").get<std::string>();
    v.cam_from_board = pose_of(jv.at("cam_from_board"));
    for (const json& jd : jv.at("dots")) {
      RenderedDot d;
      d.projected_center_px = v2(jd.at("projected_center_px"));
      d.region_centroid_px = v2(jd.at("region_centroid_px"));
      d.in_frame = jd.at("in_frame").get<bool>();
      v.dots.push_back(d);
    }
    if (static_cast<int>(v.dots.size()) != t.grid.num_points())
      throw Error("truth file '" + path + "': view '" + v.image + "' has " + std::to_string(v.dots.size()) +
                  " dots, the grid has " + std::to_string(t.grid.num_points()));
    t.views.push_back(std::move(v));
  }
  return t;
}

}  // namespace

void write_truth(const std::string& path, const RenderTruth& truth) {
  json j = truth_json(truth);
  j["format"] = "circlecal-truth-1";
  write_file_atomically(path, j.dump(1) + "\n");
}

RenderTruth read_truth(const std::string& path) {
  const json j = read_json(path);
  try {
    if (j.value("format", "") != "circlecal-truth-1")
      throw Error("truth file '" + path + "': missing or unknown \"format\" (expected circlecal-truth-1" +
                  std::string(j.value("format", "") == "circlecal-rig-truth-1" ? "; this is a rig's truth (render rig): give it in a rig config (cameras)" : "") + ")");
    return truth_of(j, path);
  } catch (const json::exception& e) {
    throw Error("truth file '" + path + "': " + e.what());
  }
}

void write_rig_truth(const std::string& path, const RigTruth& truth) {
  json j;
  j["format"] = "circlecal-rig-truth-1";
  j["ref_from_board"] = json::array();
  for (const Pose& p : truth.ref_from_board) j["ref_from_board"].push_back(pose_json(p));
  j["cameras"] = json::array();
  for (const RigCameraTruth& c : truth.cameras)
    j["cameras"].push_back(
        {{"name", c.name}, {"cam_from_ref", pose_json(c.cam_from_ref)}, {"instants", c.instants}, {"truth", truth_json(c.truth)}});
  write_file_atomically(path, j.dump(1) + "\n");
}

RigTruth read_rig_truth(const std::string& path) {
  const json j = read_json(path);
  try {
    if (j.value("format", "") != "circlecal-rig-truth-1")
      throw Error("truth file '" + path + "': missing or unknown \"format\" (expected circlecal-rig-truth-1, a rig's truth)");
    RigTruth t;
    for (const json& p : j.at("ref_from_board")) t.ref_from_board.push_back(pose_of(p));
    for (const json& jc : j.at("cameras")) {
      RigCameraTruth c;
      c.name = jc.at("name").get<std::string>();
      c.cam_from_ref = pose_of(jc.at("cam_from_ref"));
      c.instants = jc.at("instants").get<std::vector<int>>();
      c.truth = truth_of(jc.at("truth"), path);
      if (c.instants.size() != c.truth.views.size())
        throw Error("truth file '" + path + "': camera '" + c.name + "' has " + std::to_string(c.truth.views.size()) +
                    " views but " + std::to_string(c.instants.size()) + " instants");
      for (int k : c.instants)
        if (k < 0 || k >= static_cast<int>(t.ref_from_board.size()))
          throw Error("truth file '" + path + "': camera '" + c.name + "': instant " + std::to_string(k) +
                      " out of range (" + std::to_string(t.ref_from_board.size()) + " instants)");
      t.cameras.push_back(std::move(c));
    }
    return t;
  } catch (const json::exception& e) {
    throw Error("truth file '" + path + "': " + e.what());
  }
}

}  // namespace circlecal
