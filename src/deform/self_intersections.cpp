// Show Intersections (thesis 3.6.3, C.6.1): exact triangle-triangle tests (Moller 1997,
// "A fast triangle-triangle intersection test", interval overlap without division) over
// the candidate pairs of a bounding-volume hierarchy.
#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "surfwrap/deform/wrap_session.h"

namespace surfwrap {

namespace {

using dvec3 = glm::dvec3;
using dvec2 = glm::dvec2;

double orient2d(const dvec2& a, const dvec2& b, const dvec2& c) {
  return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
}

bool segmentsIntersect2d(const dvec2& p1, const dvec2& p2, const dvec2& q1, const dvec2& q2) {
  const double d1 = orient2d(q1, q2, p1), d2 = orient2d(q1, q2, p2);
  const double d3 = orient2d(p1, p2, q1), d4 = orient2d(p1, p2, q2);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) return true;
  auto onSegment = [](const dvec2& a, const dvec2& b, const dvec2& c) {  // c collinear with ab
    return std::min(a.x, b.x) <= c.x && c.x <= std::max(a.x, b.x) && std::min(a.y, b.y) <= c.y &&
           c.y <= std::max(a.y, b.y);
  };
  return (d1 == 0 && onSegment(q1, q2, p1)) || (d2 == 0 && onSegment(q1, q2, p2)) ||
         (d3 == 0 && onSegment(p1, p2, q1)) || (d4 == 0 && onSegment(p1, p2, q2));
}

bool pointInTriangle2d(const dvec2& p, const dvec2& a, const dvec2& b, const dvec2& c) {
  const double d1 = orient2d(a, b, p), d2 = orient2d(b, c, p), d3 = orient2d(c, a, p);
  const bool neg = d1 < 0 || d2 < 0 || d3 < 0, pos = d1 > 0 || d2 > 0 || d3 > 0;
  return !(neg && pos);
}

bool coplanarTriTri(const dvec3& n, const std::array<dvec3, 3>& v, const std::array<dvec3, 3>& u) {
  // Project onto the axis plane where the triangles are largest.
  const dvec3 a = glm::abs(n);
  int i0 = 0, i1 = 1;
  if (a.x >= a.y && a.x >= a.z) i0 = 1, i1 = 2;
  else if (a.y >= a.z) i0 = 0, i1 = 2;
  std::array<dvec2, 3> p, q;
  for (int k = 0; k < 3; ++k) {
    p[k] = dvec2(v[k][i0], v[k][i1]);
    q[k] = dvec2(u[k][i0], u[k][i1]);
  }
  for (int e = 0; e < 3; ++e)
    for (int f = 0; f < 3; ++f)
      if (segmentsIntersect2d(p[e], p[(e + 1) % 3], q[f], q[(f + 1) % 3])) return true;
  return pointInTriangle2d(p[0], q[0], q[1], q[2]) || pointInTriangle2d(q[0], p[0], p[1], p[2]);
}

// Moller's interval computation: returns false when the triangles are coplanar.
bool intervals(double vv0, double vv1, double vv2, double d0, double d1, double d2, double d0d1, double d0d2, double& a,
               double& b, double& c, double& x0, double& x1) {
  if (d0d1 > 0.0) {
    a = vv2, b = (vv0 - vv2) * d2, c = (vv1 - vv2) * d2, x0 = d2 - d0, x1 = d2 - d1;
  } else if (d0d2 > 0.0) {
    a = vv1, b = (vv0 - vv1) * d1, c = (vv2 - vv1) * d1, x0 = d1 - d0, x1 = d1 - d2;
  } else if (d1 * d2 > 0.0 || d0 != 0.0) {
    a = vv0, b = (vv1 - vv0) * d0, c = (vv2 - vv0) * d0, x0 = d0 - d1, x1 = d0 - d2;
  } else if (d1 != 0.0) {
    a = vv1, b = (vv0 - vv1) * d1, c = (vv2 - vv1) * d1, x0 = d1 - d0, x1 = d1 - d2;
  } else if (d2 != 0.0) {
    a = vv2, b = (vv0 - vv2) * d2, c = (vv1 - vv2) * d2, x0 = d2 - d0, x1 = d2 - d1;
  } else {
    return false;
  }
  return true;
}

}  // namespace

