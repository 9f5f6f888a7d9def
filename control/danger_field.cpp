#include "control/danger_field.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace tcss::control {
namespace {

// Gauss-Legendre nodes and weights on [-1, 1].
constexpr std::array<double, 4> kX4{-0.86113631159405257, -0.33998104358485626, 0.33998104358485626,
                                    0.86113631159405257};
constexpr std::array<double, 4> kW4{0.34785484513745368, 0.65214515486254621, 0.65214515486254621,
                                    0.34785484513745368};
constexpr std::array<double, 6> kX6{-0.93246951420315205, -0.66120938646626448,
                                    -0.23861918608319693, 0.23861918608319693,
                                    0.66120938646626448,  0.93246951420315205};
constexpr std::array<double, 6> kW6{0.17132449237916975, 0.36076157304813894, 0.46791393457269137,
                                    0.46791393457269137, 0.36076157304813894, 0.17132449237916975};
// Tiers by the distance of the obstacle from the segment relative to the link length L.
constexpr double kNearFactor = 1.0;  // dist < L: sinh-mapped panels, 6/8/12 nodes each
// Fixed-node tiers (nodes per panel; two panels split at the speed minimum when it lies inside):
// L <= dist < 2 L: 6; < 12 L: 4; < 40 L: 3; beyond: 2 (error bounds in docs/control-core.md).
constexpr double kTier6 = 2.0;
constexpr double kTier4 = 12.0;
constexpr double kTier3 = 40.0;
constexpr std::array<double, 3> kX3{-0.77459666924148338, 0.0, 0.77459666924148338};
constexpr std::array<double, 3> kW3{0.55555555555555556, 0.88888888888888889, 0.55555555555555556};
constexpr std::array<double, 2> kX2{-0.57735026918962576, 0.57735026918962576};
constexpr std::array<double, 2> kW2{1.0, 1.0};
// Largest half-length in u of a sinh-mapped panel integrated with 6 and with 8 nodes (12 beyond):
// ρ^{-2n} <= 1e-8 there (see panel_u_adaptive).
constexpr double kHalf6 = 0.6;
constexpr double kHalf8 = 1.1;

/// Everything fixed for one (link, obstacle) pair, shared by all quadrature nodes.
struct Pair {
  Vec3 a, b, vs, w, ro;
  double k1 = 0.5;
  double s_c = 0.0;  // expansion point of the speed-term subtraction
  double F0 = 0.0;   // 1/|d|^2 at s_c
  double F1 = 0.0;   // d/ds (1/|d|^2) at s_c
  Vec3 Fv0, Fv1;     // same for the gradient factor -2 d/|d|^4
};

/// asinh-type term of ∫ sqrt(W^2 x^2 + e^2) dx: (e^2/W) asinh(W x/e), stable for W -> 0, e -> 0.
inline double speed_log_term(double W, double e, double x) noexcept {
  if (e <= 0.0) return 0.0;
  const double z = W * x / e;
  if (std::abs(z) < 1e-4) return e * x * (1.0 - z * z / 6.0);
  return e * e / W * std::asinh(z);
}

template <int N>
using Nodes = Eigen::Array<double, N, 1>;

// Positive halves of the symmetric Gauss-Legendre rules used on the sinh-mapped panels.
constexpr std::array<double, 3> kXp6{0.23861918608319693, 0.66120938646626448, 0.93246951420315205};
constexpr std::array<double, 3> kWp6{0.46791393457269137, 0.36076157304813894, 0.17132449237916975};
constexpr std::array<double, 4> kXp8{0.18343464249564980, 0.52553240991632899, 0.79666647741362674,
                                     0.96028985649753623};
constexpr std::array<double, 4> kWp8{0.36268378337836198, 0.31370664587788729, 0.22238103445337447,
                                     0.10122853629037626};
constexpr std::array<double, 6> kXp12{0.12523340851146891, 0.36783149899818018,
                                      0.58731795428661748, 0.76990267419430469,
                                      0.9041172563704748,  0.98156063424671924};
constexpr std::array<double, 6> kWp12{0.24914704581340269, 0.23349253653835464,
                                      0.20316742672306565, 0.16007832854334611,
                                      0.10693932599531888, 0.047175336386512022};

/// Integrand of CDF and of its gradient at all nodes of a panel at once (vectorised): d and v at
/// the nodes, speed g = |v|, x = s - s_c, weights wt (quadrature weight times ds/dvariable).
template <int N>
inline void accumulate(const Pair& p, const Nodes<N>& dx, const Nodes<N>& dy, const Nodes<N>& dz,
                       const Nodes<N>& vx, const Nodes<N>& vy, const Nodes<N>& vz,
                       const Nodes<N>& g, const Nodes<N>& x, const Nodes<N>& wt, double& cdf,
                       Vec3& grad) noexcept {
  const Nodes<N> inv2 = (dx * dx + dy * dy + dz * dz).inverse();
  const Nodes<N> inv1 = inv2.sqrt();
  const Nodes<N> inv3 = inv1 * inv2;
  const Nodes<N> dv = dx * vx + dy * vy + dz * vz;
  const double k1 = p.k1;
  const double k2 = 1.0 - p.k1;
  // eq. (3.3) with |v|(1 + cos) = |v| + d.v/|d|; the |v|/|d|^2 part minus its expansion.
  cdf += (wt * (k1 * inv1 + k2 * (g * (inv2 - p.F0 - p.F1 * x) + dv * inv3))).sum();
  // ∇_{r_o}: -k1 d/|d|^3 + (1-k1)(-2|v| d/|d|^4 + v/|d|^3 - 3 (d.v) d/|d|^5)
  const Nodes<N> cd = wt * (-k1 * inv3 + k2 * (-2.0 * g * inv2 * inv2 - 3.0 * dv * inv3 * inv2));
  const Nodes<N> cv = wt * (k2 * inv3);
  const Nodes<N> cg = wt * (k2 * g);
  const double sg = cg.sum();
  const double sx = (cg * x).sum();
  grad.x() += (cd * dx + cv * vx).sum() - sg * p.Fv0.x() - sx * p.Fv1.x();
  grad.y() += (cd * dy + cv * vy).sum() - sg * p.Fv0.y() - sx * p.Fv1.y();
  grad.z() += (cd * dz + cv * vz).sum() - sg * p.Fv0.z() - sx * p.Fv1.z();
}

/// Nodes at fixed s positions of one link, with everything that does not depend on the
/// obstacle (link point, velocity, speed) evaluated once per link and cycle.
template <int N>
struct FixedNodes {
  Nodes<N> x, wt, px, py, pz, vx, vy, vz, g;
};

template <int N, std::size_t M>
void fill_panel(FixedNodes<N>& f, int offset, double lo, double hi, const std::array<double, M>& X,
                const std::array<double, M>& Wt, const Vec3& a, const Vec3& b, const Vec3& vs,
                const Vec3& w, double s_c) noexcept {
  const double half = 0.5 * (hi - lo);
  const double mid = 0.5 * (hi + lo);
  for (std::size_t k = 0; k < M; ++k) {
    const int i = offset + static_cast<int>(k);
    const double s = mid + half * X[k];
    const Vec3 r = a + s * b;
    const Vec3 v = vs + s * w;
    f.x[i] = s - s_c;
    f.wt[i] = half * Wt[k];
    f.px[i] = r.x();
    f.py[i] = r.y();
    f.pz[i] = r.z();
    f.vx[i] = v.x();
    f.vy[i] = v.y();
    f.vz[i] = v.z();
    f.g[i] = v.norm();
  }
}

template <int N>
inline void panel_fixed(const Pair& p, const FixedNodes<N>& f, double& cdf, Vec3& grad) noexcept {
  const Nodes<N> dx = p.ro.x() - f.px;
  const Nodes<N> dy = p.ro.y() - f.py;
  const Nodes<N> dz = p.ro.z() - f.pz;
  accumulate<N>(p, dx, dy, dz, f.vx, f.vy, f.vz, f.g, f.x, f.wt, cdf, grad);
}

/// One panel [lo, hi] in u with s = s* + h sinh(u), Gauss-Legendre with 2 M nodes. The nodes are
/// symmetric about the panel middle, so exp(u) = exp(mid) exp(±half x_k) needs M exponentials.
template <std::size_t M>
inline void panel_u(const Pair& p, double s_star, double h, double lo, double hi,
                    const std::array<double, M>& Xp, const std::array<double, M>& Wp, double& cdf,
                    Vec3& grad) noexcept {
  constexpr int m = static_cast<int>(M);
  constexpr int n = 2 * m;
  const double half = 0.5 * (hi - lo);
  const double mid = 0.5 * (hi + lo);
  const Eigen::Map<const Nodes<m>> xp(Xp.data());
  const Eigen::Map<const Nodes<m>> wp(Wp.data());
  const Nodes<m> ek = (half * xp).exp();
  const Nodes<m> eki = ek.inverse();
  const double em = std::exp(mid);
  const double emi = 1.0 / em;
  Nodes<n> E, Einv, w;
  E << em * ek, em * eki;
  Einv << emi * eki, emi * ek;
  w << wp, wp;
  const Nodes<n> sh = (0.5 * h) * (E - Einv);   // h sinh(u)
  const Nodes<n> jac = (0.5 * h) * (E + Einv);  // ds/du = h cosh(u)
  const Nodes<n> s = s_star + sh;
  const Vec3 c = p.ro - p.a;
  const Nodes<n> dx = c.x() - s * p.b.x();
  const Nodes<n> dy = c.y() - s * p.b.y();
  const Nodes<n> dz = c.z() - s * p.b.z();
  const Nodes<n> vx = p.vs.x() + s * p.w.x();
  const Nodes<n> vy = p.vs.y() + s * p.w.y();
  const Nodes<n> vz = p.vs.z() + s * p.w.z();
  const Nodes<n> g = (vx * vx + vy * vy + vz * vz).sqrt();
  accumulate<n>(p, dx, dy, dz, vx, vy, vz, g, s - p.s_c, (half * w) * jac, cdf, grad);
}

/// Adaptive order of a sinh-mapped panel from its half-length in u (docs/control-core.md): the
/// mapped integrand's nearest singularities sit at Im u = ±π/2, so the Gauss-Legendre error
/// decays like ρ^{-2n} with ρ = y + sqrt(1 + y^2), y = π/(2 half) (Bernstein ellipse through them).
inline void panel_u_adaptive(const Pair& p, double s_star, double h, double lo, double hi,
                             double& cdf, Vec3& grad) noexcept {
  const double half = 0.5 * (hi - lo);
  if (half <= kHalf6) {
    panel_u(p, s_star, h, lo, hi, kXp6, kWp6, cdf, grad);
  } else if (half <= kHalf8) {
    panel_u(p, s_star, h, lo, hi, kXp8, kWp8, cdf, grad);
  } else {
    panel_u(p, s_star, h, lo, hi, kXp12, kWp12, cdf, grad);
  }
}

}  // namespace

