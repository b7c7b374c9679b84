// Image files. read_image() refuses what it cannot safely decode before any decoder runs:
// the file's size is checked before it is read, and its header is parsed here (PNG IHDR,
// JPEG SOF, TIFF/BigTIFF IFD 0, BMP, PNM/PAM/PFM, WebP, OpenEXR dataWindow, Radiance HDR,
// Sun raster) so that an image above the pixel limit is refused without allocating its
// pixels. Formats whose header is not parsed here are refused. Then the file's body is
// checked for truncation and corruption that the codec would hide (OpenCV returns a cut
// JPEG as a whole image): JPEG by libjpeg's warnings in the one decode that also gives its
// pixels, and a block-by-block scan check (jpeg_check.cpp), PNG by its chunk lengths, CRCs
// and IEND, TIFF by its strip/tile extents. The post-decode checks (size again, channels,
// depth, NaN/Inf) catch what a header can hide.
#include "io/bytes.hpp"

#include <circlecal/error.hpp>
#include <circlecal/image_io.hpp>

#include <circlecal/atomic_file.hpp>

#include "io/jpeg_check.hpp"
#include "io/png_decode.hpp"

#include "io/codecs.hpp"

#include <opencv2/imgcodecs.hpp>  // constants; the codecs themselves: io/codecs.hpp
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <climits>
#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <utility>

