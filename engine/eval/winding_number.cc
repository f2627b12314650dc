#include "eval/winding_number.h"

#include <cmath>
#include <map>

namespace facesculpt {
namespace {

// The solid angle of triangle (A, B, C) seen from p (Van Oosterom and Strackee 1983): with
// a = A - p, b = B - p, c = C - p,
//   tan(Omega / 2) = a . (b x c) / (|a||b||c| + (a . b)|c| + (b . c)|a| + (c . a)|b|),
// signed: positive when p sees the triangle's back (its normal (B - A) x (C - A) points away).
double solid_angle(const Vec3& A, const Vec3& B, const Vec3& C, const Vec3& p) {
  const Vec3 a = A - p, b = B - p, c = C - p;
  const double la = a.norm(), lb = b.norm(), lc = c.norm();
  const double num = a.dot(b.cross(c));
  const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
  return 2 * std::atan2(num, den);
}

}  // namespace

WindingNumber::WindingNumber(const std::vector<Vec3>& X, std::vector<Triangle> T) : T_(std::move(T)) {
  const double cells[] = {80, 40, 20, 10, 5};
  std::map<std::vector<long>, int> index;  // (level, cell at each level so far) -> node
  for (size_t t = 0; t < T_.size(); ++t) {
    const Vec3 c = (X[T_[t].a] + X[T_[t].b] + X[T_[t].c]) / 3;
    std::vector<long> key;
    int parent = -1;
    for (double h : cells) {
      for (int i = 0; i < 3; ++i) key.push_back(std::lround(std::floor(c[i] / h)));
      auto [it, fresh] = index.emplace(key, int(nodes_.size()));
      if (fresh) {
        nodes_.emplace_back();
        (parent < 0 ? roots_ : nodes_[parent].children).push_back(it->second);
      }
      nodes_[it->second].triangles.push_back(int(t));
      parent = it->second;
    }
  }
  set_face(X);
  Vec3 lo, hi;
  bounds(X, &lo, &hi);
  sign_ = exact(0.5 * (lo + hi)) < 0 ? -1 : 1;
}

void WindingNumber::set_face(const std::vector<Vec3>& X) {
  X_ = X;
  for (Node& c : nodes_) {
    c.centre.setZero();
    c.area.setZero();
    double total = 0;
    for (int t : c.triangles) {
      const Vec3 &A = X_[T_[t].a], &B = X_[T_[t].b], &C = X_[T_[t].c];
      const Vec3 n = 0.5 * (B - A).cross(C - A);
      c.area += n;
      c.centre += n.norm() * (A + B + C) / 3;
      total += n.norm();
    }
    if (total > 0) c.centre /= total;
    else c.centre = X_[T_[c.triangles[0]].a];
    c.radius = 0;
    for (int t : c.triangles)
      for (int v : {T_[t].a, T_[t].b, T_[t].c}) c.radius = std::max(c.radius, (X_[v] - c.centre).norm());
  }
}

double WindingNumber::exact(const Vec3& p) const {
  double s = 0;
  for (const Triangle& t : T_) s += solid_angle(X_[t.a], X_[t.b], X_[t.c], p);
  return sign_ * s / (4 * M_PI);
}

double WindingNumber::fast(const Vec3& p) const {
  double s = 0;
  for (int r : roots_) s += fast(nodes_[r], p);
  return sign_ * s / (4 * M_PI);
}

double WindingNumber::fast(const Node& c, const Vec3& p) const {
  const Vec3 d = c.centre - p;
  const double r = d.norm();
  if (r > kBeta * c.radius) return d.dot(c.area) / (r * r * r);
  double s = 0;
  if (c.children.empty()) {
    for (int t : c.triangles) s += solid_angle(X_[T_[t].a], X_[T_[t].b], X_[T_[t].c], p);
  } else {
    for (int k : c.children) s += fast(nodes_[k], p);
  }
  return s;
}

}  // namespace facesculpt
