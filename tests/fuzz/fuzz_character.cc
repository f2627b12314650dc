// The character code of a glTF or GLB on hostile bytes, through the entry point that `sculpt
// --open`, the studio, the C ABI and Python use (read_session: the GLB's header and chunk
// lengths, its JSON, the code's format, then every op checked against a model); every op that
// passed must round-trip through its JSON. The model is $FACESCULPT_FUZZ_MODEL.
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
  model = facesculpt::fuzz::fuzz_model_from_env("fuzz_character");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = facesculpt::fuzz::input_file(data, size, ".glb");
  auto session = facesculpt::read_session(path, *model, "0000000000000000");
  if (session) facesculpt::fuzz::check_round_trip(session->ops, *model);
  return 0;
}
