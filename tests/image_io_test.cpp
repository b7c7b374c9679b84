// Image files: depths, colour, and clear errors naming the file.
#include <circlecal/error.hpp>
#include <circlecal/image_io.hpp>

#include "io/codecs.hpp"
#include "io/jpeg_check.hpp"
#include "test_util.hpp"

#include <gtest/gtest.h>

#include <dlfcn.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <jpeglib.h>
#include <random>

using namespace circlecal;

namespace {
GrayImage ramp(int w, int h) {
  GrayImage img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img.at(x, y) = static_cast<float>((x * 7 + y * 3) % 256);
  return img;
}
void expect_error_naming(const std::string& path, const std::string& fragment) {
  try {
    read_image(path);
    FAIL() << "no error for " << path;
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find(fragment), std::string::npos) << msg;
  }
}
}  // namespace

TEST(ImageIO, EightBitRoundTripIsExact) {
  test::TempDir dir;
  const GrayImage img = ramp(37, 21);
  write_png(dir.file("a.png"), img, SampleDepth::u8);
  const GrayImage back = read_image(dir.file("a.png"));
  ASSERT_EQ(back.width, 37);
  ASSERT_EQ(back.height, 21);
  EXPECT_EQ(back.pixels, img.pixels);
}

TEST(ImageIO, SixteenBitKeepsFractionsInEightBitUnits) {
  test::TempDir dir;
  GrayImage img(8, 4, 100.25f);
  write_png(dir.file("b.png"), img, SampleDepth::u16);
  const GrayImage back = read_image(dir.file("b.png"));
  // One 16-bit step is 1/257 of an 8-bit level: the round trip is within half a step.
  for (float v : back.pixels) EXPECT_NEAR(v, 100.25, 0.5 / 257.0 + 1e-6);
}

TEST(ImageIO, ColourAndAlphaBecomeGrey) {
  test::TempDir dir;
  cv::Mat bgr(5, 6, CV_8UC3, cv::Scalar(40, 120, 200)), bgra(5, 6, CV_8UC4, cv::Scalar(40, 120, 200, 17));
  ASSERT_TRUE(cv::imwrite(dir.file("c.png"), bgr));
  ASSERT_TRUE(cv::imwrite(dir.file("d.png"), bgra));
  ASSERT_TRUE(cv::imwrite(dir.file("e.tiff"), bgr));
  const double expected = 0.114 * 40 + 0.587 * 120 + 0.299 * 200;  // OpenCV's BGR->grey weights
  for (const char* name : {"c.png", "d.png", "e.tiff"}) {
    const GrayImage g = read_image(dir.file(name));
    EXPECT_NEAR(g.at(3, 2), expected, 0.51) << name;  // rounding to 8 bits
  }
}

TEST(ImageIO, MissingEmptyCorruptAndDirectoryGiveClearErrors) {
  test::TempDir dir;
  expect_error_naming(dir.file("missing.png"), "no such file");
  { std::ofstream(dir.file("empty.png")); }
  expect_error_naming(dir.file("empty.png"), "empty");
  {
    std::ofstream f(dir.file("corrupt.png"), std::ios::binary);
    f << "\x89PNG\r\n\x1a\n this is not really a png";
  }
  expect_error_naming(dir.file("corrupt.png"), "not a decodable image");
  expect_error_naming(dir.path().string(), "directory");
}

TEST(ImageIO, TruncatedFileIsAnError) {
  test::TempDir dir;
  write_png(dir.file("full.png"), ramp(64, 64), SampleDepth::u8);
  std::ifstream in(dir.file("full.png"), std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream(dir.file("cut.png"), std::ios::binary) << bytes.substr(0, bytes.size() / 3);
  EXPECT_THROW(read_image(dir.file("cut.png")), Error);
}

TEST(ImageIO, RefusesImagesAboveThePixelLimit) {
  test::TempDir dir;
  write_png(dir.file("big.png"), ramp(200, 100), SampleDepth::u8);
  ImageReadOptions o;
  o.max_pixels = 10000;
  try {
    read_image(dir.file("big.png"), o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("exceeds the limit"), std::string::npos) << e.what();
  }
}

TEST(ImageIO, AtomicWriteLeavesNoTemporaryFiles) {
  test::TempDir dir;
  write_png(dir.file("x.png"), ramp(10, 10), SampleDepth::u8);
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1);
  EXPECT_THROW(write_png(dir.file("no/such/dir/x.png"), ramp(10, 10), SampleDepth::u8), Error);
}

namespace {
std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
std::string error_of(const std::string& path, const ImageReadOptions& o = {}) {
  try {
    read_image(path, o);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}
void put_be32(std::string* s, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) (*s)[at + i] = static_cast<char>(v >> (24 - 8 * i));
}
}  // namespace

TEST(ImageIO, HeaderDimensionsOfEveryAcceptedFormat) {
  test::TempDir dir;
  cv::Mat grey(23, 37, CV_8UC1, cv::Scalar(90)), colour(23, 37, CV_8UC3, cv::Scalar(1, 2, 3));
  cv::Mat f(23, 37, CV_32FC1, cv::Scalar(90.5)), fc(23, 37, CV_32FC3, cv::Scalar(0.5, 0.25, 0.125));
  const std::vector<std::pair<std::string, cv::Mat>> files = {
      {"a.png", grey}, {"a.jpg", grey}, {"a.tiff", grey}, {"a.bmp", colour}, {"a.pgm", grey}, {"a.ppm", colour},
      {"a.pfm", f},    {"a.webp", colour}, {"a.hdr", fc},  {"a.ras", colour}, {"f.tiff", f}};
  for (const auto& [name, mat] : files) {
    ASSERT_TRUE(cv::imwrite(dir.file(name), mat)) << name;
    ImageHeader h;
    std::string why;
    ASSERT_TRUE(read_image_header(slurp(dir.file(name)), &h, &why)) << name << ": " << why;
    EXPECT_EQ(h.width, 37) << name << " (" << h.format << ")";
    EXPECT_EQ(h.height, 23) << name << " (" << h.format << ")";
    const GrayImage img = read_image(dir.file(name));
    EXPECT_EQ(img.width, 37) << name;
    EXPECT_EQ(img.height, 23) << name;
  }
  EXPECT_NEAR(read_image(dir.file("f.tiff")).at(5, 5), 90.5, 1e-6) << "float samples are grey values as they are";
  // Hand-written PAM, and a PGM with comments.
  std::ofstream(dir.file("c.pgm"), std::ios::binary) << "P5\n# a comment\n3 # width\n2\n255\n" << std::string(6, '\x40');
  EXPECT_EQ(read_image(dir.file("c.pgm")).width, 3);
  ImageHeader h;
  ASSERT_TRUE(read_image_header("P7\nWIDTH 5\nHEIGHT 4\nDEPTH 1\nMAXVAL 255\nTUPLTYPE GRAYSCALE\nENDHDR\n", &h, nullptr));
  EXPECT_EQ(h.width, 5);
  EXPECT_EQ(h.height, 4);
}

