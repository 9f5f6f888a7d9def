// Danger field (eqs. 3.3-3.7): quadrature accuracy against a high-accuracy reference, gradient
// against finite differences, degenerate inputs, repulsive force direction, no heap use.
#include "control/danger_field.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "alloc_counter.hpp"

namespace tcss::control {
namespace {

using Real = long double;

/// Integrand of eq. (3.4) and of its gradient in long double, straight from eq. (3.3).
struct Reference {
  Vec3 a, b, vs, w, ro;
  double k1;
  // component: 0 = DF, 1..3 = gradient components
  Real f(Real s, int component) const {
    Real d[3], v[3];
    for (int i = 0; i < 3; ++i) {
      d[i] = Real(ro[i]) - (Real(a[i]) + s * Real(b[i]));
      v[i] = Real(vs[i]) + s * Real(w[i]);
    }
    const Real Q = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    const Real nd = std::sqrt(Q);
    const Real g = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    const Real dv = d[0] * v[0] + d[1] * v[1] + d[2] * v[2];
    const Real K1 = k1;
    if (component == 0) return K1 / nd + (1 - K1) * (g / Q + dv / (Q * nd));
    const int i = component - 1;
    return -K1 * d[i] / (Q * nd) +
           (1 - K1) * (-2 * g * d[i] / (Q * Q) + v[i] / (Q * nd) - 3 * dv * d[i] / (Q * Q * nd));
  }
};

Real simpson(const std::function<Real(Real)>& f, Real lo, Real hi, Real flo, Real fmid, Real fhi,
             Real whole, Real tol, int depth) {
  const Real m = (lo + hi) / 2;
  const Real lm = (lo + m) / 2;
  const Real rm = (m + hi) / 2;
  const Real flm = f(lm);
  const Real frm = f(rm);
  const Real left = (m - lo) / 6 * (flo + 4 * flm + fmid);
  const Real right = (hi - m) / 6 * (fmid + 4 * frm + fhi);
  if (depth <= 0 || std::abs(left + right - whole) <= 15 * tol) {
    return left + right + (left + right - whole) / 15;
  }
  return simpson(f, lo, m, flo, flm, fmid, left, tol / 2, depth - 1) +
         simpson(f, m, hi, fmid, frm, fhi, right, tol / 2, depth - 1);
}

/// Adaptive Simpson on [0, 1] with break points at the foot point and the speed minimum.
Real reference_integral(const Reference& r, int component, Real rel_tol) {
  std::vector<Real> pts{0, 1};
  const double alpha = r.b.squaredNorm();
  if (alpha > 0) {
    const double ss = (r.ro - r.a).dot(r.b) / alpha;
    if (ss > 0 && ss < 1) pts.push_back(ss);
  }
  const double W2 = r.w.squaredNorm();
  if (W2 > 0) {
    const double s0 = -r.vs.dot(r.w) / W2;
    if (s0 > 0 && s0 < 1) pts.push_back(s0);
  }
  std::sort(pts.begin(), pts.end());
  auto f = [&](Real s) { return r.f(s, component); };
  // scale estimate for the absolute tolerance
  Real scale = 0;
  for (int k = 0; k <= 64; ++k)
    scale = std::max(scale, std::abs(f(Real(k) / 64)));
  for (Real p : pts)
    scale = std::max(scale, std::abs(f(p)));
  Real total = 0;
  for (std::size_t k = 0; k + 1 < pts.size(); ++k) {
    const Real lo = pts[k];
    const Real hi = pts[k + 1];
    // subdivide each piece uniformly first so that the peak is resolved
    const int n = 64;
    for (int j = 0; j < n; ++j) {
      const Real a = lo + (hi - lo) * j / n;
      const Real b = lo + (hi - lo) * (j + 1) / n;
      const Real fa = f(a), fb = f(b), fm = f((a + b) / 2);
      const Real whole = (b - a) / 6 * (fa + 4 * fm + fb);
      total += simpson(f, a, b, fa, fm, fb, whole, rel_tol * scale * (b - a) * 1e-2, 40);
    }
  }
  return total;
}

struct Case {
  Vec3 a, b, vs, ve, ro;
};

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  Vec3 v(n(rng), n(rng), n(rng));
  return v.normalized();
}

/// Random link (2 cm .. 1 m), velocities (including interior velocity zeros) and an obstacle at
/// 1 cm .. 2 m from the segment.
Case random_case(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::normal_distribution<double> N;
  Case c;
  const double L = std::pow(10.0, -1.7 + 1.7 * U(rng));
  const Vec3 dir = random_unit(rng);
  c.a = Vec3(N(rng), N(rng), N(rng)) * 0.3;
  c.b = c.a + dir * L;
  c.vs = Vec3(N(rng), N(rng), N(rng)) * (1.5 * U(rng));
  const int mode = static_cast<int>(U(rng) * 4);
  if (mode == 0) {
    c.ve =
        -(0.2 + 3 * U(rng)) * c.vs + Vec3(N(rng), N(rng), N(rng)) * std::pow(10.0, -4 + 3 * U(rng));
  } else if (mode == 1) {
    c.ve = Vec3(N(rng), N(rng), N(rng));
  } else if (mode == 2) {
    c.ve = c.vs;
  } else {
    c.vs.setZero();
    c.ve.setZero();
  }
  const double dist =
      U(rng) < 0.5 ? std::pow(10.0, -2 + 2.3 * U(rng)) : 4 * L * std::pow(10.0, -0.5 + U(rng));
  const double t = -0.3 + 1.6 * U(rng);
  const Vec3 p = c.a + std::clamp(t, 0.0, 1.0) * (c.b - c.a);
  Vec3 n = random_unit(rng);
  if (t > 0 && t < 1) n = (n - n.dot(dir) * dir).normalized();
  if (t <= 0 && n.dot(dir) > 0) n = (n - 2 * n.dot(dir) * dir).normalized();
  if (t >= 1 && n.dot(dir) < 0) n = (n - 2 * n.dot(dir) * dir).normalized();
  c.ro = p + n * std::max(dist, 0.0100001);
  return c;
}

double distance_to_segment(const Case& c) {
  const Vec3 b = c.b - c.a;
  const double alpha = b.squaredNorm();
  const double t = alpha > 0 ? std::clamp((c.ro - c.a).dot(b) / alpha, 0.0, 1.0) : 0.0;
  return (c.ro - c.a - t * b).norm();
}

TEST(DangerField, PointFormMatchesEquation33) {
  // GIVEN a point robot moving straight at the obstacle at 1 m/s, 0.5 m away
  const Vec3 rr(0, 0, 0), vr(1, 0, 0), ro(0.5, 0, 0);
  // WHEN DF is evaluated with k1 = 0.3
  const double df = danger_field_point(rr, vr, ro, 0.3);
  // THEN it is k1/|d| + |v| (1 + cos 0)(1 - k1)/|d|^2
  EXPECT_NEAR(df, 0.3 / 0.5 + 1.0 * 2.0 * 0.7 / 0.25, 1e-12);
  // AND moving away gives only the static part
  EXPECT_NEAR(danger_field_point(rr, -vr, ro, 0.3), 0.3 / 0.5, 1e-12);
}

TEST(DangerField, StaticLinkHasClosedForm) {
  // GIVEN a static link of length 1 on the x axis and an obstacle at height h above its middle
  const double h = 0.2;
  const Vec3 a(0, 0, 0), b(1, 0, 0), z = Vec3::Zero(), ro(0.5, 0, h);
  // WHEN CDF is computed with k1 = 1 (static danger only)
  const CdfSample s = link_cdf(a, z, b, z, ro, 1.0);
  // THEN it equals ∫ ds / sqrt((s - 1/2)^2 + h^2) = 2 asinh(1/(2h))
  EXPECT_NEAR(s.cdf, 2 * std::asinh(0.5 / h), 1e-10);
  // AND the gradient points from the obstacle straight to the link (-z)
  EXPECT_NEAR(s.gradient.x(), 0.0, 1e-9);
  EXPECT_NEAR(s.gradient.y(), 0.0, 1e-9);
  EXPECT_LT(s.gradient.z(), 0.0);
  EXPECT_FALSE(s.clamped);
}

TEST(DangerField, SeededQuadratureWithinOneTenThousandthOfReference) {
  const std::uint64_t seed = 20140314;
  std::mt19937_64 rng(seed);
  double worst = 0.0;
  double worst_grad = 0.0;
  for (int i = 0; i < 2000; ++i) {
    const Case c = random_case(rng);
    const double k1 = (i % 3 == 0) ? 0.0 : ((i % 3 == 1) ? 0.5 : 0.9);
    ASSERT_GE(distance_to_segment(c), kDangerMinDistance_m);
    const CdfSample s = link_cdf(c.a, c.vs, c.b, c.ve, c.ro, k1);
    const Reference ref{c.a, c.b - c.a, c.vs, c.ve - c.vs, c.ro, k1};
    const double exact = static_cast<double>(reference_integral(ref, 0, 1e-9));
    const double rel = exact == 0.0 ? std::abs(s.cdf) : std::abs(s.cdf - exact) / std::abs(exact);
    worst = std::max(worst, rel);
    ASSERT_LE(rel, 1e-4) << "seed " << seed << " case " << i << " cdf " << s.cdf << " exact "
                         << exact << " dist " << distance_to_segment(c);
    if (i % 4 == 0) {
      Vec3 g;
      for (int k = 0; k < 3; ++k)
        g[k] = static_cast<double>(reference_integral(ref, k + 1, 1e-9));
      const double relg = g.norm() == 0.0 ? s.gradient.norm() : (s.gradient - g).norm() / g.norm();
      worst_grad = std::max(worst_grad, relg);
      ASSERT_LE(relg, 1e-4) << "seed " << seed << " case " << i;
    }
  }
  RecordProperty("worst_relative_error", std::to_string(worst));
  std::printf("worst relative CDF error %.3g, gradient %.3g (seed %llu)\n", worst, worst_grad,
              static_cast<unsigned long long>(seed));
}

TEST(DangerField, AdaptivePanelOrderAtItsWorstGeometry) {
  // GIVEN obstacles in the near tier (closer than one link length) on a sweep of distances that
  // crosses the panel-order switch points (sinh-mapped panels of half-length 0.6 and 1.1 in u),
  // with the foot point at the link tip (one long panel) or inside, and tip velocities that are
  // equal, opposite (speed minimum inside the link) or zero
  const Vec3 a(0.1, -0.2, 0.3);
  const Vec3 dir = Vec3(1, 2, -0.5).normalized();
  const Vec3 nrm = dir.unitOrthogonal();
  double worst = 0.0;
  int cases = 0;
  for (const double L : {0.05, 0.3, 1.0}) {
    for (const double s_foot : {0.0, 0.2, 0.5}) {
      for (int vel = 0; vel < 3; ++vel) {
        for (int k = 0; k < 8; ++k) {
          const double h = std::pow(10.0, -2.0 + 2.0 * k / 8.0);  // distance / L in [0.01, 1)
          const double dist = std::max(h * L, 0.0101);
          const Vec3 b = a + L * dir;
          Vec3 vs(0.4, -0.3, 0.2);
          Vec3 ve = vs;
          if (vel == 1) ve = -0.9 * vs;
          if (vel == 2) vs = ve = Vec3::Zero();
          const Vec3 ro = a + s_foot * L * dir + dist * nrm;
          const double k1 = (k % 2 == 0 && vel != 2) ? 0.0 : 0.5;
          // WHEN CDF_i and its gradient are computed
          const CdfSample smp = link_cdf(a, vs, b, ve, ro, k1);
          const Reference ref{a, b - a, vs, ve - vs, ro, k1};
          const double exact = static_cast<double>(reference_integral(ref, 0, 1e-10));
          Vec3 g;
          for (int c = 0; c < 3; ++c)
            g[c] = static_cast<double>(reference_integral(ref, c + 1, 1e-10));
          // THEN both are within 1e-4 (relative) of the exact integrals
          const double rel = std::abs(smp.cdf - exact) / std::abs(exact);
          const double relg = (smp.gradient - g).norm() / g.norm();
          worst = std::max({worst, rel, relg});
          ASSERT_LE(rel, 1e-4) << "cdf " << smp.cdf << " exact " << exact << " L " << L << " s* "
                               << s_foot << " h " << h;
          ASSERT_LE(relg, 1e-4) << "L " << L << " s* " << s_foot << " h " << h;
          ++cases;
        }
      }
    }
  }
  std::printf("adaptive panels: %d cases, worst relative error %.3g\n", cases, worst);
}

TEST(DangerField, FixedNodeTiersAcrossTheirBoundaries) {
  // GIVEN obstacles just inside and outside the tier limits (1, 2, 12 and 40 link lengths)
  const Vec3 a(0, 0, 0), b(0.2, 0, 0);
  const Vec3 vs(0.3, 0.5, -0.1), ve(-0.2, -0.4, 0.3);  // speed minimum inside the link
  double worst = 0.0;
  for (const double f : {0.999, 1.001, 1.999, 2.001, 11.99, 12.01, 39.9, 40.1, 150.0}) {
    for (const double t : {-0.5, 0.0, 0.4, 1.0}) {
      const Vec3 foot = a + std::clamp(t, 0.0, 1.0) * (b - a);
      const Vec3 n = t < 0.0 ? Vec3(-1, 0, 0) : Vec3(0, 0.6, 0.8);
      const Vec3 ro = foot + f * 0.2 * n;
      // WHEN CDF_i is computed in the tier chosen by the distance
      const CdfSample smp = link_cdf(a, vs, b, ve, ro, 0.3);
      const Reference ref{a, b - a, vs, ve - vs, ro, 0.3};
      const double exact = static_cast<double>(reference_integral(ref, 0, 1e-10));
      Vec3 g;
      for (int c = 0; c < 3; ++c)
        g[c] = static_cast<double>(reference_integral(ref, c + 1, 1e-10));
      // THEN value and gradient match the exact integrals to 1e-4
      const double rel = std::abs(smp.cdf - exact) / std::abs(exact);
      const double relg = (smp.gradient - g).norm() / g.norm();
      worst = std::max({worst, rel, relg});
      ASSERT_LE(rel, 1e-4) << "factor " << f << " t " << t;
      ASSERT_LE(relg, 1e-4) << "factor " << f << " t " << t;
    }
  }
  std::printf("tier boundaries: worst relative error %.3g\n", worst);
}

TEST(DangerField, SeededGradientMatchesFiniteDifferences) {
  const std::uint64_t seed = 77;
  std::mt19937_64 rng(seed);
  for (int i = 0; i < 200; ++i) {
    Case c = random_case(rng);
    if (distance_to_segment(c) < 0.02)
      continue;  // keep the finite-difference stencil outside the tube
    const CdfSample s = link_cdf(c.a, c.vs, c.b, c.ve, c.ro, 0.5);
    Vec3 fd;
    const double h = 1e-6;
    for (int k = 0; k < 3; ++k) {
      Vec3 p = c.ro, m = c.ro;
      p[k] += h;
      m[k] -= h;
      fd[k] = (link_cdf(c.a, c.vs, c.b, c.ve, p, 0.5).cdf -
               link_cdf(c.a, c.vs, c.b, c.ve, m, 0.5).cdf) /
              (2 * h);
    }
    ASSERT_LE((fd - s.gradient).norm(), 1e-4 * s.gradient.norm() + 1e-6)
        << "seed " << seed << " case " << i;
  }
}

TEST(DangerField, DegenerateInputsGiveFiniteValues) {
  const Vec3 a(0, 0, 0), b(0.3, 0, 0), v(0.2, 0.1, 0), z = Vec3::Zero();
  // GIVEN an obstacle exactly on the segment, on an endpoint, and a zero-length link
  const CdfSample on = link_cdf(a, v, b, v, Vec3(0.1, 0, 0), 0.5);
  const CdfSample tip = link_cdf(a, v, b, v, a, 0.5);
  const CdfSample point = link_cdf(a, v, a, v, Vec3(0.2, 0, 0), 0.5);
  const CdfSample point_on = link_cdf(a, z, a, z, a, 0.5);
  for (const CdfSample& s : {on, tip, point, point_on}) {
    // THEN every value is finite
    EXPECT_TRUE(std::isfinite(s.cdf));
    EXPECT_TRUE(s.gradient.allFinite());
  }
  EXPECT_TRUE(on.clamped);
  EXPECT_TRUE(tip.clamped);
  EXPECT_FALSE(point.clamped);
  // AND a zero-length link equals the point form (3.3)
  EXPECT_NEAR(point.cdf, danger_field_point(a, v, Vec3(0.2, 0, 0), 0.5), 1e-12);
  // AND inside the tube the value is the value on the tube surface (continuous at 1 cm)
  const CdfSample inside = link_cdf(a, v, b, v, Vec3(0.1, 0.004, 0), 0.5);
  const CdfSample surface = link_cdf(a, v, b, v, Vec3(0.1, kDangerMinDistance_m, 0), 0.5);
  EXPECT_NEAR(inside.cdf, surface.cdf, 1e-9 * surface.cdf);
}

TEST(DangerField, ForceDirectionReducesDanger) {
  const std::uint64_t seed = 4242;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> N;
  for (int i = 0; i < 200; ++i) {
    // GIVEN a link and a cluster of obstacle points on one side of it
    const Case c = random_case(rng);
    LinkSegment link;
    link.r_start_m = c.a;
    link.r_end_m = c.b;
    link.v_start_mps = c.vs;
    link.v_end_mps = c.ve;
    if (distance_to_segment(c) < 0.03) continue;
    std::vector<Vec3> obstacles;
    for (int j = 0; j < 5; ++j)
      obstacles.push_back(c.ro + 0.005 * Vec3(N(rng), N(rng), N(rng)));
    LinkForce f;
    link_force(link, obstacles, 0.5, f);
    ASSERT_GT(f.force.norm(), 0.0);
    EXPECT_NEAR(f.force.norm(), f.cdf_max, 1e-12 * f.cdf_max);
    // WHEN the link is displaced a little along the force
    const Vec3 delta = f.force.normalized() * 1e-4;
    double before = 0, after = 0;
    for (const Vec3& o : obstacles) {
      before += link_cdf(link, o, 0.5).cdf;
      after += link_cdf(c.a + delta, c.vs, c.b + delta, c.ve, o, 0.5).cdf;
    }
    // THEN the cumulative danger decreases
    EXPECT_LT(after, before) << "seed " << seed << " case " << i;
  }
}

TEST(DangerField, ForceOfNoObstaclesIsZero) {
  LinkSegment link;
  link.r_end_m = Vec3(0.2, 0, 0);
  LinkForce f;
  link_force(link, {}, 0.5, f);
  EXPECT_EQ(f.argmax, -1);
  EXPECT_EQ(f.force, Vec3::Zero());
  EXPECT_EQ(f.cdf_max, 0.0);
}

TEST(DangerField, NoHeapAllocation) {
  std::vector<Vec3> obstacles(128, Vec3(0.3, 0.2, 0.1));
  LinkSegment link;
  link.r_end_m = Vec3(0.2, 0, 0);
  link.v_end_mps = Vec3(0, 0.5, 0);
  LinkForce f;
  const std::size_t before = tcss::test::alloc_count();
  for (int k = 0; k < 10; ++k)
    link_force(link, obstacles, 0.5, f);
  EXPECT_EQ(tcss::test::alloc_count(), before);
}

}  // namespace
}  // namespace tcss::control
