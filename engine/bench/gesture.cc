#include "bench/gesture.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace facesculpt {

Result<GestureRun> run_gesture(Editor* editor, const std::string& name, int frames, const ByteCounter& bytes,
                               const LiveFace& live) {
  if (frames < 1) return fail("gesture " + name + ": frames must be at least 1");
  const Model& model = editor->model();
  auto nose = model.landmarks.find("nose_tip");
  if (name == "drag" && nose == model.landmarks.end()) return fail("gesture drag: the model has no nose_tip landmark");
  const Vec3 start = name == "drag" ? editor->face()[nose->second] : Vec3::Zero();
  auto op_at = [&](double f) -> EditOp {  // the gesture's op a fraction f of the way
    if (name == "drag")
      return ops::Drag{PointRef{nose->second, std::nullopt, std::nullopt}, start + Vec3(0, 0, 10 * f), std::nullopt, 15,
                       40};
    return ops::Semantic{"age", 20 * f, std::nullopt};
  };
  if (name != "drag" && name != "age") return fail("unknown gesture '" + name + "' (drag, age)");
  GestureRun run;
  run.name = name;
  auto timed = [&](const EditOp& op, Gesture g, GestureFrame* out) -> Status {
    const auto [h0, d0] = bytes();
    const auto t0 = std::chrono::steady_clock::now();
    auto r = editor->apply(op, g);
    out->ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const auto [h1, d1] = bytes();
    out->h2d_bytes = h1 - h0;
    out->d2h_bytes = d1 - d0;
    if (!r) return fail("gesture " + name + ": " + r.error());
    out->solve_ms = r->solve_ms;
    out->gn_iterations = r->gn_iterations;
    out->pcg_iterations = r->pcg_iterations;
    return Ok{};
  };
  for (int i = 1; i <= frames; ++i) {
    GestureFrame f;
    if (auto st = timed(op_at(double(i) / frames), i == 1 ? Gesture::kBegin : Gesture::kMove, &f); !st) return st;
    run.frames.push_back(f);
  }
  std::vector<Vec3> last;  // read outside the frames' timing and byte counts
  if (live) {
    auto X = live();
    if (!X) return fail("gesture " + name + ": reading the face: " + X.error());
    last = std::move(*X);
    if (name == "drag") run.frame_miss_mm = (last[nose->second] - (start + Vec3(0, 0, 10))).norm();
  }
  if (auto st = timed(op_at(1), Gesture::kEnd, &run.end); !st) return st;
  if (live) {
    const std::vector<Vec3> released = editor->face();
    double sum = 0, worst = 0;
    for (size_t v = 0; v < released.size(); ++v) {
      const double d = (last[v] - released[v]).norm();
      sum += d * d;
      worst = std::max(worst, d);
    }
    run.frame_lag_rms_mm = std::sqrt(sum / double(released.size()));
    run.frame_lag_max_mm = worst;
  }
  if (name == "drag") run.miss_mm = (editor->face()[nose->second] - (start + Vec3(0, 0, 10))).norm();
  return run;
}

}  // namespace facesculpt
