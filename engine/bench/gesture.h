// The benchmark's gestures (docs/performance.md#gestures): an edit as the studio runs it,
// through Editor::apply, a begin and moves at the studio's per-frame settings (warm-started,
// EditorOptions::gesture_iterations) and then its end (the release, solved to convergence).
// Per frame: the time and the bytes the backend moved, as the caller's counter saw them.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "editor/editor.h"

namespace facesculpt {

// Bytes moved to and from a device so far (a context's HostTraffic; zeros on the CPU).
using ByteCounter = std::function<std::pair<uint64_t, uint64_t>()>;

struct GestureFrame {
  double ms = 0;        // the whole apply
  double solve_ms = 0;  // of it, the backend's solve
  uint64_t h2d_bytes = 0, d2h_bytes = 0;
  int gn_iterations = 0, pcg_iterations = 0;
};

struct GestureRun {
  std::string name;
  std::vector<GestureFrame> frames;  // frames[0] the begin, then the moves
  GestureFrame end;                  // the release's solve
  double miss_mm = 0;                // "drag": the dragged point from its final target after the release
  // "drag": the same at the last frame before the release (how far the frames kept up), on the
  // face `live` gave (the backend's: a device's face buffer), when given.
  double frame_miss_mm = -1;
  // The face at the last frame against the released one (RMS and worst vertex, mm): how far
  // from converged the frames left it; when `live` is given.
  double frame_lag_rms_mm = -1, frame_lag_max_mm = -1;
};

// The face the frames solved: the editor's own on a backend that does not keep the
// parameters, the device's otherwise (the editor's stays where the gesture began).
using LiveFace = std::function<Result<std::vector<Vec3>>()>;

// "drag": the nose tip 10 mm forward (+z) over `frames` frames, region 15 / 40 mm.
// "age": the age slider from 0 to 20 over `frames` frames. From the editor's current face;
// `frames` >= 1.
Result<GestureRun> run_gesture(Editor* editor, const std::string& name, int frames, const ByteCounter& bytes,
                               const LiveFace& live = nullptr);

}  // namespace facesculpt