TEST(ImageIO, OnePixelSixteenBitColourAndAlphaImagesRead) {
  test::TempDir dir;
  ASSERT_TRUE(cv::imwrite(dir.file("one.png"), cv::Mat(1, 1, CV_8UC1, cv::Scalar(77))));
  const GrayImage one = read_image(dir.file("one.png"));
  ASSERT_EQ(one.width, 1);
  ASSERT_EQ(one.height, 1);
  EXPECT_EQ(one.at(0, 0), 77.0f);
  ASSERT_TRUE(cv::imwrite(dir.file("c16.png"), cv::Mat(4, 5, CV_16UC3, cv::Scalar(257 * 10, 257 * 20, 257 * 30))));
  EXPECT_NEAR(read_image(dir.file("c16.png")).at(2, 2), 0.114 * 10 + 0.587 * 20 + 0.299 * 30, 0.01);
  ASSERT_TRUE(cv::imwrite(dir.file("a16.png"), cv::Mat(4, 5, CV_16UC4, cv::Scalar(257 * 10, 257 * 20, 257 * 30, 0))));
  EXPECT_NEAR(read_image(dir.file("a16.png")).at(2, 2), 0.114 * 10 + 0.587 * 20 + 0.299 * 30, 0.01)
      << "alpha is dropped, even a fully transparent one";
}

TEST(ImageIO, WrongFormatAndForgedHeadersAreRefusedBeforeDecoding) {
  test::TempDir dir;
  std::ofstream(dir.file("text.png")) << "this is a text file named .png\n";
  expect_error_naming(dir.file("text.png"), "not a decodable image: unrecognised format");
  std::ofstream(dir.file("j2k.png"), std::ios::binary) << std::string("\x00\x00\x00\x0cjP  \r\n\x87\n", 12);
  expect_error_naming(dir.file("j2k.png"), "unrecognised format");
  // A PNG whose IHDR announces 100000 x 50000 pixels (5 gigapixels) in 70 bytes: refused
  // from the header, so nothing is allocated for its pixels.
  write_png(dir.file("small.png"), ramp(8, 8), SampleDepth::u8);
  std::string forged = slurp(dir.file("small.png"));
  put_be32(&forged, 16, 100000);
  put_be32(&forged, 20, 50000);
  std::ofstream(dir.file("huge.png"), std::ios::binary) << forged;
  const std::string msg = error_of(dir.file("huge.png"));
  EXPECT_NE(msg.find(dir.file("huge.png")), std::string::npos) << msg;
  EXPECT_NE(msg.find("PNG header announces 100000x50000 pixels, which exceeds the limit of 100000000 pixels"),
            std::string::npos)
      << msg;
  put_be32(&forged, 16, 0);
  std::ofstream(dir.file("zero.png"), std::ios::binary) << forged;
  expect_error_naming(dir.file("zero.png"), "PNG header: announces a 0x50000 image");
  // JPEG and TIFF headers cut before their dimensions.
  write_png(dir.file("tmp.png"), ramp(40, 30), SampleDepth::u8);
  cv::Mat m(30, 40, CV_8UC1, cv::Scalar(5));
  ASSERT_TRUE(cv::imwrite(dir.file("full.jpg"), m));
  ASSERT_TRUE(cv::imwrite(dir.file("full.tiff"), m));
  std::ofstream(dir.file("cut.jpg"), std::ios::binary) << slurp(dir.file("full.jpg")).substr(0, 30);
  expect_error_naming(dir.file("cut.jpg"), "JPEG header: truncated");
  std::ofstream(dir.file("cut.tiff"), std::ios::binary) << slurp(dir.file("full.tiff")).substr(0, 6);
  expect_error_naming(dir.file("cut.tiff"), "TIFF header: truncated");
}

TEST(ImageIO, TruncatedAfterTheHeaderNamesTheFile) {
  test::TempDir dir;
  write_png(dir.file("full.png"), ramp(64, 64), SampleDepth::u8);
  std::ofstream(dir.file("cut.png"), std::ios::binary) << slurp(dir.file("full.png")).substr(0, 60);
  expect_error_naming(dir.file("cut.png"), "truncated PNG: chunk 'IDAT' at byte 33 needs");
}

TEST(ImageIO, NonFiniteFloatSamplesAreRefused) {
  test::TempDir dir;
  cv::Mat f(6, 7, CV_32FC1, cv::Scalar(100.0));
  f.at<float>(2, 3) = std::numeric_limits<float>::quiet_NaN();
  f.at<float>(4, 1) = std::numeric_limits<float>::infinity();
  ASSERT_TRUE(cv::imwrite(dir.file("nan.tiff"), f));
  ASSERT_TRUE(cv::imwrite(dir.file("nan.pfm"), f));
  for (const char* name : {"nan.tiff", "nan.pfm"})
    expect_error_naming(dir.file(name), "2 pixel values are NaN or infinite (the first at x=3, y=2)");
  cv::Mat d(3, 3, CV_64FC1, cv::Scalar(1e300));  // finite as a double, infinite as a float
  ASSERT_TRUE(cv::imwrite(dir.file("big.tiff"), d));
  expect_error_naming(dir.file("big.tiff"), "9 pixel values are NaN or infinite");
}

