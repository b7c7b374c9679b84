// The public headers together: circlecal/circlecal.hpp includes every one of them in one
// translation unit (two of them once declared different enums of one name, TargetFormat,
// which a program including both could not compile), and names every header there is.
#include <circlecal/circlecal.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>

namespace {

TEST(PublicHeaders, TheUmbrellaHeaderIncludesEveryHeader) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(CIRCLECAL_SOURCE_DIR) / "lib" / "include" / "circlecal";
  std::set<std::string> headers;
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (e.path().extension() == ".hpp" && name != "circlecal.hpp") headers.insert(name);
  }
  ASSERT_GT(headers.size(), 20u) << dir;
  std::ifstream in(dir / "circlecal.hpp");
  ASSERT_TRUE(in) << "cannot read " << (dir / "circlecal.hpp");
  std::set<std::string> included;
  std::string line;
  const std::string prefix = "#include <circlecal/";
  while (std::getline(in, line)) {
    if (line.rfind(prefix, 0) != 0 || line.back() != '>') continue;
    included.insert(line.substr(prefix.size(), line.size() - prefix.size() - 1));
  }
  EXPECT_EQ(included, headers);
}

TEST(PublicHeaders, PrintFormatAndTargetFileFormatAreDistinct) {
  using circlecal::PrintFormat;
  EXPECT_EQ(circlecal::print_format_from_path("board.PDF"), PrintFormat::pdf);
  EXPECT_EQ(circlecal::print_format_from_path("dir.x/board.svg"), PrintFormat::svg);
  EXPECT_FALSE(circlecal::print_format_from_path("board.png").has_value());
  EXPECT_FALSE(circlecal::print_format_from_path("pdf").has_value());
  const circlecal::TargetFile file;  // a BoofCV or Kalibr target description
  EXPECT_EQ(file.format, circlecal::TargetFormat::boofcv);
}

}  // namespace