namespace circlecal {
namespace {

using io_detail::Bytes;
using io_detail::be;
std::uint64_t le(Bytes b, std::size_t at, int n) {
  std::uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b[at + i]);
  return v;
}
bool starts(Bytes b, std::string_view magic) { return b.substr(0, magic.size()) == magic; }

struct Sniff {
  ImageHeader* h;
  std::string* why;
  bool fail(const std::string& m) const {
    *why = h->format.empty() ? m : h->format + " header: " + m;
    return false;
  }
  bool dims(std::int64_t w, std::int64_t hgt) const {
    if (w <= 0 || hgt <= 0)
      return fail("announces a " + std::to_string(w) + "x" + std::to_string(hgt) + " image");
    h->width = w;
    h->height = hgt;
    return true;
  }
};

bool sniff_png(Bytes b, const Sniff& s) {
  if (b.size() < 24 || b.substr(12, 4) != "IHDR") return s.fail("truncated or missing IHDR chunk");
  return s.dims(static_cast<std::int64_t>(be(b, 16, 4)), static_cast<std::int64_t>(be(b, 20, 4)));
}

bool sniff_jpeg(Bytes b, const Sniff& s) {
  std::size_t p = 2;
  while (true) {
    while (p < b.size() && static_cast<unsigned char>(b[p]) != 0xFF) ++p;  // garbage before a marker
    while (p < b.size() && static_cast<unsigned char>(b[p]) == 0xFF) ++p;  // fill bytes
    if (p >= b.size()) return s.fail("truncated before the frame header (SOF)");
    const unsigned m = static_cast<unsigned char>(b[p]);
    if (m == 0x01 || m == 0xD8 || (m >= 0xD0 && m <= 0xD7)) {
      ++p;
      continue;
    }
    if (m == 0xD9 || m == 0xDA) return s.fail("no frame header (SOF) before the image data");
    if (p + 3 > b.size()) return s.fail("truncated marker segment");
    const std::size_t len = be(b, p + 1, 2);
    if (len < 2) return s.fail("invalid marker segment length");
    const bool sof = m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC;
    if (sof) {
      if (len < 7 || p + 8 > b.size()) return s.fail("truncated frame header (SOF)");
      return s.dims(static_cast<std::int64_t>(be(b, p + 6, 2)), static_cast<std::int64_t>(be(b, p + 4, 2)));
    }
    p += 1 + len;
  }
}

bool sniff_bmp(Bytes b, const Sniff& s) {
  if (b.size() < 26) return s.fail("truncated");
  const std::uint64_t dib = le(b, 14, 4);
  if (dib == 12) return s.dims(static_cast<std::int64_t>(le(b, 18, 2)), static_cast<std::int64_t>(le(b, 20, 2)));
  const auto w = static_cast<std::int32_t>(le(b, 18, 4)), h = static_cast<std::int32_t>(le(b, 22, 4));
  return s.dims(w, h == INT32_MIN ? 0 : std::abs(h));  // negative height: top-down rows
}

// PNM P1..P6 and PFM (PF, Pf): magic, then width and height as decimal tokens, with
// '#' comments; PAM (P7): WIDTH and HEIGHT lines up to ENDHDR.
bool sniff_pnm(Bytes b, const Sniff& s) {
  std::size_t p = 2;
  auto token = [&](std::string* t) {
    t->clear();
    while (p < b.size()) {
      if (b[p] == '#') {
        while (p < b.size() && b[p] != '\n' && b[p] != '\r') ++p;
      } else if (std::isspace(static_cast<unsigned char>(b[p]))) {
        ++p;
      } else {
        break;
      }
    }
    while (p < b.size() && !std::isspace(static_cast<unsigned char>(b[p])) && b[p] != '#' && t->size() < 32)
      t->push_back(b[p++]);
    return !t->empty();
  };
  auto number = [](const std::string& t, std::int64_t* v) {
    if (t.empty() || t.size() > 12 || !std::all_of(t.begin(), t.end(), [](char c) { return c >= '0' && c <= '9'; }))
      return false;
    *v = std::stoll(t);
    return true;
  };
  std::int64_t w = -1, h = -1;
  std::string t;
  if (b[1] == '7') {
    while (token(&t) && t != "ENDHDR") {
      if (t == "WIDTH" || t == "HEIGHT") {
        std::string v;
        if (!token(&v) || !number(v, t == "WIDTH" ? &w : &h)) return s.fail("invalid " + t);
      }
    }
    if (t != "ENDHDR") return s.fail("truncated: no ENDHDR");
    if (w < 0 || h < 0) return s.fail("no WIDTH or HEIGHT");
    return s.dims(w, h);
  }
  if (!token(&t) || !number(t, &w)) return s.fail("truncated or invalid width");
  if (!token(&t) || !number(t, &h)) return s.fail("truncated or invalid height");
  return s.dims(w, h);
}

bool sniff_tiff(Bytes b, const Sniff& s) {
  const bool little = b[0] == 'I';
  auto rd = [&](std::size_t at, int n) { return little ? le(b, at, n) : be(b, at, n); };
  if (b.size() < 8) return s.fail("truncated");
  const bool big = rd(2, 2) == 43;
  if (big && b.size() < 16) return s.fail("truncated");
  const std::uint64_t ifd = big ? rd(8, 8) : rd(4, 4);
  const std::size_t count_bytes = big ? 8 : 2, entry_bytes = big ? 20 : 12, value_at = big ? 12 : 8;
  if (ifd > b.size() || b.size() - ifd < count_bytes) return s.fail("truncated: first directory outside the file");
  const std::uint64_t n = rd(ifd, static_cast<int>(count_bytes));
  std::int64_t w = -1, h = -1;
  for (std::uint64_t i = 0; i < n; ++i) {
    const std::uint64_t e = ifd + count_bytes + i * entry_bytes;
    if (i > b.size() / entry_bytes || e + entry_bytes > b.size()) return s.fail("truncated directory");
    const std::uint64_t tag = rd(e, 2), type = rd(e + 2, 2);
    if (tag != 256 && tag != 257) continue;
    std::int64_t v = -1;
    if (type == 3) v = static_cast<std::int64_t>(rd(e + value_at, 2));
    else if (type == 4) v = static_cast<std::int64_t>(rd(e + value_at, 4));
    else if (type == 16 && big) v = static_cast<std::int64_t>(std::min<std::uint64_t>(rd(e + value_at, 8), INT64_MAX));
    else return s.fail("unexpected type of the image width or length tag");
    (tag == 256 ? w : h) = v;
  }
  if (w < 0 || h < 0) return s.fail("no ImageWidth or ImageLength tag");
  return s.dims(w, h);
}

bool sniff_webp(Bytes b, const Sniff& s) {
  if (b.size() < 30) return s.fail("truncated");
  const Bytes chunk = b.substr(12, 4);
  if (chunk == "VP8X") return s.dims(static_cast<std::int64_t>(le(b, 24, 3)) + 1, static_cast<std::int64_t>(le(b, 27, 3)) + 1);
  if (chunk == "VP8L") {
    if (static_cast<unsigned char>(b[20]) != 0x2F) return s.fail("bad lossless signature");
    const std::uint64_t bits = le(b, 21, 4);
    return s.dims(static_cast<std::int64_t>(bits & 0x3FFF) + 1, static_cast<std::int64_t>((bits >> 14) & 0x3FFF) + 1);
  }
  if (chunk == "VP8 ") {
    if (be(b, 23, 3) != 0x9D012A) return s.fail("bad frame start code");
    return s.dims(static_cast<std::int64_t>(le(b, 26, 2) & 0x3FFF), static_cast<std::int64_t>(le(b, 28, 2) & 0x3FFF));
  }
  return s.fail("unknown first chunk");
}

bool sniff_exr(Bytes b, const Sniff& s) {
  std::size_t p = 8;
  while (true) {
    const std::size_t name_end = b.find('\0', p);
    if (name_end == Bytes::npos) return s.fail("truncated attribute list");
    const Bytes name = b.substr(p, name_end - p);
    if (name.empty()) return s.fail("no dataWindow attribute");
    const std::size_t type_end = b.find('\0', name_end + 1);
    if (type_end == Bytes::npos || type_end + 5 > b.size()) return s.fail("truncated attribute");
    const Bytes type = b.substr(name_end + 1, type_end - name_end - 1);
    const std::uint64_t size = le(b, type_end + 1, 4);
    const std::size_t value = type_end + 5;
    if (size > b.size() - value) return s.fail("truncated attribute value");
    if (name == "dataWindow") {
      if (type != "box2i" || size != 16) return s.fail("dataWindow is not a box2i");
      auto i32 = [&](int k) { return static_cast<std::int64_t>(static_cast<std::int32_t>(le(b, value + 4 * k, 4))); };
      return s.dims(i32(2) - i32(0) + 1, i32(3) - i32(1) + 1);
    }
    p = value + size;
  }
}

// Radiance HDR: header lines up to an empty line, then "-Y H +X W" (or another orientation).
bool sniff_hdr(Bytes b, const Sniff& s) {
  const std::size_t blank = b.find("\n\n");
  if (blank == Bytes::npos) return s.fail("truncated header");
  const std::size_t end = b.find('\n', blank + 2);
  if (end == Bytes::npos) return s.fail("truncated resolution line");
  char a1[3] = {}, a2[3] = {};
  long long n1 = 0, n2 = 0;
  const std::string line(b.substr(blank + 2, std::min<std::size_t>(end - blank - 2, 64)));
  if (std::sscanf(line.c_str(), "%2s %lld %2s %lld", a1, &n1, a2, &n2) != 4 || n1 > (1LL << 40) || n2 > (1LL << 40))
    return s.fail("invalid resolution line");
  return s.dims(n2, n1);
}

bool sniff_sun(Bytes b, const Sniff& s) {
  if (b.size() < 12) return s.fail("truncated");
  return s.dims(static_cast<std::int64_t>(be(b, 4, 4)), static_cast<std::int64_t>(be(b, 8, 4)));
}

bool exr_enabled() {
  const char* v = std::getenv("OPENCV_IO_ENABLE_OPENEXR");
  if (!v) return false;
  std::string s(v);
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s == "1" || s == "true" || s == "on" || s == "yes";
}

std::string pixels_text(std::int64_t w, std::int64_t h) { return std::to_string(w) + "x" + std::to_string(h); }

// ---- Damage checks: each returns "" for an intact body, else why it is truncated or corrupt.

std::string chunk_name(Bytes type) {
  const bool letters = std::all_of(type.begin(), type.end(), [](char c) { return std::isalpha(static_cast<unsigned char>(c)); });
  return letters ? "'" + std::string(type) + "'" : "of invalid type";
}

// PNG: every chunk from the signature to IEND, each complete with a matching CRC. A zlib
// stream cut short inside intact chunks is left to libpng, which refuses it.
std::string png_damage(Bytes b) {
  std::size_t p = 8;
  bool idat = false;
  while (true) {
    if (b.size() - p < 12)
      return "truncated PNG: the file ends at byte " + std::to_string(b.size()) + " before the IEND chunk";
    const std::uint64_t len = be(b, p, 4);
    const Bytes type = b.substr(p + 4, 4);
    const std::string at = " at byte " + std::to_string(p);
    if (len > 0x7FFFFFFFu) return "corrupt PNG: chunk " + chunk_name(type) + at + " has an invalid length";
    if (len > b.size() - p - 12)
      return "truncated PNG: chunk " + chunk_name(type) + at + " needs " + std::to_string(len + 12) +
             " bytes, the file ends after " + std::to_string(b.size() - p);
    if (png_crc32(b.data() + p + 4, 4 + len) != be(b, p + 8 + len, 4))
      return "corrupt PNG: CRC mismatch in chunk " + chunk_name(type) + at;
    if (type == "IDAT") idat = true;
    if (type == "IEND") return idat ? "" : "corrupt PNG: no IDAT chunk before IEND";
    p += 12 + len;
  }
}

// TIFF: every strip or tile of the first directory (the image OpenCV decodes) lies inside
// the file. Uncompressed data has no checksum: corruption that keeps the layout is not seen.
std::string tiff_damage(Bytes b) {
  const bool little = b[0] == 'I';
  auto rd = [&](std::size_t at, int n) { return little ? le(b, at, n) : be(b, at, n); };
  const bool big = rd(2, 2) == 43;
  const std::uint64_t ifd = big ? rd(8, 8) : rd(4, 4);  // inside the file: checked by sniff_tiff
  const std::size_t count_bytes = big ? 8 : 2, entry_bytes = big ? 20 : 12, value_at = big ? 12 : 8;
  const std::size_t inline_bytes = big ? 8 : 4;
  const std::uint64_t n = rd(ifd, static_cast<int>(count_bytes));
  std::vector<std::uint64_t> offsets, counts;
  std::string unit = "strip";
  for (std::uint64_t i = 0; i < n; ++i) {
    const std::uint64_t e = ifd + count_bytes + i * entry_bytes;
    const std::uint64_t tag = rd(e, 2), type = rd(e + 2, 2), count = rd(e + 4, big ? 8 : 4);
    if (tag != 273 && tag != 279 && tag != 324 && tag != 325) continue;
    const int size = type == 3 ? 2 : type == 4 ? 4 : type == 16 ? 8 : 0;
    if (size == 0) return "corrupt TIFF: the strip or tile tags have an unexpected type";
    if (count > b.size() / static_cast<std::uint64_t>(size))
      return "corrupt TIFF: more strips or tiles announced than the file has bytes";
    std::uint64_t at = e + value_at;
    if (count * size > inline_bytes) {
      at = rd(e + value_at, big ? 8 : 4);
      if (at > b.size() || count * size > b.size() - at)
        return "truncated TIFF: the list of strip or tile offsets lies beyond the end of the file";
    }
    std::vector<std::uint64_t>& out = tag == 273 || tag == 324 ? offsets : counts;
    if (tag == 324) unit = "tile";
    out.clear();
    for (std::uint64_t k = 0; k < count; ++k) out.push_back(rd(at + k * size, size));
  }
  if (counts.empty()) return "";  // no byte counts (libtiff estimates them): nothing to check
  if (counts.size() != offsets.size())
    return "corrupt TIFF: " + std::to_string(offsets.size()) + " " + unit + " offsets but " +
           std::to_string(counts.size()) + " byte counts";
  for (std::size_t k = 0; k < offsets.size(); ++k)
    if (offsets[k] > b.size() || counts[k] > b.size() - offsets[k])
      return "truncated TIFF: " + unit + " " + std::to_string(k + 1) + " of " + std::to_string(offsets.size()) +
             " (bytes " + std::to_string(offsets[k]) + " to " + std::to_string(offsets[k] + counts[k]) +
             ") lies beyond the end of the file (" + std::to_string(b.size()) + " bytes)";
  return "";
}

// The body's damage, and its pixels where they are decoded here: a JPEG by the decode that
// checks it (jpeg_decode, OpenCV's pixels to the bit), an intact greyscale PNG by
// decode_gray_png. Empty pixels leave the file to OpenCV, whose other decoders refuse a cut
// file themselves (BMP, PNM/PFM, Sun raster: "Unexpected end of input stream"; WebP,
// Radiance HDR, OpenEXR: their libraries).
struct Body {
  std::string damage;
  cv::Mat decoded;
};
Body read_body(Bytes b, const std::string& format) {
  Body out;
  if (format == "JPEG") {
    JpegDecode jpeg = jpeg_decode(b);
    out.damage = std::move(jpeg.damage);
    if (!jpeg.pixels.empty() && jpeg.pixels.channels() == 3) cv::cvtColor(jpeg.pixels, out.decoded, cv::COLOR_RGB2GRAY);  // as BGR2GRAY of OpenCV's BGR
    else out.decoded = jpeg.pixels;
  } else if (format == "PNG") {
    out.damage = png_damage(b);
    if (out.damage.empty()) out.decoded = decode_gray_png(b);
  } else if (format == "TIFF") {
    out.damage = tiff_damage(b);
  }
  return out;
}

}  // namespace

