// Scripts and sessions on hostile JSON, through the entry points `facesculpt sculpt` uses
// (read_script, read_session: every op parsed and checked against a model), then every op that
// passed re-encoded and read back: the JSON round trip must hold for anything accepted. The
// model is $FACESCULPT_FUZZ_MODEL (tools/fuzz passes the test model).
#include <cstdlib>
#include <cstdio>
#include <memory>

#include "editor/session.h"
#include "fuzz_input_file.h"
#include "model/model_io.h"

namespace {
std::unique_ptr<facesculpt::Model> model;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* path = std::getenv("FACESCULPT_FUZZ_MODEL");
  auto m = facesculpt::load_model(path ? path : "");
  if (!m) {
    std::fprintf(stderr, "fuzz_script: set FACESCULPT_FUZZ_MODEL to a model file (%s)\n", m.error().c_str());
    std::exit(2);
  }
  model = std::make_unique<facesculpt::Model>(std::move(*m));
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = facesculpt::fuzz::input_file(data, size, ".json");
  auto script = facesculpt::read_script(path, *model);
  auto session = facesculpt::read_session(path, *model, "0000000000000000");
  std::vector<facesculpt::EditOp> ops = script ? *script : std::vector<facesculpt::EditOp>();
  if (session) ops.insert(ops.end(), session->ops.begin(), session->ops.end());
  for (const facesculpt::EditOp& op : ops) {
    const auto j = facesculpt::edit_op_to_json(op);
    auto back = facesculpt::read_edit_op(j, *model, "op");
    if (!back || facesculpt::edit_op_to_json(*back) != j) std::abort();  // accepted, so it must round-trip
  }
  return 0;
}
