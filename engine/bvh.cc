#include "bvh.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace facesculpt {
namespace {

constexpr int kLeafSize = 4;

double box_distance2(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  Vec3 d = (lo - p).cwiseMax(Vec3::Zero()).cwiseMax(p - hi);
  return d.squaredNorm();
}

// Slab test: does the ray enter [lo, hi] at some t in (0, t_max)?
bool ray_box(const Vec3& o, const Vec3& inv_d, const Vec3& lo, const Vec3& hi, double t_max) {
  double t0 = 0, t1 = t_max;
  for (int k = 0; k < 3; ++k) {
    double a = (lo[k] - o[k]) * inv_d[k], b = (hi[k] - o[k]) * inv_d[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  return true;
}

// Moeller-Trumbore; returns t or a negative value.
double ray_triangle(const Vec3& o, const Vec3& d, const Vec3& a, const Vec3& b, const Vec3& c) {
  Vec3 e1 = b - a, e2 = c - a;
  Vec3 p = d.cross(e2);
  double det = e1.dot(p);
  if (std::abs(det) < 1e-14) return -1;
  double inv = 1.0 / det;
  Vec3 s = o - a;
  double u = s.dot(p) * inv;
  if (u < 0 || u > 1) return -1;
  Vec3 q = s.cross(e1);
  double v = d.dot(q) * inv;
  if (v < 0 || u + v > 1) return -1;
  return e2.dot(q) * inv;
}

}  // namespace

Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, Vec3* bary) {
  Vec3 ab = b - a, ac = c - a, ap = p - a;
  double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) {
    *bary = {1, 0, 0};
    return a;
  }
  Vec3 bp = p - b;
  double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) {
    *bary = {0, 1, 0};
    return b;
  }
  double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    double v = d1 / (d1 - d3);
    *bary = {1 - v, v, 0};
    return a + v * ab;
  }
  Vec3 cp = p - c;
  double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) {
    *bary = {0, 0, 1};
    return c;
  }
  double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    double w = d2 / (d2 - d6);
    *bary = {1 - w, 0, w};
    return a + w * ac;
  }
  double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    *bary = {0, 1 - w, w};
    return b + w * (c - b);
  }
  double denom = 1.0 / (va + vb + vc);
  double v = vb * denom, w = vc * denom;
  *bary = {1 - v - w, v, w};
  return a + ab * v + ac * w;
}

TriangleBvh::TriangleBvh(const std::vector<Vec3>& V, const std::vector<Triangle>& T) : V_(V), T_(T) {
  order_.resize(T_.size());
  for (size_t i = 0; i < order_.size(); ++i) order_[i] = static_cast<int>(i);
  nodes_.reserve(2 * T_.size() / kLeafSize + 2);
  if (!T_.empty()) build(0, static_cast<int>(T_.size()));
}

int TriangleBvh::build(int begin, int end) {
  Node n;
  n.lo = Vec3::Constant(std::numeric_limits<double>::max());
  n.hi = -n.lo;
  Vec3 clo = n.lo, chi = n.hi;
  for (int i = begin; i < end; ++i) {
    const Triangle& t = T_[order_[i]];
    for (int v : {t.a, t.b, t.c}) {
      n.lo = n.lo.cwiseMin(V_[v]);
      n.hi = n.hi.cwiseMax(V_[v]);
    }
    Vec3 c = (V_[t.a] + V_[t.b] + V_[t.c]) / 3;
    clo = clo.cwiseMin(c);
    chi = chi.cwiseMax(c);
  }
  int id = static_cast<int>(nodes_.size());
  nodes_.push_back(n);
  if (end - begin <= kLeafSize) {
    nodes_[id].begin = begin;
    nodes_[id].end = end;
    return id;
  }
  int axis;
  (chi - clo).maxCoeff(&axis);
  int mid = (begin + end) / 2;
  auto centroid = [&](int t) { return V_[T_[t].a][axis] + V_[T_[t].b][axis] + V_[T_[t].c][axis]; };
  std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                   [&](int x, int y) { return centroid(x) < centroid(y); });
  int l = build(begin, mid);
  int r = build(mid, end);
  nodes_[id].left = l;
  nodes_[id].right = r;
  return id;
}