double danger_field_point(const Vec3& r_r, const Vec3& v_r, const Vec3& r_o, double k1) noexcept {
  const Vec3 d = r_o - r_r;
  const double n = d.norm();
  if (n == 0.0) return std::numeric_limits<double>::infinity();
  // eq. (3.3): k1/|d| + |v|(1 + cos∠(d, v))(1 - k1)/|d|^2
  return k1 / n + (v_r.norm() + d.dot(v_r) / n) * (1.0 - k1) / (n * n);
}

namespace {

/// Quantities of one link shared by all obstacles.
struct LinkPre {
  Vec3 a, b, vs, w;
  double k1 = 0.5;
  double alpha = 0.0;      // |b|^2
  double inv_alpha = 0.0;  // 1/|b|^2, 0 for a zero-length link
  double L = 0.0;
  double W2 = 0.0;  // |w|^2
  double s0 = 0.0;  // speed minimum
  double s_c = 0.0;
  double G0 = 0.0;  // ∫ |v| ds
  double G1 = 0.0;  // ∫ |v| (s - s_c) ds
  bool kink = false;
  // Fixed-node rules of the far (4 or 4 + 4 nodes) and middle (6 or 6 + 6) tiers, split at the
  // speed minimum s0 when it lies inside the link. Each is filled when an obstacle first needs
  // it (bit t of `filled`; the nodes depend on the link alone, so the numbers are the same
  // whenever they are filled): most obstacles of a tick fall in one or two tiers.
  std::uint8_t filled = 0;
  FixedNodes<6> r6;
  FixedNodes<12> r6k;
  FixedNodes<4> r4;
  FixedNodes<8> r4k;
  FixedNodes<3> r3;
  FixedNodes<6> r3k;
  FixedNodes<2> r2;
  FixedNodes<4> r2k;
};

/// One fixed rule on [0, 1], or on [0, s0] and [s0, 1] if the speed minimum is inside the link.
template <std::size_t M, int N1, int N2>
void fill_rule(const LinkPre& l, FixedNodes<N1>& one, FixedNodes<N2>& two,
               const std::array<double, M>& X, const std::array<double, M>& Wt) noexcept {
  if (l.kink) {
    fill_panel(two, 0, 0.0, l.s0, X, Wt, l.a, l.b, l.vs, l.w, l.s_c);
    fill_panel(two, static_cast<int>(M), l.s0, 1.0, X, Wt, l.a, l.b, l.vs, l.w, l.s_c);
  } else {
    fill_panel(one, 0, 0.0, 1.0, X, Wt, l.a, l.b, l.vs, l.w, l.s_c);
  }
}

LinkPre precompute(const Vec3& r_start, const Vec3& v_start, const Vec3& r_end, const Vec3& v_end,
                   double k1) noexcept {
  LinkPre l;
  l.a = r_start;
  l.b = r_end - r_start;
  l.vs = v_start;
  l.w = v_end - v_start;
  l.k1 = k1;
  l.alpha = l.b.squaredNorm();
  l.L = std::sqrt(l.alpha);
  l.inv_alpha = l.alpha > 0.0 ? 1.0 / l.alpha : 0.0;
  // Speed |v(s)| = sqrt(W^2 (s - s0)^2 + e^2): minimum e at s0.
  l.W2 = l.w.squaredNorm();
  const double W = std::sqrt(l.W2);
  l.s0 = l.W2 > 0.0 ? -l.vs.dot(l.w) / l.W2 : 0.0;
  const double e = (l.vs + l.s0 * l.w).norm();
  l.s_c = std::clamp(l.s0, 0.0, 1.0);
  l.kink = l.W2 > 0.0 && l.s0 > 0.0 && l.s0 < 1.0;
  // Closed-form moments of the speed over s in [0, 1].
  const double x0 = -l.s0;
  const double x1 = 1.0 - l.s0;
  const double g0 = std::sqrt(l.W2 * x0 * x0 + e * e);
  const double g1 = std::sqrt(l.W2 * x1 * x1 + e * e);
  l.G0 = 0.5 * ((x1 * g1 + speed_log_term(W, e, x1)) - (x0 * g0 + speed_log_term(W, e, x0)));
  const double gs = g0 + g1;
  const double Gx = gs > 0.0 ? (x1 * x1 - x0 * x0) * (g1 * g1 + g1 * g0 + g0 * g0) / (3.0 * gs)
                             : 0.0;  // ∫ |v| (s - s0) ds
  l.G1 = Gx + (l.s0 - l.s_c) * l.G0;
  return l;
}

/// The fixed rule of tier `bit` (one of kRule6..kRule2), filled on first use.
constexpr std::uint8_t kRule6 = 1, kRule4 = 2, kRule3 = 4, kRule2 = 8;
template <std::size_t M, int N1, int N2>
void need_rule(LinkPre& l, std::uint8_t bit, FixedNodes<N1>& one, FixedNodes<N2>& two,
               const std::array<double, M>& X, const std::array<double, M>& Wt) noexcept {
  if ((l.filled & bit) != 0) return;
  fill_rule(l, one, two, X, Wt);
  l.filled = static_cast<std::uint8_t>(l.filled | bit);
}

CdfSample cdf_at(LinkPre& l, const Vec3& r_o) noexcept {
  CdfSample out;
  Pair p;
  p.a = l.a;
  p.b = l.b;
  p.vs = l.vs;
  p.w = l.w;
  p.k1 = l.k1;
  p.s_c = l.s_c;
  const double alpha = l.alpha;
  const double L = l.L;

  // Closest point of the segment and the 1 cm tube.
  Vec3 c = r_o - p.a;
  const double t = std::clamp(c.dot(p.b) * l.inv_alpha, 0.0, 1.0);
  Vec3 off = c - t * p.b;
  double dist2 = off.squaredNorm();  // squared distance from the segment
  if (!(dist2 >= kDangerMinDistance_m * kDangerMinDistance_m)) {
    const double dist = std::sqrt(dist2);
    Vec3 n;
    if (dist > 1e-12) {
      n = off / dist;
    } else if (L > 0.0) {
      n = p.b.unitOrthogonal();
    } else {
      n = Vec3::UnitZ();
    }
    off = kDangerMinDistance_m * n;
    c = t * p.b + off;
    dist2 = kDangerMinDistance_m * kDangerMinDistance_m;
    out.clamped = true;
  }
  p.ro = p.a + c;
  {
    const Vec3 dc = p.ro - (p.a + p.s_c * p.b);
    const double iq = 1.0 / dc.squaredNorm();
    const double db = dc.dot(p.b);
    p.F0 = iq;
    p.F1 = 2.0 * db * iq * iq;
    p.Fv0 = -2.0 * iq * iq * dc;
    p.Fv1 = 2.0 * iq * iq * p.b - 8.0 * db * iq * iq * iq * dc;
  }
  double cdf = (1.0 - l.k1) * (p.F0 * l.G0 + p.F1 * l.G1);
  Vec3 grad = (1.0 - l.k1) * (p.Fv0 * l.G0 + p.Fv1 * l.G1);

  // Tier by (distance / L)^2, no square root needed.
  const double rel2 = alpha > 0.0 ? dist2 * l.inv_alpha : std::numeric_limits<double>::infinity();
  if (rel2 < kNearFactor * kNearFactor) {
    // Near: s = s* + h sinh(u); panels split at the foot s* and at the speed minimum s0.
    const double s_star = c.dot(p.b) * l.inv_alpha;
    const double h = std::max(c.cross(p.b).norm() * l.inv_alpha, 1e-9);
    auto u_of = [&](double s) { return std::asinh((s - s_star) / h); };
    std::array<double, 4> edges{};
    int n = 0;
    edges[n++] = u_of(0.0);
    if (s_star > 0.0 && s_star < 1.0) edges[n++] = 0.0;
    if (l.kink) edges[n++] = u_of(l.s0);
    edges[n++] = u_of(1.0);
    std::sort(edges.begin(), edges.begin() + n);
    for (int k = 0; k + 1 < n; ++k) {
      if (edges[k + 1] > edges[k])
        panel_u_adaptive(p, s_star, h, edges[k], edges[k + 1], cdf, grad);
    }
  } else {
    // eq. (3.4) on fixed nodes; the order falls with the distance in link lengths.
    if (rel2 < kTier6 * kTier6) {
      need_rule(l, kRule6, l.r6, l.r6k, kX6, kW6);
      l.kink ? panel_fixed(p, l.r6k, cdf, grad) : panel_fixed(p, l.r6, cdf, grad);
    } else if (rel2 < kTier4 * kTier4) {
      need_rule(l, kRule4, l.r4, l.r4k, kX4, kW4);
      l.kink ? panel_fixed(p, l.r4k, cdf, grad) : panel_fixed(p, l.r4, cdf, grad);
    } else if (rel2 < kTier3 * kTier3) {
      need_rule(l, kRule3, l.r3, l.r3k, kX3, kW3);
      l.kink ? panel_fixed(p, l.r3k, cdf, grad) : panel_fixed(p, l.r3, cdf, grad);
    } else {
      need_rule(l, kRule2, l.r2, l.r2k, kX2, kW2);
      l.kink ? panel_fixed(p, l.r2k, cdf, grad) : panel_fixed(p, l.r2, cdf, grad);
    }
  }
  out.cdf = cdf;
  out.gradient = grad;
  return out;
}

}  // namespace

