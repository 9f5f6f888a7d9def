#include "control/obstacle_filter.hpp"

#include <ccd/ccd.h>

#include <algorithm>
#include <cmath>

namespace tcss::control {
namespace {

struct SphereShape {
  Vec3 c;
  double r;
};
struct CapsuleShape {
  Vec3 a, b;
  double r;
};

Vec3 to_vec(const ccd_vec3_t* v) noexcept {
  return {v->v[0], v->v[1], v->v[2]};
}
void from_vec(const Vec3& p, ccd_vec3_t* v) noexcept {
  ccdVec3Set(v, p.x(), p.y(), p.z());
}

Vec3 unit_or_x(const Vec3& d) noexcept {
  const double n = d.norm();
  return n > 1e-15 ? Vec3(d / n) : Vec3::UnitX();
}

// Support functions: the body's farthest point in direction `dir`.
void support_sphere(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const auto* s = static_cast<const SphereShape*>(obj);
  from_vec(s->c + s->r * unit_or_x(to_vec(dir)), out);
}
void support_capsule(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const auto* c = static_cast<const CapsuleShape*>(obj);
  const Vec3 d = to_vec(dir);
  const Vec3 end = d.dot(c->b - c->a) >= 0.0 ? c->b : c->a;
  from_vec(end + c->r * unit_or_x(d), out);
}
void support_box(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const auto* b = static_cast<const FixtureBox*>(obj);
  const Vec3 d_local = b->T_world_box.linear().transpose() * to_vec(dir);
  Vec3 corner;
  for (int i = 0; i < 3; ++i)
    corner[i] = d_local[i] >= 0.0 ? b->half_extents_m[i] : -b->half_extents_m[i];
  from_vec(b->T_world_box * corner, out);
}

Vec3 closest_on_segment(const Vec3& p, const Vec3& a, const Vec3& b) noexcept {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double s = len2 < 1e-18 ? 0.0 : std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
  return a + s * ab;
}

// The point of `box` nearest to a point given in the box's frame (`local`), in that frame.
Vec3 nearest_on_box_local(const FixtureBox& box, const Vec3& local) noexcept {
  return local.cwiseMax(-box.half_extents_m).cwiseMin(box.half_extents_m);
}

// Whether a beam from `spot` along `dir` gets nearer a convex body than the spot is: the body is
// the set of points within `radius` of a core whose point nearest the spot is `core_nearest`.
// The distance to a convex body is convex along a line, so a beam that starts out not
// approaching it never does. A spot inside the body (its own shell) cannot be blocked by it.
bool heads_into(const Vec3& spot, const Vec3& dir, const Vec3& core_nearest,
                double radius) noexcept {
  const Vec3 away = spot - core_nearest;
  const double d = away.norm();
  if (d <= radius) return false;
  return dir.dot(away) < 0.0;
}

/// Around the contact distance, libccd's GJK decides (classify_point): 1 mm, ten times the
/// band in which its verdict was seen to differ from the exact distance (tens of µm), and far
/// below the filter's tolerance (centimetres). Outside it the closed-form distance gives the
/// verdict GJK gives there, for a fraction of the cost.
constexpr double kGjkShellMetres = 1e-3;

/// classify_beam: how near the other arm or a fixture a spot must be to count as covered by it.
/// It stands for the pose's uncertainty at the spot (the feedback's age, a few ms at up to about
/// 1.5 m/s there), not for the filter's tolerance: a spot this near a body is blind to a hand
/// nearer than 8 cm (docs/sensor-model.md).
constexpr double kCoverMarginMetres = 0.01;

// libccd's GJK: does the probe (support function probe_support) meet the body?
bool gjk_intersect(const void* probe, ccd_support_fn probe_support, const void* body,
                   ccd_support_fn support) noexcept {
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = probe_support;
  ccd.support2 = support;
  ccd.max_iterations = 64;
  return ccdGJKIntersect(probe, body, &ccd) != 0;
}
bool intersects(const CapsuleShape& probe, const void* body, ccd_support_fn support) noexcept {
  return gjk_intersect(&probe, support_capsule, body, support);
}
bool intersects(const SphereShape& probe, const void* body, ccd_support_fn support) noexcept {
  return gjk_intersect(&probe, support_sphere, body, support);
}

}  // namespace

PointVerdict classify_point(const Vec3& r_o_m, const std::array<ArmKinematics, kArms>& arms,
                            const WorkCell& cell, double tolerance_m) noexcept {
  const SphereShape probe{r_o_m, tolerance_m > 0.0 ? tolerance_m : 1e-6};
  // Broad phase: a bounding sphere per body rejects the far ones at the cost of one distance.
  // For the bodies that pass it the probe's distance to the body's core (the link's segment,
  // the box) decides where it is clearly more or clearly less than the contact distance;
  // libccd's GJK decides in the shell of kGjkShellMetres around contact, where the two could
  // disagree by rounding.
  for (const ArmKinematics& arm : arms) {
    for (const LinkSegment& l : arm.links) {
      const Vec3 mid = 0.5 * (l.r_start_m + l.r_end_m);
      const double bound = 0.5 * (l.r_end_m - l.r_start_m).norm() + l.radius_m + probe.r;
      if ((r_o_m - mid).squaredNorm() > bound * bound) continue;
      const double d = (r_o_m - closest_on_segment(r_o_m, l.r_start_m, l.r_end_m)).norm();
      const double contact = l.radius_m + probe.r;
      if (d > contact + kGjkShellMetres) continue;
      if (d < contact - kGjkShellMetres) return PointVerdict::kOwnArm;
      const CapsuleShape cap{l.r_start_m, l.r_end_m, l.radius_m};
      if (intersects(probe, &cap, support_capsule)) return PointVerdict::kOwnArm;
    }
  }
  for (int i = 0; i < cell.box_count && i < kMaxFixtures; ++i) {
    const FixtureBox& box = cell.boxes[static_cast<std::size_t>(i)];
    const double bound = box.half_extents_m.norm() + probe.r;
    if ((r_o_m - box.T_world_box.translation()).squaredNorm() > bound * bound) continue;
    const Vec3 local = box.T_world_box.inverse() * r_o_m;
    const double d = (local - nearest_on_box_local(box, local)).norm();  // 0 inside the box
    if (d > probe.r + kGjkShellMetres) continue;
    if (d < probe.r - kGjkShellMetres) return PointVerdict::kFixture;
    if (intersects(probe, &box, support_box)) return PointVerdict::kFixture;
  }
  return PointVerdict::kUnknownObstacle;
}

PointVerdict classify_beam(const Vec3& spot_m, const Vec3& end_m, int spot_arm,
                           const std::array<ArmKinematics, kArms>& arms, const WorkCell& cell,
                           double tolerance_m) noexcept {
  const CapsuleShape probe{spot_m, end_m, tolerance_m > 0.0 ? tolerance_m : 1e-6};
  const Vec3 dir = end_m - spot_m;
  const Vec3 mid = 0.5 * (spot_m + end_m);
  const double half = 0.5 * (end_m - spot_m).norm() + probe.r;
  for (int a = 0; a < kArms; ++a) {
    for (const LinkSegment& l : arms[static_cast<std::size_t>(a)].links) {
      const Vec3 nearest = closest_on_segment(spot_m, l.r_start_m, l.r_end_m);
      // A body of the other arm that contains the spot, or comes within kCoverMarginMetres of
      // it, covers it (or may, given the pose's uncertainty), whichever way the beam looks.
      // Without this the verdict flipped on a tenth of a millimetre where the spot met that
      // arm's surface.
      if (a != spot_arm && (spot_m - nearest).norm() <= l.radius_m + kCoverMarginMetres) {
        return PointVerdict::kOwnArm;
      }
      if (!heads_into(spot_m, dir, nearest, l.radius_m)) continue;
      const Vec3 lmid = 0.5 * (l.r_start_m + l.r_end_m);
      const double bound = 0.5 * (l.r_end_m - l.r_start_m).norm() + l.radius_m + half;
      if ((mid - lmid).squaredNorm() > bound * bound) continue;
      const CapsuleShape cap{l.r_start_m, l.r_end_m, l.radius_m};
      if (intersects(probe, &cap, support_capsule)) return PointVerdict::kOwnArm;
    }
  }
  for (int i = 0; i < cell.box_count && i < kMaxFixtures; ++i) {
    const FixtureBox& box = cell.boxes[static_cast<std::size_t>(i)];
    const Vec3 local = box.T_world_box.inverse() * spot_m;
    const Vec3 nearest = box.T_world_box * nearest_on_box_local(box, local);
    // A fixture that contains the spot, or comes within kCoverMarginMetres of it, covers it.
    if ((spot_m - nearest).norm() <= kCoverMarginMetres) return PointVerdict::kFixture;
    if (!heads_into(spot_m, dir, nearest, 0.0)) continue;
    const double bound = box.half_extents_m.norm() + half;
    if ((mid - box.T_world_box.translation()).squaredNorm() > bound * bound) continue;
    if (intersects(probe, &box, support_box)) return PointVerdict::kFixture;
  }
  return PointVerdict::kUnknownObstacle;
}

}  // namespace tcss::control
