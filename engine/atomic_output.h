// No half-written outputs: files are written beside their destination under a temporary name
// and renamed into place; whole output directories are staged and swapped in at the end.
#pragma once

#include <filesystem>
#include <string>

#include "result.h"

namespace facesculpt {

// Writes `contents` to `path` through `path.tmp-<pid>` + rename(2); first removes the
// temporaries of writers of `path` that died mid-write (their process is gone).
Status write_file_atomic(const std::filesystem::path& path, const std::string& contents);

// Checks that `dir` could be created (or replaced, when `replace`) before long work starts.
Status check_output_directory(const std::filesystem::path& dir, bool replace);

// A directory that is built under a hidden sibling name and only becomes `final_dir` on
// commit(). If the object dies without commit() the staging directory is removed, so a failed
// run leaves nothing behind. An existing `final_dir` is replaced only when `replace` is true,
// and then only after the new one is complete.
class StagedDirectory {
 public:
  static Result<StagedDirectory> create(const std::filesystem::path& final_dir, bool replace);
  StagedDirectory(StagedDirectory&& other) noexcept;
  StagedDirectory& operator=(StagedDirectory&&) = delete;
  ~StagedDirectory();

  const std::filesystem::path& path() const { return staging_; }
  Status commit();

 private:
  StagedDirectory(std::filesystem::path final_dir, std::filesystem::path staging, bool replace)
      : final_(std::move(final_dir)), staging_(std::move(staging)), replace_(replace) {}
  std::filesystem::path final_;
  std::filesystem::path staging_;
  bool replace_ = false;
  bool committed_ = false;
};

}  // namespace facesculpt
