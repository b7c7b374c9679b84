#include <circlecal/grid.hpp>

#include <charconv>
#include <cmath>

namespace circlecal {

const char* to_string(GridKind kind) {
  switch (kind) {
    case GridKind::symmetric: return "symmetric";
    case GridKind::asymmetric: return "asymmetric";
    case GridKind::hexagonal: return "hexagonal";
  }
  return "?";
}

std::optional<GridKind> grid_kind_from_string(std::string_view name) {
  for (GridKind k : {GridKind::symmetric, GridKind::asymmetric, GridKind::hexagonal})
    if (name == to_string(k)) return k;
  return std::nullopt;
}

bool GridPattern::IsValid(std::string* error) const {
  if (cols >= 2 && rows >= 2 && cols <= 1000 && rows <= 1000) return true;
  if (error)
    *error = "grid size " + std::to_string(cols) + "x" + std::to_string(rows) + " must be between 2x2 and 1000x1000";
  return false;
}

bool GridSpec::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!GridPattern::IsValid(error)) return false;
  if (!(spacing_m > 0.0) || !std::isfinite(spacing_m)) return fail("spacing must be positive");
  if (!(radius_m > 0.0) || !std::isfinite(radius_m)) return fail("dot radius must be positive");
  // Neighbouring dots must not touch: the nearest neighbour distance per kind.
  double nearest = spacing_m;
  if (kind == GridKind::asymmetric) nearest = spacing_m * std::sqrt(2.0);
  if (2.0 * radius_m >= nearest) return fail("dots overlap: diameter must be below the neighbour distance");
  return true;
}

std::optional<GridPattern> parse_grid_size(std::string_view text, std::string* error) {
  auto fail = [&](const std::string& m) -> std::optional<GridPattern> {
    if (error) *error = m;
    return std::nullopt;
  };
  const auto colon = text.find(':');
  if (colon == std::string_view::npos) return fail("expected KIND:COLSxROWS, e.g. symmetric:10x8");
  const auto kind = grid_kind_from_string(text.substr(0, colon));
  if (!kind) return fail("unknown grid kind '" + std::string(text.substr(0, colon)) +
                         "' (symmetric, asymmetric, hexagonal)");
  const std::string_view size = text.substr(colon + 1);
  const auto x = size.find('x');
  if (x == std::string_view::npos) return fail("expected COLSxROWS after the colon, e.g. 10x8");
  GridPattern spec;
  spec.kind = *kind;
  auto parse_int = [](std::string_view s, int* out) {
    const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
  };
  if (!parse_int(size.substr(0, x), &spec.cols) || !parse_int(size.substr(x + 1), &spec.rows))
    return fail("grid size '" + std::string(size) + "' is not COLSxROWS with whole numbers");
  std::string why;
  if (!spec.IsValid(&why)) return fail(why);
  return spec;
}

std::vector<Eigen::Vector3d> grid_object_points(const GridSpec& grid) {
  std::vector<Eigen::Vector3d> points;
  points.reserve(static_cast<std::size_t>(grid.num_points()));
  const double s = grid.spacing_m;
  for (int i = 0; i < grid.rows; ++i) {
    for (int j = 0; j < grid.cols; ++j) {
      switch (grid.kind) {
        case GridKind::symmetric: points.emplace_back(j * s, i * s, 0.0); break;
        case GridKind::asymmetric: points.emplace_back((2 * j + i % 2) * s, i * s, 0.0); break;
        case GridKind::hexagonal:  // BoofCV: rows d*sqrt(3) apart in x, alternate rows offset
          points.emplace_back((2 * j + i % 2) * s * std::sqrt(3.0) / 2.0, i * s / 2.0, 0.0);
          break;
      }
    }
  }
  return points;
}

std::vector<std::vector<int>> grid_symmetries(const GridSpec& grid) {
  const std::vector<Eigen::Vector3d> obj = grid_object_points(grid);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : obj) mean += p;
  mean /= static_cast<double>(obj.size());
  std::vector<std::vector<int>> out;
  for (int step = 0; step < 12; ++step) {  // multiples of 30 degrees
    const double a = step * M_PI / 6.0;
    std::vector<int> perm;
    for (const auto& p : obj) {
      const Eigen::Vector3d d = p - mean;
      const Eigen::Vector3d q = mean + Eigen::Vector3d(std::cos(a) * d.x() - std::sin(a) * d.y(),
                                                       std::sin(a) * d.x() + std::cos(a) * d.y(), 0.0);
      int hit = -1;
      for (std::size_t k = 0; k < obj.size(); ++k)
        if ((obj[k] - q).norm() < 1e-6 * grid.spacing_m) hit = static_cast<int>(k);
      if (hit < 0) break;
      perm.push_back(hit);
    }
    if (perm.size() == obj.size()) out.push_back(perm);
  }
  return out;
}

}  // namespace circlecal
