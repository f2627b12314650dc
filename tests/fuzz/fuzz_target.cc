// The MakeHuman target reader (plain or gzip) on hostile bytes; indices checked against the
// hm08 base mesh's vertex count.
#include "fuzz_input_file.h"
#include "target_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto t = facesculpt::read_target(facesculpt::fuzz::input_file(data, size, ".target"), 19158);
  (void)t;
  return 0;
}