void TriangleBvh::refit(const std::vector<Vec3>& V) {
  V_ = V;
  // build() numbers a node before its children, so a reverse sweep meets children first.
  for (int id = static_cast<int>(nodes_.size()) - 1; id >= 0; --id) {
    Node& n = nodes_[id];
    if (n.left >= 0) {
      n.lo = nodes_[n.left].lo.cwiseMin(nodes_[n.right].lo);
      n.hi = nodes_[n.left].hi.cwiseMax(nodes_[n.right].hi);
      continue;
    }
    n.lo = Vec3::Constant(std::numeric_limits<double>::max());
    n.hi = -n.lo;
    for (int i = n.begin; i < n.end; ++i) {
      const Triangle& t = T_[order_[i]];
      for (int v : {t.a, t.b, t.c}) {
        n.lo = n.lo.cwiseMin(V_[v]);
        n.hi = n.hi.cwiseMax(V_[v]);
      }
    }
  }
}

ClosestPoint TriangleBvh::closest(const Vec3& p) const {
  ClosestPoint best;
  best.distance = std::numeric_limits<double>::max();
  if (nodes_.empty()) return best;
  double best2 = best.distance;
  int stack[128];
  int sp = 0;
  stack[sp++] = 0;
  while (sp) {
    const Node& n = nodes_[stack[--sp]];
    if (box_distance2(p, n.lo, n.hi) >= best2) continue;
    if (n.left < 0) {
      for (int i = n.begin; i < n.end; ++i) {
        const Triangle& t = T_[order_[i]];
        Vec3 bary;
        Vec3 q = closest_on_triangle(p, V_[t.a], V_[t.b], V_[t.c], &bary);
        double d2 = (q - p).squaredNorm();
        if (d2 < best2) {
          best2 = d2;
          best.point = q;
          best.triangle = order_[i];
          best.barycentric = bary;
        }
      }
      continue;
    }
    // Visit the nearer child first so the bound tightens early.
    int a = n.left, b = n.right;
    if (box_distance2(p, nodes_[a].lo, nodes_[a].hi) > box_distance2(p, nodes_[b].lo, nodes_[b].hi)) std::swap(a, b);
    stack[sp++] = b;
    stack[sp++] = a;
  }
  best.distance = std::sqrt(best2);
  return best;
}

template <class Visit>
void TriangleBvh::walk_ray(const Vec3& o, const Vec3& d, Visit&& visit) const {
  if (nodes_.empty()) return;
  Vec3 inv_d;
  for (int k = 0; k < 3; ++k) inv_d[k] = 1.0 / (d[k] != 0 ? d[k] : 1e-300);
  int stack[128];
  int sp = 0;
  stack[sp++] = 0;
  while (sp) {
    const Node& n = nodes_[stack[--sp]];
    if (!ray_box(o, inv_d, n.lo, n.hi, visit.t_max())) continue;
    if (n.left < 0) {
      for (int i = n.begin; i < n.end; ++i) {
        const Triangle& t = T_[order_[i]];
        visit(order_[i], ray_triangle(o, d, V_[t.a], V_[t.b], V_[t.c]));
      }
      continue;
    }
    stack[sp++] = n.left;
    stack[sp++] = n.right;
  }
}

int TriangleBvh::crossings(const Vec3& o, const Vec3& d) const {
  struct Count {
    int n = 0;
    double t_max() const { return std::numeric_limits<double>::max(); }
    void operator()(int, double t) { n += t > 1e-9; }
  } c;
  walk_ray(o, d, c);
  return c.n;
}

double TriangleBvh::first_hit(const Vec3& o, const Vec3& d, double t_min, int* triangle) const {
  struct First {
    double t_min, best = std::numeric_limits<double>::max();
    int tri = -1;
    double t_max() const { return best; }
    void operator()(int id, double t) {
      if (t > t_min && t < best) {
        best = t;
        tri = id;
      }
    }
  } f{t_min};
  walk_ray(o, d, f);
  if (triangle) *triangle = f.tri;
  return f.tri < 0 ? -1.0 : f.best;
}

}  // namespace facesculpt
