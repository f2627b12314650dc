#include "atomic_output.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <fstream>
#include <random>

namespace facesculpt {
namespace stdfs = std::filesystem;

namespace {

// A writer killed between creating its temporary and the rename leaves `NAME.tmp-PID` behind,
// one per killed process (the pid differs each time), which nothing else removes: they pile up
// beside the file (docs/reliability.md#saves-that-survive-a-kill). Each write removes those of
// its destination whose process is gone (kill(pid, 0) fails with ESRCH). One of a live process
// is left: it may be writing (a pid reused since is left too, until that process is gone). A
// writer in another pid namespace sharing the directory could look gone and lose its temporary
// mid-write: its rename then fails with an error, and the file stays whole.
void remove_stale_temporaries(const stdfs::path& path) {
  const std::string prefix = path.filename().string() + ".tmp-";
  const stdfs::path dir = path.parent_path().empty() ? stdfs::path(".") : path.parent_path();
  std::error_code ec;
  for (stdfs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string digits = name.substr(prefix.size());
    if (digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(digits));
    if (pid <= 0 || pid == ::getpid()) continue;  // ours is truncated and reused
    if (::kill(pid, 0) == 0 || errno != ESRCH) continue;
    std::error_code rm;
    stdfs::remove(it->path(), rm);
  }
}

}  // namespace

Status write_file_atomic(const stdfs::path& path, const std::string& contents) {
  remove_stale_temporaries(path);
  stdfs::path tmp = path;
  tmp += ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return fail("cannot write " + path.string() + ": cannot create file");
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.flush();
    if (!out) {
      std::error_code ec;
      stdfs::remove(tmp, ec);
      return fail("cannot write " + path.string() + ": write failed (disk full?)");
    }
  }
  std::error_code ec;
  stdfs::rename(tmp, path, ec);
  if (ec) {
    stdfs::remove(tmp, ec);
    return fail("cannot write " + path.string() + ": " + ec.message());
  }
  return Ok{};
}

Status check_output_directory(const stdfs::path& dir, bool replace) {
  std::error_code ec;
  stdfs::path target = stdfs::absolute(dir, ec);
  if (ec || dir.empty()) return fail("bad output path '" + dir.string() + "'");
  if (stdfs::exists(target, ec) && !replace) {
    if (!stdfs::is_directory(target) || !stdfs::is_empty(target, ec))
      return fail("output " + dir.string() + " already exists and is not empty (use --force to replace it)");
  }
  stdfs::path parent = target.parent_path();
  if (!stdfs::is_directory(parent, ec))
    return fail("cannot write " + dir.string() + ": parent directory " + parent.string() + " does not exist");
  if (::access(parent.c_str(), W_OK) != 0)
    return fail("cannot write " + dir.string() + ": parent directory " + parent.string() + " is not writable");
  return Ok{};
}

Result<StagedDirectory> StagedDirectory::create(const stdfs::path& final_dir, bool replace) {
  if (auto st = check_output_directory(final_dir, replace); !st) return fail(st.error());
  std::error_code ec;
  stdfs::path target = stdfs::absolute(final_dir, ec);
  stdfs::path parent = target.parent_path();
  std::random_device rd;
  stdfs::path staging =
      parent / ("." + target.filename().string() + ".staging-" + std::to_string(rd() % 1000000));
  if (!stdfs::create_directory(staging, ec) || ec)
    return fail("cannot write " + final_dir.string() + ": cannot create a directory in " +
                parent.string() + (ec ? " (" + ec.message() + ")" : ""));
  return StagedDirectory(target, staging, replace);
}

StagedDirectory::StagedDirectory(StagedDirectory&& o) noexcept
    : final_(std::move(o.final_)),
      staging_(std::move(o.staging_)),
      replace_(o.replace_),
      committed_(o.committed_) {
  o.committed_ = true;  // the moved-from object owns nothing
}

StagedDirectory::~StagedDirectory() {
  if (committed_) return;
  std::error_code ec;
  stdfs::remove_all(staging_, ec);
}

Status StagedDirectory::commit() {
  std::error_code ec;
  stdfs::path old;
  if (stdfs::exists(final_, ec)) {
    // Keep the previous output until the new one is in place.
    old = final_;
    old += ".old-" + staging_.extension().string() + std::to_string(::getpid());
    stdfs::rename(final_, old, ec);
    if (ec) return fail("cannot replace " + final_.string() + ": " + ec.message());
  }
  stdfs::rename(staging_, final_, ec);
  if (ec) {
    if (!old.empty()) stdfs::rename(old, final_, ec);
    return fail("cannot create " + final_.string() + ": " + ec.message());
  }
  committed_ = true;
  if (!old.empty()) stdfs::remove_all(old, ec);
  return Ok{};
}

}  // namespace facesculpt