bool read_image_header(std::string_view b, ImageHeader* header, std::string* why) {
  *header = ImageHeader{};
  std::string unused;
  if (!why) why = &unused;
  const Sniff s{header, why};
  auto is = [&](const char* format) {
    header->format = format;
    return true;
  };
  if (starts(b, "\x89PNG\r\n\x1a\n") && is("PNG")) return sniff_png(b, s);
  if (starts(b, "\xFF\xD8") && is("JPEG")) return sniff_jpeg(b, s);
  if ((starts(b, std::string_view("II*\0", 4)) || starts(b, std::string_view("MM\0*", 4)) ||
       starts(b, std::string_view("II+\0", 4)) || starts(b, std::string_view("MM\0+", 4))) &&
      is("TIFF"))
    return sniff_tiff(b, s);
  if (starts(b, "BM") && is("BMP")) return sniff_bmp(b, s);
  if (b.size() >= 2 && b[0] == 'P' && ((b[1] >= '1' && b[1] <= '7') || b[1] == 'F' || b[1] == 'f') &&
      is(b[1] == 'F' || b[1] == 'f' ? "PFM" : "PNM"))
    return sniff_pnm(b, s);
  if (b.size() >= 12 && starts(b, "RIFF") && b.substr(8, 4) == "WEBP" && is("WebP")) return sniff_webp(b, s);
  if (starts(b, "\x76\x2f\x31\x01") && is("OpenEXR")) return sniff_exr(b, s);
  if ((starts(b, "#?RADIANCE") || starts(b, "#?RGBE")) && is("Radiance HDR")) return sniff_hdr(b, s);
  if (starts(b, "\x59\xa6\x6a\x95") && is("Sun raster")) return sniff_sun(b, s);
  *why =
      "unrecognised format (read_image accepts PNG, JPEG, TIFF, BMP, PNM/PAM/PFM, WebP, OpenEXR, Radiance HDR, "
      "Sun raster)";
  return false;
}

