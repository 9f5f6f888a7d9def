// Geometry of the simulated work cell: people as capsule skeletons, fixtures as boxes, the
// robot's links as capsules, and rays (the sensor spots' beams) cast against them. Exact
// analytic intersections; no allocation.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>

namespace tcss::sim {

using Vec3 = Eigen::Vector3d;

/// A segment a–b swept by a sphere of `radius` (a person's limb, a robot link).
struct Capsule {
  Vec3 a = Vec3::Zero();
  Vec3 b = Vec3::Zero();
  double radius = 0.0;
};

/// An oriented box: T_world_box places its centre and axes; half extents along its x y z.
struct Box {
  Eigen::Isometry3d T_world_box = Eigen::Isometry3d::Identity();
  Vec3 half_extents_m = Vec3::Zero();
};

inline constexpr double kNoHit = std::numeric_limits<double>::infinity();

/// Distance t ≥ 0 along the unit direction `dir` from `origin` to the first surface point of
/// the capsule, or kNoHit. A ray starting inside the capsule returns 0.
[[nodiscard]] double ray_capsule(const Vec3& origin, const Vec3& dir, const Capsule& c) noexcept;

/// Same for a box (slab method in the box frame).
[[nodiscard]] double ray_box(const Vec3& origin, const Vec3& dir, const Box& b) noexcept;

/// Same for a sphere.
[[nodiscard]] double ray_sphere(const Vec3& origin, const Vec3& dir, const Vec3& centre,
                                double radius) noexcept;

/// Distance from a point to a segment, and from a point to a capsule's surface (negative
/// inside).
[[nodiscard]] double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) noexcept;
[[nodiscard]] double point_capsule_distance(const Vec3& p, const Capsule& c) noexcept;

/// Smallest distance between two segments (for capsule–capsule surface distances).
[[nodiscard]] double segment_segment_distance(const Vec3& p0, const Vec3& p1, const Vec3& q0,
                                              const Vec3& q1) noexcept;

}  // namespace tcss::sim
