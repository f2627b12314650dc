#include "camera.h"

#include <algorithm>
#include <cmath>

namespace facesculpt {

View camera_view(const Model& m, int width, int height, const Camera& c) {
  Vec3 lo, hi;
  bounds(m.mean_face, &lo, &hi);
  View v;
  v.target = 0.5 * (lo + hi) + Vec3(0.5 * kBonesBeside, 0, 0) + c.pan;
  v.eye = v.target + c.distance * Vec3(std::sin(c.yaw) * std::cos(c.pitch), std::sin(c.pitch),
                                       std::cos(c.yaw) * std::cos(c.pitch));
  v.fov_deg = 30;
  v.width = std::max(1, width - kPanelWidth);
  v.height = std::max(1, height);
  return v;
}

Eigen::Vector2d view_pixel(const Eigen::Vector2d& window_px) { return window_px - Eigen::Vector2d(kPanelWidth, 0); }

bool in_view(const View& view, const Eigen::Vector2d& window_px) {
  const Eigen::Vector2d p = view_pixel(window_px);
  return p.x() >= 0 && p.x() < view.width && p.y() >= 0 && p.y() < view.height;
}

namespace {

struct Hit {
  Vec3 point;
  int triangle;
};

std::optional<Hit> ray_hit(const View& view, const TriangleBvh& bvh, const Eigen::Vector2d& window_px) {
  if (!in_view(view, window_px)) return std::nullopt;
  Vec3 o, d;
  pixel_ray(view, view_pixel(window_px), &o, &d);
  int t = -1;
  const double hit = bvh.first_hit(o, d, 0, &t);
  if (t < 0 || !std::isfinite(hit)) return std::nullopt;
  return Hit{o + hit * d, t};
}

}  // namespace

std::optional<Vec3> hit_under(const View& view, const TriangleBvh& bvh, const Eigen::Vector2d& window_px) {
  auto h = ray_hit(view, bvh, window_px);
  if (!h) return std::nullopt;
  return h->point;
}

int pick_vertex(const View& view, const std::vector<Vec3>& face, const TriangleBvh& bvh,
                const Eigen::Vector2d& window_px) {
  auto h = ray_hit(view, bvh, window_px);
  if (!h) return -1;
  const Triangle& tri = bvh.triangles()[h->triangle];
  int best = tri.a;
  for (int v : {tri.b, tri.c})
    if ((face[v] - h->point).norm() < (face[best] - h->point).norm()) best = v;
  return best;
}

}  // namespace facesculpt