GrayImage decode_image(std::string_view bytes, const std::string& name, const ImageReadOptions& options,
                       std::string* warning) {
  if (warning) warning->clear();
  const std::string what = "cannot read image '" + name + "': ";
  if (bytes.empty()) throw Error(what + "the file is empty");
  ImageHeader header;
  std::string why;
  if (!read_image_header(bytes, &header, &why)) throw Error(what + "not a decodable image: " + why);
  if (bytes.size() > static_cast<std::size_t>(INT_MAX)) throw Error(what + "the file is larger than 2 GiB");
  // As doubles first: the header's width and height may each be up to 2^63.
  const double pixels = static_cast<double>(header.width) * static_cast<double>(header.height);
  if (pixels > static_cast<double>(options.max_pixels) || (pixels < 4e18 && header.width * header.height > options.max_pixels))
    throw Error(what + header.format + " header announces " + pixels_text(header.width, header.height) +
                " pixels, which exceeds the limit of " + std::to_string(options.max_pixels) +
                " pixels (ImageReadOptions::max_pixels)");
  if (header.format == "OpenEXR" && !exr_enabled())
    throw Error(what + "OpenEXR decoding is disabled in OpenCV; set OPENCV_IO_ENABLE_OPENEXR=1 to allow it");
  Body body = read_body(bytes, header.format);
  const std::string& damage = body.damage;
  if (!damage.empty() && !options.allow_truncated) throw Error(what + damage);
  cv::Mat decoded = std::move(body.decoded);
  if (decoded.empty()) {
    try {
      const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
      decoded = io_detail::imdecode(buffer, cv::IMREAD_UNCHANGED | cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
    } catch (const cv::Exception& e) {
      throw Error(what + "the decoder failed (" + e.msg + ")");
    }
  }
  if (decoded.empty())
    throw Error(what + "not a decodable image (" +
                (damage.empty() ? "corrupt, truncated or unsupported " + header.format + " variant" : damage) + ")");
  if (static_cast<std::int64_t>(decoded.rows) * decoded.cols > options.max_pixels)
    throw Error(what + pixels_text(decoded.cols, decoded.rows) + " pixels exceeds the limit of " +
                std::to_string(options.max_pixels) + " pixels (ImageReadOptions::max_pixels)");
  if (!damage.empty() && warning)
    *warning = "image '" + name + "': " + damage + "; decoded anyway (allow_truncated)";
  cv::Mat gray;
  switch (decoded.channels()) {
    case 1: gray = decoded; break;
    case 2: cv::extractChannel(decoded, gray, 0); break;  // grey + alpha
    case 3: cv::cvtColor(decoded, gray, cv::COLOR_BGR2GRAY); break;
    case 4: cv::cvtColor(decoded, gray, cv::COLOR_BGRA2GRAY); break;
    default: throw Error(what + "unsupported channel count " + std::to_string(decoded.channels()));
  }
  double scale = 1.0;
  switch (gray.depth()) {
    case CV_8U: scale = 1.0; break;
    case CV_16U: scale = 1.0 / 257.0; break;
    case CV_32F:
    case CV_64F: scale = 1.0; break;
    default: throw Error(what + "unsupported sample type (signed integer samples)");
  }
  GrayImage image(gray.cols, gray.rows);
  cv::Mat f(gray.rows, gray.cols, CV_32F, image.pixels.data());
  gray.convertTo(f, CV_32F, scale);  // into the image's own pixels (same size and type: no new buffer)
  // Only floating-point files can hold NaN or infinities.
  if (gray.depth() == CV_32F || gray.depth() == CV_64F) {
    std::int64_t non_finite = 0;
    int first_x = -1, first_y = -1;
    for (int y = 0; y < f.rows; ++y) {
      const float* row = f.ptr<float>(y);
      for (int x = 0; x < f.cols; ++x)
        if (!std::isfinite(row[x]) && non_finite++ == 0) first_x = x, first_y = y;
    }
    if (non_finite > 0)
      throw Error(what + std::to_string(non_finite) + " pixel value" + (non_finite > 1 ? "s are" : " is") +
                  " NaN or infinite (the first at x=" + std::to_string(first_x) + ", y=" + std::to_string(first_y) +
                  ")");
  }
  return image;
}

GrayImage read_image(const std::string& path, const ImageReadOptions& options, std::string* warning) {
  if (warning) warning->clear();
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error("cannot read image '" + path + "': no such file");
  if (fs::is_directory(path, ec)) throw Error("cannot read image '" + path + "': it is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot read image '" + path + "': permission denied or unreadable");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  if (size < 0 || !in) throw Error("cannot read image '" + path + "': cannot determine the file's size");
  if (size > options.max_file_bytes)
    throw Error("cannot read image '" + path + "': the file has " + std::to_string(size) +
                " bytes, which exceeds the limit of " + std::to_string(options.max_file_bytes) +
                " bytes (ImageReadOptions::max_file_bytes)");
  std::string bytes(static_cast<std::size_t>(size), '\0');
  if (size > 0 && !in.read(bytes.data(), size)) throw Error("cannot read image '" + path + "': read error");
  return decode_image(bytes, path, options, warning);
}

void write_png(const std::string& path, const GrayImage& image, SampleDepth depth) {
  if (image.empty()) throw Error("cannot write '" + path + "': empty image");
  cv::Mat out;
  if (depth == SampleDepth::u8) {
    out.create(image.height, image.width, CV_8UC1);
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x) out.at<uchar>(y, x) = cv::saturate_cast<uchar>(image.at(x, y));
  } else {
    out.create(image.height, image.width, CV_16UC1);
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x)
        out.at<unsigned short>(y, x) = cv::saturate_cast<unsigned short>(std::round(image.at(x, y) * 257.0));
  }
  std::vector<uchar> bytes;
  if (!io_detail::imencode(".png", out, &bytes)) throw Error("cannot write '" + path + "': PNG encoding failed");
  write_file_atomically(path, std::string(bytes.begin(), bytes.end()));
}

}  // namespace circlecal
