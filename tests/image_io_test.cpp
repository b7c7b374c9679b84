// Image files: depths, colour, and clear errors naming the file.
#include <circlecal/error.hpp>
#include <circlecal/image_io.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <fstream>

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