CdfSample link_cdf(const Vec3& r_start, const Vec3& v_start, const Vec3& r_end, const Vec3& v_end,
                   const Vec3& r_o, double k1) noexcept {
  LinkPre l = precompute(r_start, v_start, r_end, v_end, k1);
  return cdf_at(l, r_o);
}

Vec3 repulsive_vector(const CdfSample& sample) noexcept {
  const double n = sample.gradient.norm();
  if (!(n > 0.0)) return Vec3::Zero();
  return sample.gradient * (sample.cdf / n);  // eq. (3.5)
}

void link_force(const LinkSegment& link, std::span<const Vec3> obstacles, double k1,
                LinkForce& out) noexcept {
  out = LinkForce{};
  // No obstacle: no danger, and nothing of the link's field is needed (most ticks of a cell
  // without people; the result is LinkForce{} either way).
  if (obstacles.empty()) return;
  LinkPre pre = precompute(link.r_start_m, link.v_start_mps, link.r_end_m, link.v_end_mps, k1);
  for (std::size_t j = 0; j < obstacles.size(); ++j) {
    const CdfSample sample = cdf_at(pre, obstacles[j]);
    out.force_sum += repulsive_vector(sample);  // eq. (3.6)
    if (out.argmax < 0 || sample.cdf > out.cdf_max) {
      out.cdf_max = sample.cdf;
      out.argmax = static_cast<int>(j);
    }
  }
  const double n = out.force_sum.norm();
  // eq. (3.7): direction of the sum, modulus of the most dangerous obstacle.
  out.force = n > 0.0 ? Vec3(out.force_sum * (out.cdf_max / n)) : Vec3::Zero();
}

}  // namespace tcss::control
