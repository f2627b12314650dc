#include "target_io.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <fstream>

#include "test_data.h"

namespace facesculpt {
namespace {

class TargetIoTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::fresh_temp_dir("target"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(TargetIoTest, ReadsPlainAndGzippedTheSame) {
  const std::string text = "# comment\n3 .5 -.25 0\n7 0 0 1.5\n";
  std::ofstream(dir_ / "a.target") << text;
  gzFile g = gzopen((dir_ / "a.target.gz").c_str(), "wb");
  gzwrite(g, text.data(), static_cast<unsigned>(text.size()));
  gzclose(g);
  auto plain = read_target(dir_ / "a.target", 10);
  auto gz = read_target(dir_ / "a.target.gz", 10);
  ASSERT_TRUE(plain.ok()) << plain.error();
  ASSERT_TRUE(gz.ok()) << gz.error();
  ASSERT_EQ(plain->size(), 2u);
  EXPECT_EQ((*plain)[0].vertex, 3);
  EXPECT_DOUBLE_EQ((*plain)[0].delta.y(), -0.25);
  ASSERT_EQ(gz->size(), 2u);
  EXPECT_EQ((*gz)[1].vertex, 7);
  EXPECT_DOUBLE_EQ((*gz)[1].delta.z(), 1.5);
}

TEST_F(TargetIoTest, MalformedAndOutOfRangeLinesNameTheLine) {
  std::ofstream(dir_ / "bad.target") << "1 0 0 0\n2 0 x 0\n";
  auto bad = read_target(dir_ / "bad.target", 10);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("bad.target:2"), std::string::npos) << bad.error();
  std::ofstream(dir_ / "range.target") << "12 0 0 0\n";
  auto range = read_target(dir_ / "range.target", 10);
  ASSERT_FALSE(range.ok());
  EXPECT_NE(range.error().find("out of range"), std::string::npos) << range.error();
}

TEST_F(TargetIoTest, TruncatedGzipIsAnError) {
  std::string text;
  for (int i = 0; i < 5000; ++i) text += std::to_string(i) + " 0.001 0.002 0.003\n";
  gzFile g = gzopen((dir_ / "t.target.gz").c_str(), "wb");
  gzwrite(g, text.data(), static_cast<unsigned>(text.size()));
  gzclose(g);
  auto size = std::filesystem::file_size(dir_ / "t.target.gz");
  std::filesystem::resize_file(dir_ / "t.target.gz", size / 2);
  auto r = read_target(dir_ / "t.target.gz", 100000);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("t.target.gz"), std::string::npos) << r.error();
}

}  // namespace
}  // namespace facesculpt