TEST(ImageIO, RefusesFilesAboveTheByteLimitBeforeReadingThem) {
  test::TempDir dir;
  write_png(dir.file("a.png"), ramp(50, 50), SampleDepth::u8);
  ImageReadOptions o;
  o.max_file_bytes = 100;
  const std::string msg = error_of(dir.file("a.png"), o);
  EXPECT_NE(msg.find(dir.file("a.png")), std::string::npos) << msg;
  EXPECT_NE(msg.find("bytes, which exceeds the limit of 100 bytes"), std::string::npos) << msg;
}

TEST(ImageIO, OpenExrNeedsOpenCvsSwitch) {
  // An OpenEXR header (magic, version, then attributes ending in an empty name).
  std::string exr("\x76\x2f\x31\x01\x02\x00\x00\x00", 8);
  exr += std::string("dataWindow\0box2i\0", 17);
  exr += std::string("\x10\x00\x00\x00", 4);
  for (std::int32_t v : {0, 0, 9, 4}) exr += std::string(reinterpret_cast<const char*>(&v), 4);  // little-endian host
  exr += std::string(1, '\0');
  ImageHeader h;
  std::string why;
  ASSERT_TRUE(read_image_header(exr, &h, &why)) << why;
  EXPECT_EQ(h.format, "OpenEXR");
  EXPECT_EQ(h.width, 10);
  EXPECT_EQ(h.height, 5);
  if (!std::getenv("OPENCV_IO_ENABLE_OPENEXR")) {
    try {
      decode_image(exr, "x.exr");
      FAIL();
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("'x.exr': OpenEXR decoding is disabled in OpenCV"), std::string::npos) << e.what();
    }
  }
}

// ---- Truncated and partly corrupt files (docs/errors.md). A rendered demo view (dots on a
// smooth background) as the picture; JPEGs written by OpenCV in several encodings.
namespace {
const std::string kDemo = std::string(CIRCLECAL_SOURCE_DIR) + "/data/demo";

void put(const std::string& path, const std::string& bytes) { std::ofstream(path, std::ios::binary) << bytes; }

cv::Mat demo_view() { return cv::imread(kDemo + "/view_00.png", cv::IMREAD_UNCHANGED); }

struct JpegVariant {
  const char* name;
  std::vector<int> params;
};
std::vector<JpegVariant> jpeg_variants() {
  return {{"baseline", {cv::IMWRITE_JPEG_QUALITY, 95}},
          {"low quality", {cv::IMWRITE_JPEG_QUALITY, 10}},
          {"progressive", {cv::IMWRITE_JPEG_PROGRESSIVE, 1}},
          {"optimized", {cv::IMWRITE_JPEG_OPTIMIZE, 1}},
          {"restart markers", {cv::IMWRITE_JPEG_RST_INTERVAL, 4}}};
}

std::string encode(const cv::Mat& m, const std::string& ext, const std::vector<int>& params = {}) {
  std::vector<uchar> buf;
  EXPECT_TRUE(cv::imencode(ext, m, buf, params)) << ext;
  return std::string(buf.begin(), buf.end());
}

// read_image's message, and the warning it gives with allow_truncated.
struct Outcome {
  std::string error, warning;
  int width = 0;
};
Outcome read(const std::string& path, bool allow_truncated) {
  ImageReadOptions o;
  o.allow_truncated = allow_truncated;
  Outcome r;
  try {
    r.width = read_image(path, o, &r.warning).width;
  } catch (const Error& e) {
    r.error = e.what();
  }
  return r;
}
}  // namespace

TEST(ImageIO, TruncatedJpegIsAnErrorNamingTheFile) {
  test::TempDir dir;
  const cv::Mat view = demo_view();
  ASSERT_FALSE(view.empty());
  for (const JpegVariant& v : jpeg_variants()) {
    SCOPED_TRACE(v.name);
    const std::string full = encode(view, ".jpg", v.params);
    // A third, most of it, and all but the EOI marker: libjpeg alone accepts every one.
    for (const std::size_t keep : {full.size() / 3, full.size() * 9 / 10, full.size() - 2}) {
      const std::string path = dir.file("cut.jpg");
      put(path, full.substr(0, keep));
      ASSERT_FALSE(cv::imread(path, cv::IMREAD_GRAYSCALE).empty()) << "OpenCV decodes it (grey-filled)";
      const Outcome r = read(path, false);
      EXPECT_NE(r.error.find("cannot read image '" + path + "': truncated or corrupt JPEG data (libjpeg: Premature "
                             "end of JPEG file"),
                std::string::npos)
          << keep << " of " << full.size() << " bytes: " << r.error;
    }
    // Bytes after the EOI marker are not damage.
    put(dir.file("trailing.jpg"), full + std::string(100, '\0'));
    EXPECT_EQ(read(dir.file("trailing.jpg"), false).error, "");
  }
}

TEST(ImageIO, CorruptMiddleOfAJpegIsAnError) {
  test::TempDir dir;
  const cv::Mat view = demo_view();
  std::mt19937 rng(15);
  int cases = 0;
  for (const JpegVariant& v : jpeg_variants()) {
    const std::string full = encode(view, ".jpg", v.params);
    // Random bytes over 64 bytes somewhere in the middle half, 8 times per encoding.
    for (int k = 0; k < 8; ++k, ++cases) {
      std::string bad = full;
      const std::size_t at = full.size() / 4 + rng() % (full.size() / 2);
      for (std::size_t i = at; i < at + 64; ++i) bad[i] = static_cast<char>(rng() & 0xFF);
      const std::string path = dir.file("bad.jpg");
      put(path, bad);
      const Outcome r = read(path, false);
      EXPECT_NE(r.error.find("cannot read image '" + path + "': truncated or corrupt JPEG data ("),
                std::string::npos)
          << v.name << ", bytes " << at << "+64: " << r.error;
    }
  }
  EXPECT_EQ(cases, 40);
}

