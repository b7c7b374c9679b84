// The locator registry: the one list of method names. Adding a method is one new file and
// one line here.
#include "locate/locators.hpp"

#include <cmath>

namespace circlecal {
namespace {

using Factory = std::unique_ptr<Locator> (*)(const LocatorOptions&);
struct Entry {
  const char* name;
  Factory make;
};

constexpr Entry kRegistry[] = {
    {"model_centroid", make_model_centroid_locator},  // the default: what the bias model predicts
    {"model_fit", make_model_fit_locator},
    {"spatial_moment", make_spatial_moment_locator},
    {"ellipse_moment", make_ellipse_moment_locator},
    {"edge_centroid", make_edge_centroid_locator},  // the seed's edge points as a closed contour
    {"lyvers", make_lyvers_locator},
    {"circle_fit", make_circle_fit_locator},
    {"centroid", make_centroid_locator},
    {"blob", make_blob_locator},
};

}  // namespace

const char* to_string(LocateStatus status) {
  switch (status) {
    case LocateStatus::ok: return "ok";
    case LocateStatus::invalid_input: return "invalid_input";
    case LocateStatus::touches_border: return "touches_border";
    case LocateStatus::no_contrast: return "no_contrast";
    case LocateStatus::too_few_edge_points: return "too_few_edge_points";
    case LocateStatus::did_not_converge: return "did_not_converge";
  }
  return "?";
}

bool LocatorOptions::IsValid(std::string* error) const {
  auto bad = [&](const char* m) {
    if (error) *error = m;
    return false;
  };
  if (mask_size < 3 || mask_size > 31 || mask_size % 2 == 0) return bad("mask_size must be odd, 3..31");
  if (!(min_contrast >= 0.0) || !std::isfinite(min_contrast)) return bad("min_contrast must be >= 0");
  if (!(window_scale >= 1.1 && window_scale <= 4.0)) return bad("window_scale must be in 1.1..4");
  if (max_iterations < 1 || max_iterations > 1000) return bad("max_iterations must be in 1..1000");
  if (light != LightModel::even && light != LightModel::affine && light != LightModel::tied) {
    return bad("light must be even, affine or tied");
  }
  return true;
}

std::vector<std::string> locator_names() {
  std::vector<std::string> names;
  for (const Entry& e : kRegistry) names.emplace_back(e.name);
  return names;
}

std::string default_locator_name() { return kRegistry[0].name; }

std::unique_ptr<Locator> make_locator(std::string_view name, const LocatorOptions& options) {
  for (const Entry& e : kRegistry)
    if (name == e.name) return e.make(options);
  return nullptr;
}

}  // namespace circlecal
