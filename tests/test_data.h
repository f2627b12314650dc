// Where the tests find the open data: $FACESCULPT_DATA, else ../shared/data beside the checkout.
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace facesculpt::testing {

inline std::filesystem::path data_dir() {
  if (const char* env = std::getenv("FACESCULPT_DATA"); env && *env) return env;
  return (std::filesystem::path(FACESCULPT_SOURCE_DIR) / ".." / "shared" / "data").lexically_normal();
}

// A fresh empty directory under the system temp dir, removed by the caller's TearDown.
inline std::filesystem::path fresh_temp_dir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / ("facesculpt-test-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// The bytes of a file ("" if it cannot be read).
inline std::string slurp_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

}  // namespace facesculpt::testing
