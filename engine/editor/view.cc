#include "editor/view.h"

#include <cmath>

namespace facesculpt {

Eigen::Matrix4d view_projection(const View& v) {
  const Vec3 f = (v.target - v.eye).normalized();
  const Vec3 s = f.cross(v.up).normalized();
  const Vec3 u = s.cross(f);
  Eigen::Matrix4d view = Eigen::Matrix4d::Identity();
  view.block<1, 3>(0, 0) = s.transpose();
  view.block<1, 3>(1, 0) = u.transpose();
  view.block<1, 3>(2, 0) = -f.transpose();
  view(0, 3) = -s.dot(v.eye);
  view(1, 3) = -u.dot(v.eye);
  view(2, 3) = f.dot(v.eye);
  const double aspect = double(v.width) / v.height, t = 1 / std::tan(v.fov_deg * M_PI / 360);
  const double near = 10, far = 5000;
  Eigen::Matrix4d proj = Eigen::Matrix4d::Zero();
  proj(0, 0) = t / aspect;
  proj(1, 1) = t;
  proj(2, 2) = -(far + near) / (far - near);
  proj(2, 3) = -2 * far * near / (far - near);
  proj(3, 2) = -1;
  return proj * view;
}

Eigen::Vector2d pixels_to_ndc(const View& v, const Eigen::Vector2d& px) {
  return {2 * px.x() / v.width - 1, 1 - 2 * px.y() / v.height};  // pixel rows go down
}

Eigen::Vector2d project_to_pixels(const View& v, const Vec3& x) {
  const Eigen::Vector4d h = view_projection(v) * x.homogeneous();
  return {(h.x() / h.w() + 1) * 0.5 * v.width, (1 - h.y() / h.w()) * 0.5 * v.height};
}

Vec3 unproject(const View& v, const Eigen::Vector2d& px, double depth) {
  const Eigen::Vector2d ndc = pixels_to_ndc(v, px);
  const Eigen::Vector4d q = view_projection(v).inverse() * Eigen::Vector4d(ndc.x(), ndc.y(), depth, 1);
  return q.head<3>() / q.w();
}

double ndc_depth(const View& v, const Vec3& x) {
  const Eigen::Vector4d h = view_projection(v) * x.homogeneous();
  return h.z() / h.w();
}

void pixel_ray(const View& v, const Eigen::Vector2d& px, Vec3* origin, Vec3* direction) {
  *origin = unproject(v, px, -1);
  *direction = (unproject(v, px, 1) - *origin).normalized();
}

}  // namespace facesculpt
