// The model loader on hostile bytes. Most random inputs fail the CRC-32 check at the end, so
// an input whose first byte is odd gets a valid CRC appended: the parser behind the check is
// what is being tried. A failure must be an error value, never a crash, a leak or an
// allocation the input's size does not justify (libFuzzer's -rss_limit_mb catches those).
#include <zlib.h>

#include <cstdint>
#include <string>

#include "model/model_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  std::string bytes(reinterpret_cast<const char*>(data + 1), size - 1);
  if (data[0] & 1) {
    const uint32_t crc = uint32_t(crc32(0L, reinterpret_cast<const Bytef*>(bytes.data()), uInt(bytes.size())));
    for (int b = 0; b < 4; ++b) bytes.push_back(char((crc >> (8 * b)) & 0xff));
  }
  auto m = facesculpt::model_from_bytes(bytes, "fuzz");
  if (m) (void)facesculpt::model_bytes(*m);  // a model that loads also writes
  return 0;
}
