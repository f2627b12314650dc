// The OBJ reader (facesculpt build/corpus inputs) on hostile text.
#include "fuzz_input_file.h"
#include "obj_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto m = facesculpt::read_obj(facesculpt::fuzz::input_file(data, size, ".obj"));
  (void)m;
  return 0;
}