TEST(ImageIO, AllowTruncatedReadsAJpegWithAWarning) {
  test::TempDir dir;
  const cv::Mat view = demo_view();
  const std::string full = encode(view, ".jpg");
  put(dir.file("cut.jpg"), full.substr(0, full.size() / 3));
  put(dir.file("full.jpg"), full);
  const Outcome cut = read(dir.file("cut.jpg"), true);
  EXPECT_EQ(cut.error, "");
  EXPECT_EQ(cut.width, view.cols);
  EXPECT_EQ(cut.warning.rfind("image '" + dir.file("cut.jpg") + "': truncated or corrupt JPEG data (libjpeg: Premature "
                              "end of JPEG file",
                              0),
            0u)
      << cut.warning;
  EXPECT_NE(cut.warning.find("decoded anyway (allow_truncated)"), std::string::npos) << cut.warning;
  // An intact file gives no warning, and a stale one is cleared.
  std::string warning = "stale";
  ImageReadOptions o;
  o.allow_truncated = true;
  EXPECT_EQ(read_image(dir.file("full.jpg"), o, &warning).width, view.cols);
  EXPECT_EQ(warning, "");
  // What precedes the cut is decoded as in the intact file (the rows after it are not the picture).
  const GrayImage img = read_image(dir.file("cut.jpg"), o), intact = read_image(dir.file("full.jpg"));
  ASSERT_EQ(img.pixels.size(), intact.pixels.size());
  const std::size_t top = static_cast<std::size_t>(img.width) * 64;
  EXPECT_TRUE(std::equal(img.pixels.begin(), img.pixels.begin() + top, intact.pixels.begin()));
}

TEST(ImageIO, TruncatedOrCorruptPngIsAnError) {
  test::TempDir dir;
  const std::string full = encode(demo_view(), ".png");
  const std::string cut = dir.file("cut.png"), crc = dir.file("crc.png"), no_iend = dir.file("no_iend.png");
  put(cut, full.substr(0, full.size() / 3));
  std::string bad = full;
  bad[full.size() / 2] = static_cast<char>(bad[full.size() / 2] ^ 0x10);  // one bit in the middle of IDAT
  put(crc, bad);
  put(no_iend, full.substr(0, full.size() - 12));
  for (const bool allow : {false, true}) {
    SCOPED_TRACE(allow ? "allow_truncated" : "default");
    // libpng refuses a cut PNG itself: allow_truncated cannot make an image of it.
    const Outcome c = read(cut, allow);
    EXPECT_NE(c.error.find("cannot read image '" + cut + "': "), std::string::npos) << c.error;
    EXPECT_NE(c.error.find("truncated PNG: chunk 'IDAT' at byte "), std::string::npos) << c.error;
    const Outcome n = read(no_iend, allow);
    EXPECT_NE(n.error.find("truncated PNG: the file ends at byte " + std::to_string(full.size() - 12) +
                           " before the IEND chunk"),
              std::string::npos)
        << n.error;
  }
  EXPECT_NE(read(crc, false).error.find("cannot read image '" + crc + "': corrupt PNG: CRC mismatch in chunk 'IDAT'"),
            std::string::npos)
      << read(crc, false).error;
}

namespace {
// An uncompressed 8-bit grey TIFF with its directory first and the strips after it (as many
// writers do; OpenCV's libtiff puts the directory last), rows_per_strip rows per strip.
std::string tiff_directory_first(int w, int h, int rows_per_strip) {
  const int strips = (h + rows_per_strip - 1) / rows_per_strip;
  std::string b("II*\0", 4);
  auto u16 = [&](unsigned v) { b += static_cast<char>(v & 0xFF), b += static_cast<char>(v >> 8); };
  auto u32 = [&](std::uint32_t v) { u16(v & 0xFFFF), u16(v >> 16); };
  u32(8);
  const int entries = 9;
  const std::uint32_t arrays = 8 + 2 + 12 * entries + 4, data = arrays + 8 * strips;
  u16(entries);
  auto entry = [&](unsigned tag, unsigned type, std::uint32_t count, std::uint32_t value) {
    u16(tag), u16(type), u32(count), u32(value);
  };
  entry(256, 3, 1, w), entry(257, 3, 1, h), entry(258, 3, 1, 8), entry(259, 3, 1, 1), entry(262, 3, 1, 1);
  entry(273, 4, strips, arrays), entry(277, 3, 1, 1), entry(278, 3, 1, rows_per_strip);
  entry(279, 4, strips, arrays + 4 * strips);
  u32(0);
  for (int i = 0; i < strips; ++i) u32(data + i * rows_per_strip * w);
  for (int i = 0; i < strips; ++i) u32(std::min(rows_per_strip, h - i * rows_per_strip) * w);
  for (int i = 0; i < w * h; ++i) b += static_cast<char>((i * 7) % 251);
  return b;
}
}  // namespace

TEST(ImageIO, TruncatedTiffIsAnError) {
  test::TempDir dir;
  const std::string full = tiff_directory_first(64, 48, 8);
  put(dir.file("full.tiff"), full);
  const GrayImage img = read_image(dir.file("full.tiff"));
  ASSERT_EQ(img.width, 64);
  ASSERT_EQ(img.height, 48);
  EXPECT_EQ(img.at(5, 3), static_cast<float>((3 * 64 + 5) * 7 % 251)) << "the hand-written TIFF decodes as written";
  const std::string cut = dir.file("cut.tiff");
  put(cut, full.substr(0, full.size() / 3));
  for (const bool allow : {false, true}) {
    const Outcome r = read(cut, allow);  // libtiff refuses it too: no image even when allowed
    EXPECT_NE(r.error.find("cannot read image '" + cut + "': "), std::string::npos) << r.error;
    EXPECT_NE(r.error.find("truncated TIFF: strip 2 of 6 (bytes "), std::string::npos) << r.error;
  }
  // OpenCV's TIFFs have their directory last: a cut one fails at the header.
  const std::string ocv = encode(demo_view(), ".tiff");
  put(dir.file("ocv.tiff"), ocv.substr(0, ocv.size() / 3));
  expect_error_naming(dir.file("ocv.tiff"), "TIFF header: truncated");
}

