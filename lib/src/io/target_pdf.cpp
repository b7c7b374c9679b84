// Printable targets (target.hpp): the layout is plain geometry in millimetres; cairo draws
// it into a PDF (points, 72 per inch, via a scale of 72/25.4) or an SVG (document unit mm,
// so one user unit is one millimetre), into memory, and the bytes are written atomically.
#include <circlecal/target.hpp>

#include <circlecal/atomic_file.hpp>
#include <circlecal/error.hpp>

#include <cairo-pdf.h>
#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <memory>

namespace circlecal {
namespace {

constexpr double kScaleBarMm = 100.0;
constexpr double kBarThicknessMm = 0.8;
constexpr double kTickHeightMm = 2.5;
constexpr double kTickWidthMm = 0.25;
constexpr double kBarBlockMm = 3.0;  // bar, ticks and the label beside them
constexpr double kFontMm = 2.8;      // the text's size, shrunk down to kMinFontMm to fit
constexpr double kMinFontMm = 1.8;
constexpr double kLinePitch = 1.45;  // line pitch / font size
constexpr double kMaxPageMm = 5000.0;
constexpr double kPointsPerMm = 72.0 / 25.4;
const char* const kFont = "sans-serif";

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string fmt(double v, const char* f = "%.6g") {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// Distance between neighbouring dot centres (what GridSpec::IsValid checks the radius against).
double neighbour_distance_m(const GridSpec& g) {
  return g.kind == GridKind::asymmetric ? g.spacing_m * std::sqrt(2.0) : g.spacing_m;
}

struct CairoDeleter {
  void operator()(cairo_t* cr) const { cairo_destroy(cr); }
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
using CairoPtr = std::unique_ptr<cairo_t, CairoDeleter>;
using SurfacePtr = std::unique_ptr<cairo_surface_t, CairoDeleter>;

void set_font(cairo_t* cr, double size_mm) {
  cairo_select_font_face(cr, kFont, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size_mm);
  cairo_font_options_t* o = cairo_font_options_create();
  cairo_font_options_set_hint_metrics(o, CAIRO_HINT_METRICS_OFF);
  cairo_font_options_set_hint_style(o, CAIRO_HINT_STYLE_NONE);
  cairo_set_font_options(cr, o);
  cairo_font_options_destroy(o);
}

// Advance widths of the lines at `size_mm`, measured with the font the file will use.
std::vector<double> text_widths_mm(const std::vector<std::string>& lines, double size_mm) {
  SurfacePtr s(cairo_image_surface_create(CAIRO_FORMAT_A8, 1, 1));
  CairoPtr cr(cairo_create(s.get()));
  set_font(cr.get(), size_mm);
  std::vector<double> w;
  for (const std::string& l : lines) {
    cairo_text_extents_t e;
    cairo_text_extents(cr.get(), l.c_str(), &e);
    w.push_back(std::max(e.x_advance, e.x_bearing + e.width));
  }
  return w;
}

struct Box {
  Eigen::Vector2d min{0.0, 0.0}, max{0.0, 0.0};
  double width() const { return max.x() - min.x(); }
  double height() const { return max.y() - min.y(); }
};

}  // namespace

std::optional<PageSize> parse_page_size(std::string_view text, std::string* error) {
  const std::string t = lower(text);
  if (t == "a4") return PageSize{"A4", 210.0, 297.0};
  if (t == "a3") return PageSize{"A3", 297.0, 420.0};
  if (t == "letter") return PageSize{"letter", 215.9, 279.4};
  auto fail = [&]() -> std::optional<PageSize> {
    if (error)
      *error = "expected A4, A3, letter or WxHmm (e.g. 500x400mm, each side in (0, 5000] mm), got '" +
               std::string(text) + "'";
    return std::nullopt;
  };
  if (t.size() < 3 || t.compare(t.size() - 2, 2, "mm") != 0) return fail();
  const std::string dims = t.substr(0, t.size() - 2);
  const auto x = dims.find('x');
  if (x == std::string::npos) return fail();
  auto number = [](const std::string& s, double* v) {
    if (s.empty()) return false;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(*v);
  };
  PageSize p;
  if (!number(dims.substr(0, x), &p.width_mm) || !number(dims.substr(x + 1), &p.height_mm)) return fail();
  if (!(p.width_mm > 0.0 && p.width_mm <= kMaxPageMm && p.height_mm > 0.0 && p.height_mm <= kMaxPageMm)) return fail();
  p.name = std::string(text);
  return p;
}

std::optional<PrintFormat> print_format_from_path(std::string_view path) {
  const std::string p = lower(path);
  auto ends = [&](const char* ext) {
    const std::size_t n = std::char_traits<char>::length(ext);
    return p.size() > n && p.compare(p.size() - n, n, ext) == 0;
  };
  if (ends(".pdf")) return PrintFormat::pdf;
  if (ends(".svg")) return PrintFormat::svg;
  return std::nullopt;
}

bool TargetOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  std::string why;
  if (!grid.IsValid(&why)) return fail("grid: " + why);
  if (!(page.width_mm > 0.0 && page.width_mm <= kMaxPageMm && page.height_mm > 0.0 && page.height_mm <= kMaxPageMm))
    return fail("page: each side must be in (0, 5000] mm");
  if (!(margin_mm >= 0.0 && margin_mm <= 200.0)) return fail("margin must be in [0, 200] mm, got " + fmt(margin_mm));
  if (polarity == Polarity::automatic) return fail("polarity must be dark or light for a printed target");
  return true;
}

TargetResult layout_target(const TargetOptions& o) {
  TargetResult result;
  std::string why;
  if (!o.IsValid(&why)) {
    result.message = why;
    return result;
  }
  TargetLayout& L = result.layout;
  const GridSpec& g = o.grid;
  const double r = 1000.0 * g.radius_m;
  const double sn = 1000.0 * neighbour_distance_m(g);
  L.dot_radius_mm = r;

  // Board frame, mm, relative to board point (0, 0). Every object point has x, y >= 0.
  std::vector<Eigen::Vector2d> centres;
  Box c{{1e300, 1e300}, {-1e300, -1e300}};
  for (const Eigen::Vector3d& p : grid_object_points(g)) {
    centres.emplace_back(1000.0 * p.x(), 1000.0 * p.y());
    c.min = c.min.cwiseMin(centres.back());
    c.max = c.max.cwiseMax(centres.back());
  }
  Box ink{c.min - Eigen::Vector2d(r, r), c.max + Eigen::Vector2d(r, r)};
  std::vector<Eigen::Vector2d> mark;
  if (o.origin_mark) {
    // Arms of thickness t at y = -d and x = -d: every point of the horizontal arm has
    // y <= -d + t/2 = -(sn + r), of the vertical one x <= -(sn + r), while every centre
    // has x, y >= 0; so the mark is at least sn from every dot's edge.
    const double t = std::max(0.5, 0.15 * r);
    const double d = sn + r + 0.5 * t;
    const double arm = std::max(1.5 * r, sn);
    const double o0 = -d - 0.5 * t, i0 = -d + 0.5 * t;
    mark = {{o0, o0}, {o0 + arm, o0}, {o0 + arm, i0}, {i0, i0}, {i0, o0 + arm}, {o0, o0 + arm}};
    for (const Eigen::Vector2d& p : mark) ink.min = ink.min.cwiseMin(p);
  }
  if (o.polarity == Polarity::light) {
    double pad = 1.5 * sn;
    if (o.origin_mark) pad = std::max(pad, -ink.min.x() + 0.5 * sn);  // the mark on the board, with room
    ink = Box{c.min - Eigen::Vector2d(pad, pad), c.max + Eigen::Vector2d(pad, pad)};
    L.has_board = true;
  }
  // Text glyphs are far smaller than the dots (the grid ordering refuses neighbours whose
  // radii differ by more than 1.8x), so 5 mm, or half a spacing, keeps them out of the grid.
  const double gap = o.polarity == Polarity::light ? 5.0 : std::max(5.0, 0.5 * sn);

  // The text block: bar, then the lines.
  const auto mm = [](double m) { return fmt(1000.0 * m) + " mm"; };
  const std::string kind = to_string(g.kind);
  const std::string size = std::to_string(g.cols) + "x" + std::to_string(g.rows);
  L.text_lines = {
      "circlecal target: " + kind + " " + size + " (cols x rows), spacing " + mm(g.spacing_m) + ", dot radius " +
          mm(g.radius_m) + ", " + (o.polarity == Polarity::dark ? "black dots on white" : "white dots on black"),
      "options: --grid " + kind + ":" + size + " --spacing-m " + fmt(g.spacing_m) + " --radius-m " + fmt(g.radius_m) +
          " --polarity " + (o.polarity == Polarity::dark ? "dark" : "light"),
      "PRINT AT 100% / NO SCALING (actual size): the bar above must measure 100 mm",
  };
  if (o.origin_mark) L.text_lines.push_back("L mark: board point (0, 0), dot 0; arms along board x (right) and y (down)");
  const std::string bar_label = "100 mm";
  const double bar_block_w = kScaleBarMm + 1.5 + text_widths_mm({bar_label}, kFontMm)[0];
  double font = kFontMm;
  std::vector<double> widths = text_widths_mm(L.text_lines, font);
  double text_w = *std::max_element(widths.begin(), widths.end());
  const double room = std::max(ink.width(), bar_block_w);
  if (text_w > room) {
    font = std::max(kMinFontMm, font * room / text_w);
    widths = text_widths_mm(L.text_lines, font);
    text_w = *std::max_element(widths.begin(), widths.end());
  }
  L.text_size_mm = font;
  L.line_pitch_mm = kLinePitch * font;
  const double block_w = std::max(bar_block_w, text_w);
  const double first_baseline = kBarBlockMm + 1.3 * font;
  const double block_h = first_baseline + (L.text_lines.size() - 1) * L.line_pitch_mm + 0.3 * font;
  L.content_width_mm = std::max(ink.width(), block_w);
  L.content_height_mm = ink.height() + gap + block_h;

  // Orientation.
  const double short_side = std::min(o.page.width_mm, o.page.height_mm);
  const double long_side = std::max(o.page.width_mm, o.page.height_mm);
  auto shortfall = [&](bool landscape) {
    const double w = (landscape ? long_side : short_side) - 2.0 * o.margin_mm;
    const double h = (landscape ? short_side : long_side) - 2.0 * o.margin_mm;
    return Eigen::Vector2d(std::max(0.0, L.content_width_mm - w), std::max(0.0, L.content_height_mm - h));
  };
  bool landscape = o.orientation == PageOrientation::landscape;
  if (o.orientation == PageOrientation::automatic) {
    const Eigen::Vector2d p = shortfall(false), q = shortfall(true);
    landscape = p.squaredNorm() > 0.0 && q.sum() < p.sum();
  }
  const Eigen::Vector2d miss = shortfall(landscape);
  if (miss.squaredNorm() > 0.0) {
    auto describe = [&](bool ls) {
      const Eigen::Vector2d m = shortfall(ls);
      std::string s;
      if (m.x() > 0.0) s += fmt(m.x(), "%.1f") + " mm too wide";
      if (m.y() > 0.0) s += std::string(s.empty() ? "" : " and ") + fmt(m.y(), "%.1f") + " mm too tall";
      return s;
    };
    auto holds = [&](bool ls) {
      return fmt((ls ? long_side : short_side) - 2.0 * o.margin_mm, "%.1f") + " x " +
             fmt((ls ? short_side : long_side) - 2.0 * o.margin_mm, "%.1f") + " mm";
    };
    result.status = TargetStatus::does_not_fit;
    result.message = "the target needs " + fmt(L.content_width_mm, "%.1f") + " x " + fmt(L.content_height_mm, "%.1f") +
                     " mm (dots, scale bar and text); " + o.page.name + (landscape ? " landscape" : " portrait") +
                     " holds " + holds(landscape) + " inside its " + fmt(o.margin_mm) + " mm margins: " +
                     describe(landscape);
    if (o.orientation == PageOrientation::automatic)
      result.message += std::string(" (") + (landscape ? "portrait" : "landscape") + ": " + holds(!landscape) + ", " +
                        describe(!landscape) + ")";
    result.message += "; use a larger --page, fewer dots or a smaller spacing";
    return result;
  }
  L.landscape = landscape;
  L.page_width_mm = landscape ? long_side : short_side;
  L.page_height_mm = landscape ? short_side : long_side;

  // Centred: the ink box and the text block each on the page's vertical centre line, the
  // whole content between the top and bottom margins' centre.
  const double top = 0.5 * (L.page_height_mm - L.content_height_mm);
  const Eigen::Vector2d ink_at(0.5 * (L.page_width_mm - ink.width()), top);
  L.board_origin_mm = ink_at - ink.min;
  for (const Eigen::Vector2d& p : centres) L.dot_centers_mm.push_back(L.board_origin_mm + p);
  for (const Eigen::Vector2d& p : mark) L.origin_mark_mm.push_back(L.board_origin_mm + p);
  if (L.has_board) {
    L.board_min_mm = L.board_origin_mm + ink.min;
    L.board_max_mm = L.board_origin_mm + ink.max;
  }
  const double block_x = 0.5 * (L.page_width_mm - block_w);
  const double block_y = top + ink.height() + gap;
  L.scale_bar_start_mm = {block_x, block_y};
  L.scale_bar_length_mm = kScaleBarMm;
  L.text_start_mm = {block_x, block_y + first_baseline};
  result.status = TargetStatus::ok;
  return result;
}

namespace {

void draw_target(cairo_t* cr, const TargetLayout& L, Polarity polarity) {
  const double ink = 0.0, paper = 1.0;
  const double dot = polarity == Polarity::dark ? ink : paper;
  cairo_set_source_rgb(cr, paper, paper, paper);
  cairo_rectangle(cr, 0.0, 0.0, L.page_width_mm, L.page_height_mm);
  cairo_fill(cr);
  if (L.has_board) {
    cairo_set_source_rgb(cr, ink, ink, ink);
    cairo_rectangle(cr, L.board_min_mm.x(), L.board_min_mm.y(), L.board_max_mm.x() - L.board_min_mm.x(),
                    L.board_max_mm.y() - L.board_min_mm.y());
    cairo_fill(cr);
  }
  cairo_set_source_rgb(cr, dot, dot, dot);
  for (const Eigen::Vector2d& p : L.dot_centers_mm) {
    cairo_new_sub_path(cr);
    cairo_arc(cr, p.x(), p.y(), L.dot_radius_mm, 0.0, 2.0 * M_PI);
    cairo_close_path(cr);
  }
  cairo_fill(cr);
  if (!L.origin_mark_mm.empty()) {
    cairo_move_to(cr, L.origin_mark_mm[0].x(), L.origin_mark_mm[0].y());
    for (std::size_t i = 1; i < L.origin_mark_mm.size(); ++i)
      cairo_line_to(cr, L.origin_mark_mm[i].x(), L.origin_mark_mm[i].y());
    cairo_close_path(cr);
    cairo_fill(cr);
  }
  // Scale bar on paper: the bar, ticks every 10 mm centred on their positions.
  cairo_set_source_rgb(cr, ink, ink, ink);
  const Eigen::Vector2d b = L.scale_bar_start_mm;
  cairo_rectangle(cr, b.x(), b.y(), L.scale_bar_length_mm, kBarThicknessMm);
  for (int k = 0; k <= 10; ++k)
    cairo_rectangle(cr, b.x() + 0.1 * k * L.scale_bar_length_mm - 0.5 * kTickWidthMm, b.y(), kTickWidthMm,
                    k % 5 == 0 ? kTickHeightMm : 0.6 * kTickHeightMm);
  cairo_fill(cr);
  set_font(cr, kFontMm);
  cairo_move_to(cr, b.x() + L.scale_bar_length_mm + 1.5, b.y() + kTickHeightMm);
  cairo_show_text(cr, "100 mm");
  set_font(cr, L.text_size_mm);
  for (std::size_t i = 0; i < L.text_lines.size(); ++i) {
    cairo_move_to(cr, L.text_start_mm.x(), L.text_start_mm.y() + i * L.line_pitch_mm);
    cairo_show_text(cr, L.text_lines[i].c_str());
  }
}

cairo_status_t append_bytes(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

}  // namespace

TargetResult write_target(const std::string& path, const TargetOptions& options) {
  const std::optional<PrintFormat> format = print_format_from_path(path);
  if (!format) {
    TargetResult r;
    r.message = "'" + path + "': expected a file name ending in .pdf or .svg";
    return r;
  }
  TargetResult result = layout_target(options);
  if (!result.ok()) return result;
  const TargetLayout& L = result.layout;
  std::string bytes;
  {
    SurfacePtr surface;
    if (*format == PrintFormat::pdf) {
      surface.reset(cairo_pdf_surface_create_for_stream(append_bytes, &bytes, L.page_width_mm * kPointsPerMm,
                                                        L.page_height_mm * kPointsPerMm));
    } else {
      surface.reset(cairo_svg_surface_create_for_stream(append_bytes, &bytes, L.page_width_mm, L.page_height_mm));
      cairo_svg_surface_set_document_unit(surface.get(), CAIRO_SVG_UNIT_MM);
    }
    CairoPtr cr(cairo_create(surface.get()));
    if (*format == PrintFormat::pdf) cairo_scale(cr.get(), kPointsPerMm, kPointsPerMm);
    draw_target(cr.get(), L, options.polarity);
    cairo_show_page(cr.get());
    const cairo_status_t drawn = cairo_status(cr.get());
    cr.reset();
    cairo_surface_finish(surface.get());
    const cairo_status_t status = drawn != CAIRO_STATUS_SUCCESS ? drawn : cairo_surface_status(surface.get());
    if (status != CAIRO_STATUS_SUCCESS)
      throw Error("cannot write '" + path + "': cairo: " + cairo_status_to_string(status));
  }
  write_file_atomically(path, bytes);
  return result;
}

}  // namespace circlecal