bool trianglesIntersect(const std::array<dvec3, 3>& v, const std::array<dvec3, 3>& u) {
  const dvec3 n1 = glm::cross(v[1] - v[0], v[2] - v[0]);
  const double dd1 = -glm::dot(n1, v[0]);
  double du0 = glm::dot(n1, u[0]) + dd1, du1 = glm::dot(n1, u[1]) + dd1, du2 = glm::dot(n1, u[2]) + dd1;
  const double du0du1 = du0 * du1, du0du2 = du0 * du2;
  if (du0du1 > 0.0 && du0du2 > 0.0) return false;  // u entirely on one side of v's plane
  const dvec3 n2 = glm::cross(u[1] - u[0], u[2] - u[0]);
  const double dd2 = -glm::dot(n2, u[0]);
  double dv0 = glm::dot(n2, v[0]) + dd2, dv1 = glm::dot(n2, v[1]) + dd2, dv2 = glm::dot(n2, v[2]) + dd2;
  const double dv0dv1 = dv0 * dv1, dv0dv2 = dv0 * dv2;
  if (dv0dv1 > 0.0 && dv0dv2 > 0.0) return false;
  const dvec3 dir = glm::cross(n1, n2);
  const dvec3 ad = glm::abs(dir);
  int index = 0;
  if (ad.y > ad.x) index = 1;
  if (ad.z > ad[index]) index = 2;
  const double vp0 = v[0][index], vp1 = v[1][index], vp2 = v[2][index];
  const double up0 = u[0][index], up1 = u[1][index], up2 = u[2][index];
  double a, b, c, x0, x1, d, e, f, y0, y1;
  if (!intervals(vp0, vp1, vp2, dv0, dv1, dv2, dv0dv1, dv0dv2, a, b, c, x0, x1)) return coplanarTriTri(n1, v, u);
  if (!intervals(up0, up1, up2, du0, du1, du2, du0du1, du0du2, d, e, f, y0, y1)) return coplanarTriTri(n1, v, u);
  const double xx = x0 * x1, yy = y0 * y1, xxyy = xx * yy;
  double i1[2] = {a * xxyy + b * x1 * yy, a * xxyy + c * x0 * yy};
  double i2[2] = {d * xxyy + e * xx * y1, d * xxyy + f * xx * y0};
  if (i1[0] > i1[1]) std::swap(i1[0], i1[1]);
  if (i2[0] > i2[1]) std::swap(i2[0], i2[1]);
  return !(i1[1] < i2[0] || i2[1] < i1[0]);
}