TEST(ImageIO, OtherFormatsCutShortAreRefusedByTheirDecoders) {
  test::TempDir dir;
  const cv::Mat view = demo_view();
  cv::Mat colour, f, fc;
  cv::cvtColor(view, colour, cv::COLOR_GRAY2BGR);
  view.convertTo(f, CV_32F);
  colour.convertTo(fc, CV_32F, 1.0 / 255.0);
  for (const auto& [ext, mat] : std::vector<std::pair<std::string, cv::Mat>>{
           {".bmp", view}, {".pgm", view}, {".ppm", colour}, {".pfm", f}, {".webp", colour}, {".hdr", fc}, {".ras", view}}) {
    const std::string full = encode(mat, ext), path = dir.file("cut" + ext);
    for (const double keep : {1.0 / 3, 0.9, 0.99}) {
      put(path, full.substr(0, static_cast<std::size_t>(keep * static_cast<double>(full.size()))));
      for (const bool allow : {false, true}) {
        const Outcome r = read(path, allow);
        EXPECT_NE(r.error.find("cannot read image '" + path + "': "), std::string::npos) << ext << " " << keep << ": " << r.error;
      }
    }
  }
}

TEST(ImageIO, EveryValidFileIsAccepted) {
  // No false alarm on the demo set, nor on what OpenCV writes in each encoding and depth.
  test::TempDir dir;
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(kDemo)) {
    if (e.path().extension() != ".png") continue;
    const Outcome r = read(e.path().string(), false);
    EXPECT_EQ(r.error, "") << e.path();
    ++files;
  }
  EXPECT_GE(files, 12);
  const cv::Mat view = demo_view(), colour = [&] {
    cv::Mat c;
    cv::cvtColor(view, c, cv::COLOR_GRAY2BGR);
    return c;
  }();
  cv::Mat v16, vf;
  view.convertTo(v16, CV_16U, 257.0);
  view.convertTo(vf, CV_32F);
  std::vector<std::pair<std::string, std::string>> encoded;
  for (const JpegVariant& v : jpeg_variants()) {
    encoded.emplace_back(std::string("grey ") + v.name + ".jpg", encode(view, ".jpg", v.params));
    encoded.emplace_back(std::string("colour ") + v.name + ".jpg", encode(colour, ".jpg", v.params));
  }
  for (int level : {0, 1, 9}) encoded.emplace_back("level" + std::to_string(level) + ".png",
                                                   encode(view, ".png", {cv::IMWRITE_PNG_COMPRESSION, level}));
  encoded.emplace_back("colour.png", encode(colour, ".png"));
  encoded.emplace_back("16.png", encode(v16, ".png"));
  encoded.emplace_back("8.tiff", encode(view, ".tiff"));
  encoded.emplace_back("colour.tiff", encode(colour, ".tiff"));
  encoded.emplace_back("16.tiff", encode(v16, ".tiff"));
  encoded.emplace_back("float.tiff", encode(vf, ".tiff"));
  encoded.emplace_back("raw.tiff", encode(view, ".tiff", {cv::IMWRITE_TIFF_COMPRESSION, 1}));
  for (const auto& [name, bytes] : encoded) {
    const std::string path = dir.file(name);
    put(path, bytes);
    const Outcome r = read(path, false);
    EXPECT_EQ(r.error, "") << name;
    EXPECT_EQ(r.width, view.cols) << name;
  }
}

namespace {
// A JPEG written by libjpeg itself, with what OpenCV's writer does not offer: the luma
// sampling factors h x v (chroma 1x1), a restart marker every `restart_rows` MCU rows, and
// optionally one scan per component (sequential, non-interleaved).
std::string libjpeg_encode(const cv::Mat& rgb, int h, int v, int restart_rows, bool scan_per_component) {
  jpeg_compress_struct c;
  jpeg_error_mgr err;
  c.err = jpeg_std_error(&err);
  jpeg_create_compress(&c);
  unsigned char* out = nullptr;
  unsigned long size = 0;
  jpeg_mem_dest(&c, &out, &size);
  c.image_width = static_cast<JDIMENSION>(rgb.cols);
  c.image_height = static_cast<JDIMENSION>(rgb.rows);
  c.input_components = rgb.channels();
  c.in_color_space = rgb.channels() == 3 ? JCS_RGB : JCS_GRAYSCALE;
  jpeg_set_defaults(&c);
  jpeg_set_quality(&c, 90, TRUE);
  c.comp_info[0].h_samp_factor = h;
  c.comp_info[0].v_samp_factor = v;
  c.restart_in_rows = restart_rows;
  jpeg_scan_info scans[3];
  if (scan_per_component) {
    for (int i = 0; i < c.num_components; ++i) scans[i] = jpeg_scan_info{1, {i, 0, 0, 0}, 0, 63, 0, 0};
    c.scan_info = scans;
    c.num_scans = c.num_components;
  }
  jpeg_start_compress(&c, TRUE);
  while (c.next_scanline < c.image_height) {
    JSAMPROW row = const_cast<JSAMPROW>(rgb.ptr<unsigned char>(static_cast<int>(c.next_scanline)));
    jpeg_write_scanlines(&c, &row, 1);
  }
  jpeg_finish_compress(&c);
  std::string bytes(reinterpret_cast<const char*>(out), size);
  std::free(out);
  jpeg_destroy_compress(&c);
  return bytes;
}
}  // namespace

