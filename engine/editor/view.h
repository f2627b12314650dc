// A perspective camera on the head, for 2D drags (E_M, docs/design.md#energy) and picking.
// Pixel (0, 0) is the top-left corner; NDC y points up.
#pragma once

#include <Eigen/Dense>

#include "model/model.h"

namespace facesculpt {

struct View {
  Vec3 eye = Vec3(0, 0, 600), target = Vec3::Zero(), up = Vec3(0, 1, 0);
  double fov_deg = 30;
  int width = 800, height = 800;
};

Eigen::Matrix4d view_projection(const View& view);  // head frame -> clip coordinates (near 10, far 5000 mm)
Eigen::Vector2d pixels_to_ndc(const View& view, const Eigen::Vector2d& px);
Eigen::Vector2d project_to_pixels(const View& view, const Vec3& x);
// The ray under pixel `px`: origin on the near plane, unit direction.
void pixel_ray(const View& view, const Eigen::Vector2d& px, Vec3* origin, Vec3* direction);
// The point under pixel `px` at clip depth `ndc_depth` (z / w in [-1, 1]), and the clip depth of `x`.
Vec3 unproject(const View& view, const Eigen::Vector2d& px, double ndc_depth);
double ndc_depth(const View& view, const Vec3& x);

}  // namespace facesculpt
