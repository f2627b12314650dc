#include "atomic_output.h"

#include <gtest/gtest.h>

#include <fstream>

#include "test_data.h"

namespace facesculpt {
namespace {

TEST(AtomicOutputTest, StagedDirectoryAppearsOnlyOnCommit) {
  auto root = testing::fresh_temp_dir("stage");
  auto out = root / "corpus";
  {
    auto staged = StagedDirectory::create(out, false);
    ASSERT_TRUE(staged.ok()) << staged.error();
    std::ofstream(staged->path() / "a.txt") << "x";
    EXPECT_FALSE(std::filesystem::exists(out));
  }  // destroyed without commit: nothing is left behind
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(root), {}), 0);
  {
    auto staged = StagedDirectory::create(out, false);
    ASSERT_TRUE(staged.ok());
    std::ofstream(staged->path() / "a.txt") << "x";
    ASSERT_TRUE(staged->commit().ok());
  }
  EXPECT_TRUE(std::filesystem::exists(out / "a.txt"));
  // An existing, non-empty output is refused unless replacing was asked for; its content stays.
  auto again = StagedDirectory::create(out, false);
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.error().find("--force"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(out / "a.txt"));
  {
    auto replace = StagedDirectory::create(out, true);
    ASSERT_TRUE(replace.ok());
    std::ofstream(replace->path() / "b.txt") << "y";
    ASSERT_TRUE(replace->commit().ok());
  }
  EXPECT_FALSE(std::filesystem::exists(out / "a.txt"));
  EXPECT_TRUE(std::filesystem::exists(out / "b.txt"));
  std::filesystem::remove_all(root);
}

TEST(AtomicOutputTest, WriteFileAtomicReplacesWholeFiles) {
  auto root = testing::fresh_temp_dir("atomic");
  ASSERT_TRUE(write_file_atomic(root / "f", "one").ok());
  ASSERT_TRUE(write_file_atomic(root / "f", "two").ok());
  std::ifstream in(root / "f");
  std::string s((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(s, "two");
  EXPECT_FALSE(write_file_atomic(root / "missing-dir" / "f", "x").ok());
  std::filesystem::remove_all(root);
}

}  // namespace
}  // namespace facesculpt