TEST(ImageIO, JpegSamplingRestartsAndScanLayoutsAreAcceptedAndTheirCutsRefused) {
  test::TempDir dir;
  const cv::Mat view = demo_view();
  int checked = 0;
  for (const cv::Size size : {cv::Size(37, 23), cv::Size(201, 133), cv::Size(960, 720)}) {
    const cv::Mat grey = view(cv::Rect(0, 0, size.width, size.height)).clone();
    cv::Mat rgb;
    cv::merge(std::vector<cv::Mat>{grey, 255 - grey, grey / 2 + 60}, rgb);
    for (const cv::Mat* m : std::vector<const cv::Mat*>{&grey, &rgb})
      for (const auto& [h, v] : std::vector<std::pair<int, int>>{{1, 1}, {2, 1}, {1, 2}, {2, 2}, {4, 1}})
        for (const int restart : {0, 1})
          for (const bool per_component : {false, true}) {
            if (m == &grey && (h != 1 || v != 1)) continue;
            const std::string name = std::to_string(size.width) + (m == &grey ? " grey" : " colour") + " " +
                                     std::to_string(h) + "x" + std::to_string(v) + " restart " +
                                     std::to_string(restart) + (per_component ? " scan per component" : "");
            const std::string full = libjpeg_encode(*m, h, v, restart, per_component), path = dir.file("s.jpg");
            put(path, full);
            const Outcome r = read(path, false);
            EXPECT_EQ(r.error, "") << name;
            EXPECT_EQ(r.width, size.width) << name;
            const JpegScanCheck intact = jpeg_scan_damage(full);
            EXPECT_TRUE(intact.checked) << name << ": the block-by-block check ran";
            EXPECT_EQ(intact.damage, "") << name;
            put(path, full.substr(0, full.size() * 2 / 3));
            EXPECT_NE(read(path, false).error.find("truncated or corrupt JPEG data ("), std::string::npos) << name;
            // Three stray bytes where a scan or restart interval ends (before its marker):
            // the block-by-block check sees them (libjpeg only when its bit buffer is full).
            std::size_t marker = full.find("\xFF\xDA");  // the first scan's header, then its data
            marker += 2 + (static_cast<unsigned char>(full[marker + 2]) << 8 | static_cast<unsigned char>(full[marker + 3]));
            while (!(full[marker] == '\xFF' && full[marker + 1] != '\0')) ++marker;  // RST0, DHT, SOS or EOI
            std::string stray = full;
            stray.insert(marker, "\x12\x34\x56");
            const JpegScanCheck bad = jpeg_scan_damage(stray);
            EXPECT_TRUE(bad.checked) << name;
            EXPECT_NE(bad.damage.find("3 bytes left over"), std::string::npos) << name << ": " << bad.damage;
            put(path, stray);
            EXPECT_NE(read(path, false).error.find("truncated or corrupt JPEG data ("), std::string::npos) << name;
            ++checked;
          }
  }
  EXPECT_EQ(checked, 3 * (4 + 20));
}

// What read_image made of a JPEG before it decoded them itself: cv::imdecode's pixels
// (IMREAD_UNCHANGED), to grey by cv::cvtColor, as floats.
cv::Mat opencv_grey_of(const std::string& bytes) {
  const cv::Mat decoded = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data())),
                                       cv::IMREAD_UNCHANGED | cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  cv::Mat grey, f;
  if (decoded.channels() == 3) cv::cvtColor(decoded, grey, cv::COLOR_BGR2GRAY);
  else grey = decoded;
  grey.convertTo(f, CV_32F);
  return f;
}

// The number of pixels of ours that differ from ref (or -1 when the sizes differ).
long pixels_differing(const GrayImage& ours, const cv::Mat& ref) {
  if (ref.empty() || ref.cols != ours.width || ref.rows != ours.height) return -1;
  long off = 0;
  for (int y = 0; y < ours.height; ++y)
    for (int x = 0; x < ours.width; ++x) off += ours.at(x, y) != ref.at<float>(y, x);
  return off;
}

TEST(ImageIO, JpegsDecodedHereMatchOpenCvToTheBit) {
  // read_image decodes a JPEG once with libjpeg (io/jpeg_check.cpp, the damage checks in the
  // same pass); its pixels must be cv::imdecode's: grey and colour, libjpeg's samplings and
  // restart markers, one scan per component, OpenCV's five encodings, odd sizes.
  const cv::Mat view = demo_view();
  int cases = 0;
  for (const cv::Size size : {cv::Size(37, 23), cv::Size(201, 133)}) {
    const cv::Mat grey = view(cv::Rect(0, 0, size.width, size.height)).clone();
    cv::Mat rgb;
    cv::merge(std::vector<cv::Mat>{grey, 255 - grey, grey / 2 + 60}, rgb);
    for (const cv::Mat* m : std::vector<const cv::Mat*>{&grey, &rgb}) {
      for (const auto& [h, v] : std::vector<std::pair<int, int>>{{1, 1}, {2, 1}, {1, 2}, {2, 2}, {4, 1}}) {
        if (m == &grey && (h != 1 || v != 1)) continue;
        for (const bool per_component : {false, true}) {
          const std::string jpg = libjpeg_encode(*m, h, v, per_component ? 0 : 1, per_component);
          EXPECT_EQ(pixels_differing(decode_image(jpg, "s.jpg"), opencv_grey_of(jpg)), 0)
              << size.width << (m == &grey ? " grey " : " colour ") << h << "x" << v << (per_component ? " per component" : "");
          ++cases;
        }
      }
      for (const JpegVariant& variant : jpeg_variants()) {
        const std::string jpg = encode(*m, ".jpg", variant.params);
        EXPECT_EQ(pixels_differing(decode_image(jpg, "s.jpg"), opencv_grey_of(jpg)), 0)
            << size.width << (m == &grey ? " grey " : " colour ") << variant.name;
        ++cases;
      }
    }
  }
  EXPECT_EQ(cases, 2 * (2 + 10 + 10));
}

