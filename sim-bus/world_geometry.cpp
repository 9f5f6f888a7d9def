#include "sim/world_geometry.hpp"

#include <algorithm>
#include <cmath>

namespace tcss::sim {

double ray_sphere(const Vec3& origin, const Vec3& dir, const Vec3& centre, double radius) noexcept {
  const Vec3 m = origin - centre;
  const double c = m.squaredNorm() - radius * radius;
  if (c <= 0.0) return 0.0;  // inside
  const double b = m.dot(dir);
  if (b > 0.0) return kNoHit;  // outside and pointing away
  const double disc = b * b - c;
  if (disc < 0.0) return kNoHit;
  return -b - std::sqrt(disc);
}

double ray_capsule(const Vec3& origin, const Vec3& dir, const Capsule& cap) noexcept {
  const Vec3 ab = cap.b - cap.a;
  const double len2 = ab.squaredNorm();
  if (len2 < 1e-18) return ray_sphere(origin, dir, cap.a, cap.radius);
  if (point_capsule_distance(origin, cap) <= 0.0) return 0.0;
  double best = std::min(ray_sphere(origin, dir, cap.a, cap.radius),
                         ray_sphere(origin, dir, cap.b, cap.radius));
  // Infinite cylinder about the axis, restricted to the segment between the caps.
  const Vec3 axis = ab / std::sqrt(len2);
  const Vec3 m = origin - cap.a;
  const Vec3 d_perp = dir - dir.dot(axis) * axis;
  const Vec3 m_perp = m - m.dot(axis) * axis;
  const double A = d_perp.squaredNorm();
  if (A > 1e-18) {
    const double B = m_perp.dot(d_perp);
    const double C = m_perp.squaredNorm() - cap.radius * cap.radius;
    const double disc = B * B - A * C;
    if (disc >= 0.0) {
      const double t = (-B - std::sqrt(disc)) / A;
      if (t >= 0.0) {
        const double s = (m + t * dir).dot(axis);
        if (s >= 0.0 && s * s <= len2) best = std::min(best, t);
      }
    }
  }
  return best;
}

double ray_box(const Vec3& origin, const Vec3& dir, const Box& box) noexcept {
  const Eigen::Isometry3d inv = box.T_world_box.inverse();
  const Vec3 o = inv * origin;
  const Vec3 d = inv.linear() * dir;
  double t_min = 0.0;
  double t_max = kNoHit;
  for (int i = 0; i < 3; ++i) {
    const double h = box.half_extents_m[i];
    if (std::fabs(d[i]) < 1e-15) {
      if (o[i] < -h || o[i] > h) return kNoHit;
      continue;
    }
    double t1 = (-h - o[i]) / d[i];
    double t2 = (h - o[i]) / d[i];
    if (t1 > t2) std::swap(t1, t2);
    t_min = std::max(t_min, t1);
    t_max = std::min(t_max, t2);
    if (t_min > t_max) return kNoHit;
  }
  return t_min;
}

double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) noexcept {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double s = len2 < 1e-18 ? 0.0 : std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
  return (p - (a + s * ab)).norm();
}

double point_capsule_distance(const Vec3& p, const Capsule& c) noexcept {
  return point_segment_distance(p, c.a, c.b) - c.radius;
}

double segment_segment_distance(const Vec3& p0, const Vec3& p1, const Vec3& q0,
                                const Vec3& q1) noexcept {
  // Closest points of two segments (clamped parameters), robust for parallel segments.
  const Vec3 d1 = p1 - p0;
  const Vec3 d2 = q1 - q0;
  const Vec3 r = p0 - q0;
  const double a = d1.squaredNorm();
  const double e = d2.squaredNorm();
  const double f = d2.dot(r);
  double s = 0.0;
  double t = 0.0;
  if (a < 1e-18 && e < 1e-18) return r.norm();
  if (a < 1e-18) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e < 1e-18) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2);
      const double denom = a * e - b * b;
      s = denom > 1e-18 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + s * d1) - (q0 + t * d2)).norm();
}

}  // namespace tcss::sim
