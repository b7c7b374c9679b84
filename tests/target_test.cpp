// Printable targets: rasterised at 300 dpi by real renderers (poppler's pdftoppm, librsvg's
// rsvg-convert), measured with our own detector, and the command's errors.
#include <circlecal/grid_detect.hpp>
#include <circlecal/image_io.hpp>
#include <circlecal/target.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <fstream>

using namespace circlecal;
using circlecal::test::run_app;
using circlecal::test::TempDir;

namespace {

constexpr double kDpi = 300.0;
constexpr double kPxPerMm = kDpi / 25.4;
constexpr double kToleranceMm = 0.05;  // spacing, radius and each dot's place

bool have(const char* tool) { return std::system((std::string("command -v ") + tool + " >/dev/null 2>&1").c_str()) == 0; }

// The file rasterised at 300 dpi, grey, white paper; empty when the renderer failed.
std::string rasterise(const std::string& file, const TempDir& dir) {
  const std::string png = dir.file("page.png");
  std::string cmd;
  if (file.size() > 4 && file.substr(file.size() - 4) == ".pdf")
    cmd = "pdftoppm -r 300 -gray -png -singlefile '" + file + "' '" + dir.file("page") + "'";
  else
    cmd = "rsvg-convert -d 300 -p 300 -b white -f png -o '" + png + "' '" + file + "'";
  return std::system(cmd.c_str()) == 0 ? png : "";
}

struct Measured {
  double spacing_mm = 0.0;   // the grid's spacing_m in mm, from the fitted scale
  double rotation_rad = 0.0; // of board x against the image's x
  double rms_residual_mm = 0.0;
  double max_residual_mm = 0.0;
  double radius_mm = 0.0;    // mean located radius
  int width_px = 0, height_px = 0;
};

// Detects the grid in the rasterised page and fits a similarity (scale, rotation, shift;
// no reflection) from the object points to the detected centres.
Measured measure(const std::string& png, const GridSpec& grid, Polarity polarity) {
  const GrayImage image = read_image(png);
  GridDetectOptions options;
  options.candidates.polarity = polarity;
  const GridObservation obs = detect_grid(image, grid, options);
  EXPECT_TRUE(obs.found()) << to_string(obs.status) << ": " << obs.message;
  Measured m;
  m.width_px = image.width;
  m.height_px = image.height;
  if (!obs.found()) return m;
  const std::vector<Eigen::Vector3d> object = grid_object_points(grid);
  using C = std::complex<double>;
  const std::size_t n = object.size();
  C zm = 0.0, pm = 0.0;
  std::vector<C> z(n), p(n);
  for (std::size_t k = 0; k < n; ++k) {
    z[k] = C(1000.0 * object[k].x(), 1000.0 * object[k].y());  // mm
    p[k] = C(obs.points_px[k].x(), obs.points_px[k].y());
    zm += z[k] / static_cast<double>(n);
    pm += p[k] / static_cast<double>(n);
  }
  C num = 0.0;
  double den = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    num += std::conj(z[k] - zm) * (p[k] - pm);
    den += std::norm(z[k] - zm);
  }
  const C a = num / den;  // px per mm, times the rotation
  m.spacing_mm = 1000.0 * grid.spacing_m * std::abs(a) / kPxPerMm;
  m.rotation_rad = std::arg(a);
  double sum2 = 0.0, radius = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double e = std::abs(a * (z[k] - zm) + pm - p[k]) / kPxPerMm;
    sum2 += e * e;
    m.max_residual_mm = std::max(m.max_residual_mm, e);
    radius += obs.located[k].radius_px;
  }
  m.rms_residual_mm = std::sqrt(sum2 / n);
  m.radius_mm = radius / n / kPxPerMm;
  return m;
}