TEST(ImageIO, JpegWhoseDecodeFailsPartWayIsAClearErrorOrOpenCvs) {
  // A fuzzer's input (tests/fuzz/regressions/image/): libjpeg starts the decode, then meets
  // a fatal error. The decode here keeps no pixels then; the damage is an error naming the
  // file, and with allow_truncated the file goes to OpenCV as any other it cannot decode.
  const std::string path =
      std::string(CIRCLECAL_SOURCE_DIR) + "/tests/fuzz/regressions/image/jpeg_fatal_error_after_start.jpg";
  const std::string bytes = slurp(path);
  EXPECT_TRUE(jpeg_decode(bytes).pixels.empty());
  EXPECT_NE(jpeg_decode(bytes).damage.find("truncated or corrupt JPEG data (libjpeg: "), std::string::npos);
  EXPECT_NE(read(path, false).error.find("cannot read image '" + path + "': truncated or corrupt JPEG data"),
            std::string::npos);
  const Outcome allowed = read(path, true);
  EXPECT_NE(allowed.warning.find("decoded anyway (allow_truncated)"), std::string::npos) << allowed.error;
}

TEST(ImageIO, CodecSymbolsAreOpenCvsOwnFunctions) {
  // io/codecs.cpp opens libopencv_imgcodecs on first use and finds cv::imdecode and
  // cv::imencode by their mangled names; this test binary links the library, so the names
  // must resolve to the very functions the compiler calls.
  using Decode = cv::Mat (*)(cv::InputArray, int);
  using Encode = bool (*)(const cv::String&, cv::InputArray, std::vector<uchar>&, const std::vector<int>&);
  void* decode = dlsym(RTLD_DEFAULT, circlecal::io_detail::kImdecodeSymbol);
  void* encode = dlsym(RTLD_DEFAULT, circlecal::io_detail::kImencodeSymbol);
  ASSERT_NE(decode, nullptr);
  ASSERT_NE(encode, nullptr);
  EXPECT_EQ(reinterpret_cast<Decode>(decode), static_cast<Decode>(&cv::imdecode));
  EXPECT_EQ(reinterpret_cast<Encode>(encode), static_cast<Encode>(&cv::imencode));
}

TEST(ImageIO, EveryRealPhotographIsAccepted) {
  CIRCLECAL_SKIP_WITHOUT_REAL_DATA();
  int files = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(*test::real_data_dir())) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (ext != ".jpg" && ext != ".jpeg" && ext != ".png" && ext != ".tif" && ext != ".tiff") continue;
    EXPECT_EQ(read(e.path().string(), false).error, "") << e.path();
    if (ext == ".jpg") {
      const std::string bytes = slurp(e.path().string());
      EXPECT_TRUE(jpeg_scan_damage(bytes).checked) << e.path() << " is baseline";
      // Decoded here (jpeg_decode): OpenCV's pixels to the bit.
      EXPECT_EQ(pixels_differing(decode_image(bytes, e.path().string()), opencv_grey_of(bytes)), 0) << e.path();
    }
    ++files;
  }
  EXPECT_GE(files, 27);  // ../shared today: 6 regular, 7 hexagonal, 13 chessboards, 1 Kalibr
}

namespace {
// A PNG written here, independently of the decoders: rows filtered with the given filter
// types (PNG's Sub, Up, Average, Paeth applied forwards), the zlib stream made of stored
// (uncompressed) deflate blocks with its Adler-32, split over several IDAT chunks, and
// ancillary chunks before the data. Every chunk's CRC by a bitwise CRC-32.
std::uint32_t crc32_bitwise(const std::string& s) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (unsigned char ch : s) {
    c ^= ch;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
  }
  return c ^ 0xFFFFFFFFu;
}
std::string be32_bytes(std::uint32_t v) {
  return {static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8), static_cast<char>(v)};
}
std::string png_chunk(const std::string& type, const std::string& data) {
  const std::string body = type + data;
  return be32_bytes(static_cast<std::uint32_t>(data.size())) + body + be32_bytes(crc32_bitwise(body));
}
std::string handmade_png(int w, int h, int depth, int colour, const std::vector<std::uint8_t>& samples,
                         const std::vector<int>& filters, std::size_t idat_split) {
  const int channels = colour == 2 ? 3 : 1;
  const std::size_t bpp = static_cast<std::size_t>(channels * depth / 8);
  const std::size_t row_bytes = static_cast<std::size_t>(w) * bpp;
  std::string raw;
  std::vector<std::uint8_t> prior(row_bytes, 0);
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* x = samples.data() + static_cast<std::size_t>(y) * row_bytes;
    const int f = filters[static_cast<std::size_t>(y) % filters.size()];
    raw.push_back(static_cast<char>(f));
    for (std::size_t i = 0; i < row_bytes; ++i) {
      const int a = i >= bpp ? x[i - bpp] : 0, b = prior[i], c = i >= bpp ? prior[i - bpp] : 0;
      int pred = 0;
      if (f == 1) pred = a;
      if (f == 2) pred = b;
      if (f == 3) pred = (a + b) / 2;
      if (f == 4) {
        const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
        pred = pa <= pb && pa <= pc ? a : (pb <= pc ? b : c);
      }
      raw.push_back(static_cast<char>((x[i] - pred) & 0xFF));
    }
    prior.assign(x, x + row_bytes);
  }
  std::string z = "\x78\x01";
  for (std::size_t at = 0; at < raw.size() || at == 0;) {
    const std::size_t n = std::min<std::size_t>(raw.size() - at, 65535);
    const bool last = at + n == raw.size();
    z.push_back(static_cast<char>(last ? 1 : 0));
    z.push_back(static_cast<char>(n & 0xFF));
    z.push_back(static_cast<char>(n >> 8));
    z.push_back(static_cast<char>(~n & 0xFF));
    z.push_back(static_cast<char>((~n >> 8) & 0xFF));
    z.append(raw, at, n);
    at += n;
    if (last) break;
  }
  std::uint32_t s1 = 1, s2 = 0;
  for (unsigned char ch : raw) {
    s1 = (s1 + ch) % 65521;
    s2 = (s2 + s1) % 65521;
  }
  z += be32_bytes(s2 << 16 | s1);
  std::string ihdr = be32_bytes(static_cast<std::uint32_t>(w)) + be32_bytes(static_cast<std::uint32_t>(h));
  ihdr += std::string{static_cast<char>(depth), static_cast<char>(colour), 0, 0, 0};
  std::string png = "\x89PNG\r\n\x1a\n" + png_chunk("IHDR", ihdr) + png_chunk("gAMA", be32_bytes(45455)) +
                    png_chunk("tEXt", std::string("Comment\0handmade", 16));
  for (std::size_t at = 0; at < z.size(); at += idat_split) png += png_chunk("IDAT", z.substr(at, idat_split));
  return png + png_chunk("IEND", "");
}
}  // namespace

