#include "atomic_output.h"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <random>

namespace facesculpt {
namespace stdfs = std::filesystem;

namespace {

// A writer killed between creating its temporary and the rename leaves `NAME.tmp-PID` behind
// (a killed `facesculpt corpus`, its staging directory `.NAME.staging-PID-N`), one per killed
// process, which nothing else removes: they pile up beside the file
// (docs/reliability.md#saves-that-survive-a-kill). Each write removes those of its destination
// whose process is gone (kill(pid, 0) fails with ESRCH). One of a live process is left: it may
// be writing (a pid reused since is left too, until that process is gone). A writer in another
// pid namespace sharing the directory could look gone and lose its temporary mid-write: its
// rename then fails with an error, and the file stays whole.
void remove_stale(const stdfs::path& dir_in, const std::string& prefix) {
  const stdfs::path dir = dir_in.empty() ? stdfs::path(".") : dir_in;
  std::error_code ec;
  for (stdfs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string rest = name.substr(prefix.size());
    const std::string digits = rest.substr(0, rest.find('-'));
    if (digits.empty() || digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(digits));
    if (pid <= 0 || pid == ::getpid()) continue;  // ours is truncated and reused
    if (::kill(pid, 0) == 0 || errno != ESRCH) continue;
    std::error_code rm;
    stdfs::remove_all(it->path(), rm);
  }
}

}  // namespace

// The contents reach the disk before the rename makes them the file (fsync of the temporary),
// and the rename reaches it too (fsync of the directory), so that a power cut, not only a
// killed process, leaves the old file or the new one whole.
Status write_file_atomic(const stdfs::path& path, const std::string& contents) {
  remove_stale(path.parent_path(), path.filename().string() + ".tmp-");
  stdfs::path tmp = path;
  tmp += ".tmp-" + std::to_string(::getpid());
  auto failed = [&](const std::string& why) {
    std::error_code ec;
    stdfs::remove(tmp, ec);
    return fail("cannot write " + path.string() + ": " + why);
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) return fail("cannot write " + path.string() + ": cannot create file (" + std::strerror(errno) + ")");
  for (size_t done = 0; done < contents.size();) {
    const ssize_t n = ::write(fd, contents.data() + done, contents.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string why = std::string("write failed (") + std::strerror(errno) + ")";
      ::close(fd);
      return failed(why);
    }
    done += size_t(n);
  }
  if (::fsync(fd) != 0) {
    const std::string why = std::string("fsync failed (") + std::strerror(errno) + ")";
    ::close(fd);
    return failed(why);
  }
  if (::close(fd) != 0) return failed(std::string("close failed (") + std::strerror(errno) + ")");
  std::error_code ec;
  stdfs::rename(tmp, path, ec);
  if (ec) return failed(ec.message());
  const stdfs::path dir = path.parent_path().empty() ? stdfs::path(".") : path.parent_path();
  if (const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC); dfd >= 0) {
    ::fsync(dfd);  // best effort: some file systems refuse a directory fsync; the file is whole either way
    ::close(dfd);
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
  const std::string prefix = "." + target.filename().string() + ".staging-";
  remove_stale(parent, prefix);
  std::random_device rd;
  stdfs::path staging = parent / (prefix + std::to_string(::getpid()) + "-" + std::to_string(rd() % 1000000));
  if (!stdfs::create_directory(staging, ec) || ec)
    return fail("cannot write " + final_dir.string() + ": cannot create a directory in " + parent.string() +
                (ec ? " (" + ec.message() + ")" : ""));
  return StagedDirectory(target, staging, replace);
}

StagedDirectory::StagedDirectory(StagedDirectory&& o) noexcept
    : final_(std::move(o.final_)), staging_(std::move(o.staging_)), replace_(o.replace_), committed_(o.committed_) {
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
