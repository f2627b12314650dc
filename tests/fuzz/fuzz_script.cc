// Scripts and sessions on hostile JSON, through the entry points `facesculpt sculpt` uses
// (read_script, read_session: every op parsed and checked against a model), then every op that
// passed re-encoded and read back: the JSON round trip must hold for anything accepted. The
// model is $FACESCULPT_FUZZ_MODEL (tools/check passes the test model).
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "editor/session.h"
#include "fuzz_input_file.h"
#include "model/model_io.h"

namespace {
std::unique_ptr<facesculpt::Model> model;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  model = facesculpt::fuzz::fuzz_model_from_env("fuzz_script");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = facesculpt::fuzz::input_file(data, size, ".json");
  auto script = facesculpt::read_script(path, *model);
  auto session = facesculpt::read_session(path, *model, "0000000000000000");
  std::vector<facesculpt::EditOp> ops = script ? *script : std::vector<facesculpt::EditOp>();
  if (session) ops.insert(ops.end(), session->ops.begin(), session->ops.end());
  facesculpt::fuzz::check_round_trip(ops, *model);  // accepted, so it must round-trip
  return 0;
}
