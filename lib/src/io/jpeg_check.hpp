#pragma once
// Is a JPEG file's body complete and intact? read_image() (image_io.cpp) asks, and takes
// the pixels of the decode that tells it, because libjpeg decodes a cut or corrupted file
// without failing (it invents what is missing). JPEG has no checksum: corruption is seen
// only where the Huffman-coded data loses step, which a cut file always does
// (docs/errors.md).
#include <opencv2/core.hpp>

#include <string>
#include <string_view>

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
  // CV_8UC1 (grey) or CV_8UC3 (R, G, B); empty when not decoded here (a fatal error,
  // CMYK/YCCK, Motion JPEG without Huffman tables).
  cv::Mat pixels;
};
JpegDecode jpeg_decode(std::string_view bytes);

}  // namespace circlecal
