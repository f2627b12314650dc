// Runs the facesculpt program as a user does, output captured (FACESCULPT_BINARY: its path).
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace facesculpt {

struct CliRun {
  int status = -1;
  std::string out, err;
};

// Runs `facesculpt ARGS` with stdout and stderr captured to files.
inline CliRun facesculpt(const std::string& args, const std::filesystem::path& scratch) {
  const auto out = scratch / "stdout.txt", err = scratch / "stderr.txt";
  std::string cmd = std::string(FACESCULPT_BINARY) + " " + args + " >" + out.string() + " 2>" + err.string();
  CliRun r;
  int st = std::system(cmd.c_str());
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  auto slurp = [](const std::filesystem::path& p) {
    std::ifstream in(p);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  };
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

}  // namespace facesculpt