namespace {

struct Box {
  glm::vec3 lo{1e30f}, hi{-1e30f};
  void add(const glm::vec3& p) { lo = glm::min(lo, p), hi = glm::max(hi, p); }
  void add(const Box& b) { lo = glm::min(lo, b.lo), hi = glm::max(hi, b.hi); }
  bool overlaps(const Box& b) const {
    return lo.x <= b.hi.x && b.lo.x <= hi.x && lo.y <= b.hi.y && b.lo.y <= hi.y && lo.z <= b.hi.z && b.lo.z <= hi.z;
  }
};

struct Node {
  Box box;
  std::uint32_t first = 0, count = 0;  // leaf: triangles order[first..first+count)
  std::uint32_t left = 0, right = 0;   // inner node children (count == 0)
};

class Bvh {
public:
  Bvh(const std::vector<Box>& boxes) : boxes_(boxes) {
    order_.resize(boxes.size());
    std::iota(order_.begin(), order_.end(), 0u);
    nodes_.reserve(2 * boxes.size() / kLeaf + 2);
    build(0, std::uint32_t(boxes.size()));
  }
  template <class F> void query(const Box& q, F&& f) const {
    std::uint32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top) {
      const Node& n = nodes_[stack[--top]];
      if (!n.box.overlaps(q)) continue;
      if (n.count) {
        for (std::uint32_t k = 0; k < n.count; ++k) {
          const std::uint32_t t = order_[n.first + k];
          if (boxes_[t].overlaps(q)) f(t);
        }
      } else {
        stack[top++] = n.left;
        stack[top++] = n.right;
      }
    }
  }

private:
  static constexpr std::uint32_t kLeaf = 4;
  std::uint32_t build(std::uint32_t first, std::uint32_t count) {
    const std::uint32_t id = std::uint32_t(nodes_.size());
    nodes_.emplace_back();
    Box b, cb;
    for (std::uint32_t k = first; k < first + count; ++k) {
      b.add(boxes_[order_[k]]);
      cb.add(0.5f * (boxes_[order_[k]].lo + boxes_[order_[k]].hi));
    }
    nodes_[id].box = b;
    if (count <= kLeaf) {
      nodes_[id].first = first;
      nodes_[id].count = count;
      return id;
    }
    const glm::vec3 ext = cb.hi - cb.lo;
    const int axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : ext.y >= ext.z ? 1 : 2;
    const std::uint32_t mid = first + count / 2;
    // Median split on centroids (ties by index) keeps depth ~log2(n), well under the stack.
    std::nth_element(order_.begin() + first, order_.begin() + mid, order_.begin() + first + count,
                     [&](std::uint32_t x, std::uint32_t y) {
                       const float cx = boxes_[x].lo[axis] + boxes_[x].hi[axis];
                       const float cy = boxes_[y].lo[axis] + boxes_[y].hi[axis];
                       return cx < cy || (cx == cy && x < y);
                     });
    const std::uint32_t l = build(first, mid - first);
    const std::uint32_t r = build(mid, first + count - mid);
    nodes_[id].left = l;
    nodes_[id].right = r;
    return id;
  }
  const std::vector<Box>& boxes_;
  std::vector<std::uint32_t> order_;
  std::vector<Node> nodes_;
};

}  // namespace

std::vector<std::uint32_t> findSelfIntersections(const TriMesh& mesh, Progress* progress) {
  mesh.validate();
  const std::size_t nt = mesh.triangles.size();
  std::vector<Box> boxes(nt);
  for (std::size_t t = 0; t < nt; ++t) {
    const auto& tri = mesh.triangles[t];
    boxes[t].add(mesh.positions[tri.x]);
    boxes[t].add(mesh.positions[tri.y]);
    boxes[t].add(mesh.positions[tri.z]);
  }
  reportProgress(progress, 0.0, "finding self-intersections");
  if (nt == 0) return {};
  const Bvh bvh(boxes);
  std::vector<std::uint8_t> hit(nt, 0);
  const std::size_t chunk = 65536;
  for (std::size_t start = 0; start < nt; start += chunk) {
    reportProgress(progress, double(start) / double(nt), "finding self-intersections");
    tbb::parallel_for(tbb::blocked_range<std::size_t>(start, std::min(nt, start + chunk), 256),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t t = r.begin(); t < r.end(); ++t) {
                          const auto& a = mesh.triangles[t];
                          const std::array<dvec3, 3> va{dvec3(mesh.positions[a.x]), dvec3(mesh.positions[a.y]),
                                                        dvec3(mesh.positions[a.z])};
                          bool found = false;
                          bvh.query(boxes[t], [&](std::uint32_t u) {
                            if (found || u == t) return;
                            const auto& b = mesh.triangles[u];
                            // Triangles sharing a vertex touch by construction: skipped.
                            for (int i = 0; i < 3; ++i)
                              for (int j = 0; j < 3; ++j)
                                if (a[i] == b[j]) return;
                            const std::array<dvec3, 3> vb{dvec3(mesh.positions[b.x]), dvec3(mesh.positions[b.y]),
                                                          dvec3(mesh.positions[b.z])};
                            found = trianglesIntersect(va, vb);
                          });
                          hit[t] = found;
                        }
                      });
  }
  std::vector<std::uint32_t> out;
  for (std::size_t t = 0; t < nt; ++t)
    if (hit[t]) out.push_back(std::uint32_t(t));
  reportProgress(progress, 1.0, "finding self-intersections");
  return out;
}

}  // namespace surfwrap
