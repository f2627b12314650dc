// The studio's 3D view (docs/studio.md#structure): the camera the user turns, pans and zooms,
// the View it gives for the window's area right of the panel, and picking through that view.
// Window pixels throughout; the panel takes the first kPanelWidth columns.
#pragma once

#include <optional>
#include <vector>

#include "bvh.h"
#include "editor/view.h"
#include "model/model.h"

namespace facesculpt {

constexpr int kPanelWidth = 320;      // the UI panel on the left; the 3D view fills the rest
constexpr double kBonesBeside = 230;  // mm: the skull and jaw are drawn this far right of the face

// Looking at the face and the bones beside it from the front, turned by `yaw` and `pitch`
// (radians) about its target, `distance` mm away, the target moved by `pan`.
struct Camera {
  double yaw = 0, pitch = 0, distance = 1000;
  Vec3 pan = Vec3::Zero();
};

// The view of a window `width` x `height` pixels (the 3D area: the window less the panel).
View camera_view(const Model& model, int width, int height, const Camera& camera);

// A window pixel in the 3D view's own pixels, and whether it lies in the view.
Eigen::Vector2d view_pixel(const Eigen::Vector2d& window_px);
bool in_view(const View& view, const Eigen::Vector2d& window_px);

// Where the ray under a window pixel first meets `bvh`'s surface; none outside the view or on a miss.
std::optional<Vec3> hit_under(const View& view, const TriangleBvh& bvh, const Eigen::Vector2d& window_px);
// The vertex of `face` (the mesh `bvh` was built on) under a window pixel, or -1: the corner of
// the hit triangle nearest the hit.
int pick_vertex(const View& view, const std::vector<Vec3>& face, const TriangleBvh& bvh,
                const Eigen::Vector2d& window_px);

}  // namespace facesculpt
