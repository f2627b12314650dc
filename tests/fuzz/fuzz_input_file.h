// The fuzz harnesses feed bytes through the same entry points the CLI uses, which read files:
// each input is written to one scratch file per process first. Helpers the harnesses share.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "editor/edit_op.h"
#include "model/model_io.h"

namespace facesculpt::fuzz {

// The model the op-reading harnesses check ops against: $FACESCULPT_FUZZ_MODEL (tools/check
// passes the test model); exits naming `harness` when it is not set or does not load.
inline std::unique_ptr<Model> fuzz_model_from_env(const char* harness) {
  const char* path = std::getenv("FACESCULPT_FUZZ_MODEL");
  auto m = load_model(path ? path : "");
  if (!m) {
    std::fprintf(stderr, "%s: set FACESCULPT_FUZZ_MODEL to a model file (%s)\n", harness, m.error().c_str());
    std::exit(2);
  }
  return std::make_unique<Model>(std::move(*m));
}

// Every op a reader accepted must read back from its JSON to the same op.
inline void check_round_trip(const std::vector<EditOp>& ops, const Model& model) {
  for (const EditOp& op : ops) {
    const auto j = edit_op_to_json(op);
    auto back = read_edit_op(j, model, "op");
    if (!back || edit_op_to_json(*back) != j) std::abort();
  }
}

inline std::string input_file(const uint8_t* data, size_t size, const char* suffix) {
  static const std::string path =
      (std::filesystem::temp_directory_path() / ("facesculpt-fuzz-" + std::to_string(getpid()) + suffix)).string();
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (size && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  return path;
}

}  // namespace facesculpt::fuzz