// The printed scale bar's length: the distance between the centroids of its end ticks (0
// and 100 mm), on the pixel row 2 mm below the bar's top edge, which crosses only the long
// ticks at 0, 50 and 100 mm. The layout only says where to look.
double scale_bar_mm(const std::string& png, const TargetLayout& layout) {
  const GrayImage image = read_image(png);
  const Eigen::Vector2d at = layout.scale_bar_start_mm;
  const int y = static_cast<int>(std::lround((at.y() + 2.0) * kPxPerMm - 0.5));
  const int x0 = static_cast<int>((at.x() - 2.0) * kPxPerMm), x1 = static_cast<int>((at.x() + 100.7) * kPxPerMm);
  std::vector<double> centroids;
  double sum = 0.0, moment = 0.0;
  for (int x = x0; x <= x1 + 1; ++x) {
    const double ink = x <= x1 ? (255.0 - image.at(x, y)) / 255.0 : 0.0;
    if (ink > 0.02) {
      sum += ink;
      moment += ink * x;
    } else if (sum > 0.0) {
      centroids.push_back(moment / sum);
      sum = moment = 0.0;
    }
  }
  EXPECT_EQ(centroids.size(), 3u) << "ticks at 0, 50 and 100 mm";
  const double length = centroids.size() == 3 ? (centroids[2] - centroids[0]) / kPxPerMm : 0.0;
  std::printf("scale bar: %.4f mm\n", length);
  return length;
}

GridSpec spec(GridKind kind, int cols, int rows, double spacing_m, double radius_m) {
  return GridSpec{kind, cols, rows, spacing_m, radius_m};
}

void expect_exact_scale(const Measured& m, const GridSpec& g) {
  std::printf("%s %dx%d: spacing %+.4f mm, radius %+.4f mm, worst dot %.4f mm from the fitted lattice\n",
              to_string(g.kind), g.cols, g.rows, m.spacing_mm - 1000.0 * g.spacing_m, m.radius_mm - 1000.0 * g.radius_m,
              m.max_residual_mm);
  EXPECT_NEAR(m.spacing_mm, 1000.0 * g.spacing_m, kToleranceMm);
  EXPECT_NEAR(m.radius_mm, 1000.0 * g.radius_m, kToleranceMm);
  EXPECT_LT(m.max_residual_mm, kToleranceMm);
  EXPECT_NEAR(m.rotation_rad, 0.0, 1e-3);  // board x to the right, y down, not turned
}

}  // namespace

