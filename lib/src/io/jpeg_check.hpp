#pragma once
// Is a JPEG file's body complete and intact? read_image() (image_io.cpp) asks before
// OpenCV decodes, because libjpeg decodes a cut or corrupted file without failing (it
// invents what is missing). JPEG has no checksum: corruption is seen only where the
// Huffman-coded data loses step, which a cut file always does (docs/errors.md).
#include <string>
#include <string_view>
#include <vector>

namespace circlecal {

struct JpegScanCheck {
  bool checked = false;  // false: not a sequential Huffman JPEG, or not parseable here
  std::string damage;    // "" when intact (or not checked)
};

// Sequential Huffman JPEG (SOF0, SOF1), more strictly than libjpeg: every scan's
// Huffman-coded data is decoded block by block (codes and coefficient counts only) and
// must end within the last byte before its marker, at each restart marker (which must
// come in order) and at the end of the scan. libjpeg lets what is left in its bit buffer
// (up to 8 bytes) go unread without a word, which is where a corrupted stretch ends when
// the Huffman code resynchronised after it. Progressive, lossless and arithmetic-coded
// files are not checked (checked = false).
JpegScanCheck jpeg_scan_damage(std::string_view bytes);

// The file decoded once by libjpeg with its default settings, as OpenCV's imdecode uses
// them (accurate integer IDCT, fancy upsampling, RGB for three components), and checked by
// both: libjpeg's error manager prints nothing and counts the warnings that mean lost or
// corrupt data: "Premature end of JPEG file" (no EOI), "Corrupt JPEG data: premature end of
// data segment", "... extraneous bytes before marker", "bad Huffman code", resync and
// bad-progression warnings, and any fatal error; warnings about metadata (JFIF revision,
// Adobe transform, ICC) are not damage. Then jpeg_scan_damage. Any JPEG coding (baseline,
// progressive, arithmetic).
struct JpegDecode {
  std::string damage;  // "" for an intact file, else "truncated or corrupt JPEG data (WHY)"
  // The pixels, row-major, 1 (grey) or 3 (R, G, B) channels; channels = 0 when they are
  // not decoded here (a fatal error, CMYK/YCCK, Motion JPEG without Huffman tables).
  int width = 0, height = 0, channels = 0;
  std::vector<unsigned char> pixels;
};
JpegDecode jpeg_decode(std::string_view bytes);

}  // namespace circlecal