TEST(ImageIO, GreyPngsDecodedHereMatchOpenCvAndTheWrittenSamples) {
  // read_image decodes intact greyscale 8- and 16-bit PNGs itself (io/png_decode.cpp, with
  // libdeflate); the pixels must be the written samples and cv::imdecode's (libpng's), on
  // every filter type, widths of 1 to 1 + a pixel's run, several IDAT chunks, and on
  // OpenCV's own PNGs (compressed, filters of libpng's choice). A colour PNG is still
  // OpenCV's to decode, and gives the grey of cv::cvtColor.
  std::mt19937 rng(5);
  int cases = 0;
  for (int depth : {8, 16}) {
    for (int w : {1, 2, 3, 17, 64, 301}) {
      const int h = 1 + static_cast<int>(rng() % 40);
      const std::size_t bytes = static_cast<std::size_t>(w) * h * (depth / 8);
      std::vector<std::uint8_t> samples(bytes);
      for (std::size_t i = 0; i < bytes; ++i) samples[i] = static_cast<std::uint8_t>(i % 7 == 0 ? rng() : (i * 31) % 251);
      const std::vector<int> filters = {0, 1, 2, 3, 4, 4, 3, 1, 2};
      const std::string png = handmade_png(w, h, depth, 0, samples, filters, 1 + rng() % 500);
      const GrayImage ours = decode_image(png, "handmade.png");
      const cv::Mat ref = cv::imdecode(cv::Mat(1, static_cast<int>(png.size()), CV_8UC1, const_cast<char*>(png.data())),
                                       cv::IMREAD_UNCHANGED | cv::IMREAD_ANYDEPTH);
      ASSERT_FALSE(ref.empty()) << "libpng refused the handmade PNG, " << w << "x" << h << " depth " << depth;
      ASSERT_EQ(ours.width, w);
      ASSERT_EQ(ours.height, h);
      cv::Mat ref_f;  // what read_image makes of OpenCV's decoded samples
      ref.convertTo(ref_f, CV_32F, depth == 8 ? 1.0 : 1.0 / 257.0);
      int off_written = 0, off_opencv = 0;
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          const std::size_t i = (static_cast<std::size_t>(y) * w + x) * (depth / 8);
          const double written = depth == 8 ? samples[i] : (samples[i] * 256.0 + samples[i + 1]) / 257.0;
          off_written += std::abs(ours.at(x, y) - written) > 1e-4;
          off_opencv += ours.at(x, y) != ref_f.at<float>(y, x);
        }
      }
      EXPECT_EQ(off_written, 0) << w << "x" << h << " depth " << depth;
      EXPECT_EQ(off_opencv, 0) << w << "x" << h << " depth " << depth;
      ++cases;
    }
  }
  EXPECT_EQ(cases, 12);
  // OpenCV's own PNG (zlib-compressed), 8 and 16 bits: ours equals cv::imdecode's after the
  // same conversion to float.
  for (int type : {CV_8UC1, CV_16UC1}) {
    cv::Mat m(37, 53, type);
    cv::randu(m, 0, type == CV_8UC1 ? 256 : 65536);
    std::vector<uchar> enc;
    ASSERT_TRUE(cv::imencode(".png", m, enc));
    const std::string png(enc.begin(), enc.end());
    const GrayImage ours = decode_image(png, "opencv.png");
    cv::Mat f;
    m.convertTo(f, CV_32F, type == CV_8UC1 ? 1.0 : 1.0 / 257.0);
    EXPECT_EQ(pixels_differing(ours, f), 0) << "type " << type;
  }
  // Colour (OpenCV's decoder): the grey of cvtColor, as before.
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(5 * 4 * 3));
  for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<std::uint8_t>(i * 13);
  const GrayImage grey = decode_image(handmade_png(5, 4, 8, 2, rgb, {0, 4}, 1000), "rgb.png");
  cv::Mat bgr(4, 5, CV_8UC3);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 5; ++x)
      for (int c = 0; c < 3; ++c) bgr.at<cv::Vec3b>(y, x)[2 - c] = rgb[(static_cast<std::size_t>(y) * 5 + x) * 3 + c];
  cv::Mat want, want_f;
  cv::cvtColor(bgr, want, cv::COLOR_BGR2GRAY);
  want.convertTo(want_f, CV_32F);
  EXPECT_EQ(pixels_differing(grey, want_f), 0);
}

TEST(ImageIO, GreyPngWithBadDataIsStillAClearError) {
  // A greyscale PNG whose chunks are intact but whose data is not (a filter type of 5; data
  // that inflates to fewer bytes than its rows) is refused with the file's name, as before
  // the decoder here (it leaves such files to OpenCV, whose libpng refuses them).
  std::vector<std::uint8_t> samples(static_cast<std::size_t>(8 * 6), 100);
  std::string bad_filter = handmade_png(8, 6, 8, 0, samples, {0, 1, 5}, 4096);
  EXPECT_THROW(decode_image(bad_filter, "bad_filter.png"), Error);
  try {
    decode_image(bad_filter, "bad_filter.png");
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad_filter.png"), std::string::npos) << e.what();
  }
  // Rows for a 8x6 image in the data, but the header says 8x7.
  std::string short_data = handmade_png(8, 6, 8, 0, samples, {2}, 4096);
  std::string ihdr = short_data.substr(12, 17);
  ihdr[11] = 7;  // height's last byte (IHDR data starts at offset 4 of type+data)
  short_data.replace(8, 25, png_chunk("IHDR", ihdr.substr(4)));
  EXPECT_THROW(decode_image(short_data, "short.png"), Error);
}