TEST(TargetPrint, PdfAt300DpiHasExactSpacingAndRadiusForEveryGridKind) {
  if (!have("pdftoppm")) GTEST_SKIP() << "pdftoppm (Debian poppler-utils) is not installed; cannot rasterise the PDF";
  const struct {
    GridSpec grid;
    bool origin_mark;
    const char* page;
  } cases[] = {
      {spec(GridKind::symmetric, 7, 5, 0.018, 0.005), true, "A4"},
      {spec(GridKind::asymmetric, 4, 9, 0.012, 0.004), false, "A4"},
      {spec(GridKind::hexagonal, 5, 9, 0.016, 0.0045), true, "A4"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(to_string(c.grid.kind));
    TempDir dir;
    const std::string pdf = dir.file("t.pdf");
    TargetOptions o;
    o.grid = c.grid;
    o.origin_mark = c.origin_mark;
    std::string why;
    o.page = *parse_page_size(c.page, &why);
    const TargetResult r = write_target(pdf, o);
    ASSERT_TRUE(r.ok()) << r.message;
    const std::string png = rasterise(pdf, dir);
    ASSERT_FALSE(png.empty()) << "pdftoppm failed on " << pdf;
    const Measured m = measure(png, c.grid, Polarity::dark);
    EXPECT_NEAR(scale_bar_mm(png, r.layout), 100.0, kToleranceMm);
    // A4 at 300 dpi, in the orientation chosen: 2480.3 x 3507.9 px (poppler rounds up or down).
    const bool landscape = m.width_px > m.height_px;
    EXPECT_NEAR(landscape ? m.height_px : m.width_px, 210.0 * kPxPerMm, 1.0);
    EXPECT_NEAR(landscape ? m.width_px : m.height_px, 297.0 * kPxPerMm, 1.0);
    expect_exact_scale(m, c.grid);
  }
}

TEST(TargetPrint, SvgAndLightPolarityHaveExactSpacingAndRadius) {
  if (!have("rsvg-convert")) GTEST_SKIP() << "rsvg-convert (Debian librsvg2-bin) is not installed; cannot rasterise the SVG";
  const GridSpec grid = spec(GridKind::symmetric, 6, 4, 0.02, 0.006);
  for (Polarity polarity : {Polarity::dark, Polarity::light}) {
    SCOPED_TRACE(polarity == Polarity::dark ? "dark" : "light");
    TempDir dir;
    const std::string svg = dir.file("t.svg");
    TargetOptions o;
    o.grid = grid;
    o.polarity = polarity;
    o.origin_mark = true;
    std::string why;
    o.page = *parse_page_size("200x180mm", &why);
    const TargetResult r = write_target(svg, o);
    ASSERT_TRUE(r.ok()) << r.message;
    const std::string png = rasterise(svg, dir);
    ASSERT_FALSE(png.empty()) << "rsvg-convert failed on " << svg;
    const Measured m = measure(png, grid, polarity);
    EXPECT_NEAR(scale_bar_mm(png, r.layout), 100.0, kToleranceMm);
    // 200 x 180 mm at 300 dpi (in either orientation).
    EXPECT_NEAR(std::max(m.width_px, m.height_px), 200.0 * kPxPerMm, 1.0);
    EXPECT_NEAR(std::min(m.width_px, m.height_px), 180.0 * kPxPerMm, 1.0);
    expect_exact_scale(m, grid);
  }
}

TEST(TargetLayout, OriginMarkIsOneSpacingFromEveryDotAndTheContentIsCentred) {
  for (GridKind kind : {GridKind::symmetric, GridKind::asymmetric, GridKind::hexagonal}) {
    SCOPED_TRACE(to_string(kind));
    TargetOptions o;
    o.grid = spec(kind, 5, 6, 0.02, 0.006);
    o.origin_mark = true;
    const TargetResult r = layout_target(o);
    ASSERT_TRUE(r.ok()) << r.message;
    const TargetLayout& L = r.layout;
    const double neighbour = kind == GridKind::asymmetric ? 20.0 * std::sqrt(2.0) : 20.0;
    ASSERT_EQ(L.origin_mark_mm.size(), 6u);
    double nearest = 1e300;
    for (std::size_t i = 0; i < L.origin_mark_mm.size(); ++i) {
      const Eigen::Vector2d a = L.origin_mark_mm[i], b = L.origin_mark_mm[(i + 1) % L.origin_mark_mm.size()];
      for (const Eigen::Vector2d& c : L.dot_centers_mm) {
        const double t = std::clamp((c - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
        nearest = std::min(nearest, (a + t * (b - a) - c).norm() - L.dot_radius_mm);
      }
    }
    EXPECT_GE(nearest, neighbour - 1e-9);  // from the outline; the L's inside is further
    EXPECT_LT(nearest, 1.5 * neighbour);   // and still near the grid
    // Dots at the object points: dot k - dot 0 = 1000 * object point k.
    const auto object = grid_object_points(o.grid);
    for (std::size_t k = 0; k < object.size(); ++k)
      EXPECT_LT((L.dot_centers_mm[k] - L.dot_centers_mm[0] - 1000.0 * object[k].head<2>()).norm(), 1e-9);
    // Without the mark, the dots are centred across the page.
    o.origin_mark = false;
    const TargetLayout plain = layout_target(o).layout;
    double lo = 1e300, hi = -1e300;
    for (const Eigen::Vector2d& c : plain.dot_centers_mm) lo = std::min(lo, c.x()), hi = std::max(hi, c.x());
    EXPECT_NEAR(0.5 * (lo + hi), 0.5 * plain.page_width_mm, 1e-9);
    // Content inside the margins.
    for (const Eigen::Vector2d& c : L.dot_centers_mm) {
      EXPECT_GE(c.x() - L.dot_radius_mm, o.margin_mm);
      EXPECT_LE(c.x() + L.dot_radius_mm, L.page_width_mm - o.margin_mm);
      EXPECT_GE(c.y() - L.dot_radius_mm, o.margin_mm);
    }
  }
}

TEST(CliTarget, WritesPdfAndSvgFromGridOrConfig) {
  TempDir dir;
  const auto pdf = run_app("target --out '" + dir.file("t.pdf") +
                           "' --grid asymmetric:4x5 --spacing-m 0.015 --radius-m 0.005 --origin-mark --page letter");
  ASSERT_EQ(pdf.exit_code, 0) << pdf.err;
  EXPECT_NE(pdf.out.find("asymmetric:4x5"), std::string::npos) << pdf.out;
  std::ifstream in(dir.file("t.pdf"), std::ios::binary);
  std::string head(5, '\0');
  in.read(head.data(), 5);
  EXPECT_EQ(head, "%PDF-");
  // The demo config's grid (10x8, 25 mm, 7.5 mm) needs A3.
  const std::string cfg = std::string(CIRCLECAL_SOURCE_DIR) + "/config/demo.yaml";
  const auto svg = run_app("target --out '" + dir.file("t.svg") + "' --config '" + cfg + "' --page A3");
  ASSERT_EQ(svg.exit_code, 0) << svg.err;
  EXPECT_NE(svg.out.find("symmetric:10x8, spacing 25 mm, dot radius 7.5 mm"), std::string::npos) << svg.out;
  EXPECT_TRUE(std::filesystem::exists(dir.file("t.svg")));
}

TEST(CliTarget, GridTooBigForThePageSaysByHowMuchAndWritesNothing) {
  TempDir dir;
  // 20 dots of 5 mm radius 20 mm apart: (20 - 1) * 20 + 2 * 5 = 390 mm wide; A4 landscape
  // holds 297 - 2 * 10 = 277 mm: 113 mm too wide.
  const auto r = run_app("target --out '" + dir.file("t.pdf") + "' --grid symmetric:20x3 --spacing-m 0.02 --radius-m 0.005");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("needs 390.0 x "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("A4 landscape holds 277.0 x 190.0 mm inside its 10 mm margins: 113.0 mm too wide"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("portrait: 190.0 x 277.0 mm, 200.0 mm too wide"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("t.pdf")));
  // A forced landscape page that is too short: 3 x 20 rows, 3 * 20 + ... on a 400x60mm page.
  const auto tall = run_app("target --out '" + dir.file("t.pdf") +
                            "' --grid symmetric:4x4 --spacing-m 0.02 --radius-m 0.005 --page 400x60mm --landscape");
  EXPECT_EQ(tall.exit_code, 1);
  EXPECT_NE(tall.err.find("400x60mm landscape holds 380.0 x 40.0 mm"), std::string::npos) << tall.err;
  EXPECT_NE(tall.err.find("too tall"), std::string::npos) << tall.err;
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

TEST(CliTarget, BadOptionsExitTwoAndBadInputExitsOne) {
  TempDir dir;
  const std::string out = " --out '" + dir.file("t.pdf") + "'";
  const std::string grid = " --grid symmetric:4x3 --spacing-m 0.02 --radius-m 0.005";
  const struct {
    std::string args;
    int exit_code;
    std::string message;
  } cases[] = {
      {"target" + out + grid + " --page B5", 2, "--page: expected A4, A3, letter or WxHmm"},
      {"target" + out + grid + " --page 0x100mm", 2, "--page: expected"},
      {"target" + out + grid + " --polarity grey", 2, "--polarity"},
      {"target" + out + grid + " --margin-mm -1", 2, "--margin-mm"},
      {"target --out '" + dir.file("t.png") + "'" + grid, 2, "--out: expected a file name ending in .pdf or .svg"},
      {"target" + out + " --grid symmetric:4x3", 2, "--grid needs --spacing-m and --radius-m"},
      {"target" + out + " --grid square:4x3 --spacing-m 0.02 --radius-m 0.005", 2, "--grid: unknown grid kind 'square'"},
      {"target" + out + " --grid symmetric:4x3 --spacing-m 0.02 --radius-m 0.011", 2, "dots overlap"},
      {"target" + out, 2, "either as --grid KIND:COLSxROWS or as --config FILE"},
      {"target" + out + grid + " --config x.yaml", 2, "either as --grid"},
      {"target" + out + " --config '" + dir.file("missing.yaml") + "'", 1, "missing.yaml: cannot open config file"},
      {"target --out '" + dir.file("no/such/dir/t.pdf") + "'" + grid, 1, "no/such/dir/t.pdf"},
  };
  for (const auto& c : cases) {
    const auto r = run_app(c.args);
    EXPECT_EQ(r.exit_code, c.exit_code) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << "\n" << r.err;
  }
  // A config with a mistake: named with its line.
  const std::string cfg = dir.file("bad.yaml");
  std::ofstream(cfg) << "images: [a.png]\ngrid: {kind: symmetric, cols: 4, rows: 3, spacing_m: -1, radius_m: 0.005}\n"
                     << "camera: {model: opencv5}\noutput: out\n";
  const auto r = run_app("target" + out + " --config '" + cfg + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("bad.yaml:2:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("grid.spacing_m"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("t.pdf")));
}
