#include "atomic_output.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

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

// What a killed writer leaves (a staging directory, a temporary file, named with its pid) is
// removed by the next writer of the same destination; a live process's is left alone.
TEST(AtomicOutputTest, LeftoversOfDeadWritersAreRemoved) {
  const std::filesystem::path root = testing::fresh_temp_dir("atomic-stale");
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  ASSERT_EQ(::waitpid(child, nullptr, 0), child);  // a pid whose process is gone
  const std::string dead = std::to_string(child), live = std::to_string(::getppid());
  const auto stale_dir = root / (".corpus.staging-" + dead + "-17"),
             live_dir = root / (".corpus.staging-" + live + "-18");
  std::filesystem::create_directories(stale_dir / "subjects");
  std::filesystem::create_directories(live_dir);
  std::ofstream(stale_dir / "subjects" / "a.obj") << "v 0 0 0\n";
  const auto stale_tmp = root / ("face.glb.tmp-" + dead);
  std::ofstream(stale_tmp) << "half";
  auto staged = StagedDirectory::create(root / "corpus", false);
  ASSERT_TRUE(staged.ok()) << staged.error();
  EXPECT_FALSE(std::filesystem::exists(stale_dir));
  EXPECT_TRUE(std::filesystem::exists(live_dir));
  ASSERT_TRUE(write_file_atomic(root / "face.glb", "whole").ok());
  EXPECT_FALSE(std::filesystem::exists(stale_tmp));
  std::filesystem::remove_all(root);
}

}  // namespace
}  // namespace facesculpt
