#include "target_io.h"

#include <zlib.h>

#include <charconv>
#include <cmath>
#include <string>

namespace facesculpt {

Result<Target> read_target(const std::filesystem::path& path, int vertex_count) {
  // gzopen reads uncompressed files transparently, so one reader serves both kinds.
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f) return fail(path.string() + ": cannot open target file");
  Target t;
  std::string line;
  char buf[4096];
  int lineno = 0;
  bool ok = true;
  std::string error;
  while (gzgets(f, buf, sizeof buf)) {
    line = buf;
    // A line longer than the buffer is not a target line; no real target has one.
    if (!line.empty() && line.back() != '\n' && !gzeof(f)) {
      ok = false;
      error = path.string() + ":" + std::to_string(lineno + 1) + ": line too long";
      break;
    }
    ++lineno;
    while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const char* p = line.data();
    const char* end = p + line.size();
    int idx = -1;
    auto r = std::from_chars(p, end, idx);
    bool good = r.ec == std::errc();
    p = r.ptr;
    Vec3 d;
    for (int k = 0; good && k < 3; ++k) {
      while (p < end && (*p == ' ' || *p == '\t')) ++p;
      auto rr = std::from_chars(p, end, d[k]);
      good = rr.ec == std::errc() && std::isfinite(d[k]);
      p = rr.ptr;
    }
    while (good && p < end && (*p == ' ' || *p == '\t')) ++p;
    if (!good || p != end) {
      ok = false;
      error = path.string() + ":" + std::to_string(lineno) + ": malformed target line";
      break;
    }
    if (idx < 0 || idx >= vertex_count) {
      ok = false;
      error = path.string() + ":" + std::to_string(lineno) + ": vertex index " + std::to_string(idx) +
              " out of range (base mesh has " + std::to_string(vertex_count) + ")";
      break;
    }
    t.push_back({idx, d});
  }
  int errnum = 0;
  const char* zmsg = gzerror(f, &errnum);
  if (ok && errnum != Z_OK && errnum != Z_STREAM_END) {
    ok = false;
    error = path.string() + ": corrupt or truncated gzip data (" + zmsg + ")";
  }
  gzclose(f);
  if (!ok) return fail(error);
  return t;
}

}  // namespace facesculpt
