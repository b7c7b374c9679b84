// Image files: depths, colour, and clear errors naming the file.
#include <circlecal/error.hpp>
#include <circlecal/image_io.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <limits>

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
  expect_error_naming(dir.file("cut.png"), "not a decodable image (corrupt, truncated or unsupported PNG variant)");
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
