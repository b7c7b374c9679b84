#pragma once
// Printable circle-grid targets at exact physical scale (PDF or SVG).
//
// The dots are exactly grid_object_points() (grid.hpp, docs/conventions.md) scaled to
// millimetres: board x to the right, board y down the page, so the page shows the board as
// a camera in front of it sees it. Below the dots: a 100 mm scale bar (ticks every 10 mm),
// the spec in words and as the --grid/--spacing-m/--radius-m options, and a "print at
// 100% / no scaling" warning. The whole content is centred on the page.
//
// Page frame: millimetres from the page's top-left corner, x right, y down.

#include <circlecal/grid.hpp>
#include <circlecal/image.hpp>

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace circlecal {

// A paper size as named, portrait (width <= height for the named sizes).
struct PageSize {
  std::string name = "A4";  // "A4", "A3", "letter", or the "WxHmm" text as given
  double width_mm = 210.0;
  double height_mm = 297.0;
};

// "A4" (210 x 297), "A3" (297 x 420), "letter" (215.9 x 279.4) or "WxHmm" (e.g.
// "500x400mm"; each side in (0, 5000]). Names are case-insensitive.
std::optional<PageSize> parse_page_size(std::string_view text, std::string* error);

enum class PageOrientation {
  automatic,  // portrait if the target fits, else landscape
  portrait,   // the longer page side vertical
  landscape,  // the longer page side horizontal
};

// The file format of a printable target (not TargetFormat, target_formats.hpp: the tool
// whose target description file is read).
enum class PrintFormat { pdf, svg };

// From the file name's extension (.pdf, .svg, case-insensitive); nullopt for any other.
std::optional<PrintFormat> print_format_from_path(std::string_view path);

struct TargetOptions {
  GridSpec grid;  // kind, cols, rows, spacing_m, radius_m (GridSpec::IsValid)
  PageSize page;
  PageOrientation orientation = PageOrientation::automatic;
  // dark: black dots on white paper; light: white dots on a black board that extends
  // 1.5 neighbour distances beyond the outer dot centres (more with the origin mark).
  Polarity polarity = Polarity::dark;
  double margin_mm = 10.0;  // kept free of ink on every side of the page, [0, 200]
  // An L outside the lattice at board point (0, 0), its arms along board +x and +y; every
  // point of it is at least one neighbour distance from every dot's edge.
  bool origin_mark = false;
  bool IsValid(std::string* error) const;
};

// Where everything lies on the page (page frame, mm).
struct TargetLayout {
  double page_width_mm = 0.0, page_height_mm = 0.0;  // as printed, after the orientation
  bool landscape = false;
  Eigen::Vector2d board_origin_mm{0.0, 0.0};  // board point (0, 0), i.e. dot 0
  std::vector<Eigen::Vector2d> dot_centers_mm;  // canonical order: board point p at origin + 1000 p
  double dot_radius_mm = 0.0;
  bool has_board = false;  // light polarity: the black board
  Eigen::Vector2d board_min_mm{0.0, 0.0}, board_max_mm{0.0, 0.0};
  std::vector<Eigen::Vector2d> origin_mark_mm;  // closed outline of the L; empty without
  Eigen::Vector2d scale_bar_start_mm{0.0, 0.0};  // left end of the bar's top edge
  double scale_bar_length_mm = 100.0;
  std::vector<std::string> text_lines;
  Eigen::Vector2d text_start_mm{0.0, 0.0};  // baseline of the first line, left end
  double text_size_mm = 0.0;
  double line_pitch_mm = 0.0;
  double content_width_mm = 0.0, content_height_mm = 0.0;  // dots, mark, bar and text
};

enum class TargetStatus {
  ok,
  invalid_options,  // TargetOptions::IsValid failed, or an unknown file extension
  does_not_fit,     // the content is larger than the page inside its margins
};

struct TargetResult {
  TargetStatus status = TargetStatus::invalid_options;
  // Why it failed, for a person; e.g. "the target needs 231.0 x 180.0 mm (dots, scale
  // bar and text); A4 landscape holds 277.0 x 190.0 mm inside its 10 mm margins: 12.3 mm
  // too wide (portrait: ...)".
  std::string message;
  TargetLayout layout;  // complete when ok
  bool ok() const { return status == TargetStatus::ok; }
};

// The layout alone: no file is touched.
TargetResult layout_target(const TargetOptions& options);

// Lays the target out and writes it to `path` as PDF or SVG (by its extension), with cairo,
// atomically. A status other than ok writes nothing; a failed write throws circlecal::Error
// naming the file (the previous file, if any, is untouched).
TargetResult write_target(const std::string& path, const TargetOptions& options);

}  // namespace circlecal
