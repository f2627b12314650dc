#include "corpus/face_openings.h"

#include <algorithm>

#include "bvh.h"

namespace facesculpt {
namespace {

// The two arcs of `loop` between vertices a and b, each from a to b.
void split_loop(const std::vector<int>& loop, int a, int b, std::vector<int>* one, std::vector<int>* other) {
  const int n = static_cast<int>(loop.size());
  const int ia = static_cast<int>(std::find(loop.begin(), loop.end(), a) - loop.begin());
  one->clear();
  other->clear();
  for (int k = 0;; ++k) {
    int v = loop[(ia + k) % n];
    one->push_back(v);
    if (v == b) break;
  }
  for (int k = 0;; ++k) {
    int v = loop[((ia - k) % n + n) % n];
    other->push_back(v);
    if (v == b) break;
  }
}

double mean_y(const std::vector<Vec3>& V, const std::vector<int>& arc) {
  double y = 0;
  for (int v : arc) y += V[v].y() / arc.size();
  return y;
}

}  // namespace

Result<FaceOpenings> find_face_openings(const Mesh& face, const int eye_inner[2], const int eye_outer[2],
                                        int mouth_corner_l, int mouth_corner_r) {
  const auto loops = boundary_loops(face.F);
  auto loop_of = [&](int v) -> const std::vector<int>* {
    for (const auto& l : loops)
      if (std::find(l.begin(), l.end(), v) != l.end()) return &l;
    return nullptr;
  };
  FaceOpenings out;
  auto arcs = [&](int a, int b, const char* what, std::vector<int>* upper, std::vector<int>* lower) -> Status {
    const auto* la = loop_of(a);
    if (!la)
      return fail(std::string("face openings: the ") + what + " corner vertex " + std::to_string(a) +
                  " is on no boundary");
    if (la != loop_of(b))
      return fail(std::string("face openings: the ") + what + " corners are on different boundaries");
    std::vector<int> one, other;
    split_loop(*la, a, b, &one, &other);
    if (mean_y(face.V, one) < mean_y(face.V, other)) std::swap(one, other);
    *upper = std::move(one);
    *lower = std::move(other);
    return Ok{};
  };
  for (int s = 0; s < 2; ++s)
    if (auto st =
            arcs(eye_inner[s], eye_outer[s], s == 0 ? "left eye" : "right eye", &out.upper_lid[s], &out.lower_lid[s]);
        !st)
      return st;
  if (auto st = arcs(mouth_corner_r, mouth_corner_l, "mouth", &out.upper_lip, &out.lower_lip); !st) return st;
  return out;
}

int arc_middle(const std::vector<Vec3>& V, const std::vector<int>& arc) {
  double total = 0;
  for (size_t k = 1; k < arc.size(); ++k) total += (V[arc[k]] - V[arc[k - 1]]).norm();
  double run = 0;
  for (size_t k = 1; k < arc.size(); ++k) {
    run += (V[arc[k]] - V[arc[k - 1]]).norm();
    if (run >= total / 2) return arc[k];
  }
  return arc.front();
}

EyeAperture eye_aperture(const TriangleBvh& skin, const Vec3& inner, const Vec3& outer, double depth_mm) {
  constexpr double kColumn = 0.5, kRow = 0.1, kReach = 15;
  const double z0 = std::max(inner.z(), outer.z()) + 60, z_open = std::min(inner.z(), outer.z()) - depth_mm;
  const double x_lo = std::min(inner.x(), outer.x()), x_hi = std::max(inner.x(), outer.x());
  const double y_lo = std::min(inner.y(), outer.y()) - kReach, y_hi = std::max(inner.y(), outer.y()) + kReach;
  const int columns = std::max(1, static_cast<int>((x_hi - x_lo) / kColumn));
  const int rows = static_cast<int>((y_hi - y_lo) / kRow);
  const Vec3 down(0, 0, -1);
  EyeAperture out;
  out.upper_margin = out.lower_margin = 0.5 * (inner + outer);
  for (int c = 1; c < columns; ++c) {
    const double x = x_lo + c * (x_hi - x_lo) / columns;
    // Hit depth per row; the longest run of open rows.
    std::vector<double> t(rows);
    int best_begin = 0, best_len = 0, run = 0;
    for (int r = 0; r < rows; ++r) {
      t[r] = skin.first_hit(Vec3(x, y_lo + r * kRow, z0), down, 0.0);
      const bool open = t[r] < 0 || z0 - t[r] < z_open;
      run = open ? run + 1 : 0;
      if (run > best_len) {
        best_len = run;
        best_begin = r - run + 1;
      }
    }
    out.gap_mm = std::max(out.gap_mm, best_len * kRow);
    if (c == columns / 2 && best_len > 0 && best_begin > 0 && best_begin + best_len < rows) {
      const int below = best_begin - 1, above = best_begin + best_len;
      out.lower_margin = Vec3(x, y_lo + below * kRow, z0 - t[below]);
      out.upper_margin = Vec3(x, y_lo + above * kRow, z0 - t[above]);
    }
  }
  return out;
}

}  // namespace facesculpt
