// The chapter-6 QP law per 4 ms cycle: the full dual-arm problem of eq. (6.12) (14 variables,
// second-order CLIK, both arms evading, relative pose held), on a recorded closed-loop sequence
// of inputs, warm (the previous cycle's active set) and cold. Also the first-order
// leader–follower problem (6.10) and the whole step including the kinematics of the inputs.
// Per-solve times are taken with steady_clock around each step; median, p99 and max are
// reported as counters with the iteration counts (docs/timing.md).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include "control/qp_law.hpp"
#include "control/robot_model.hpp"

namespace {

using namespace tcss::control;

constexpr double kDt = 0.004;

struct Recorded {
  std::array<JointVec, kArms> q;
  std::array<JointVec, kArms> qd;
  QpLawInput in;
};

const RobotModel& model() {
  static RobotModel m = [] {
    RobotModel r;
    const ModelLoadResult res =
        load_robot_model_file(std::string(TCSS_SOURCE_DIR) + "/config/robot/yumi.toml", r);
    if (!res.ok()) std::abort();
    return r;
  }();
  return m;
}

QpLawConfig config(QpOrder order) {
  QpLawConfig cfg;
  cfg.order = order;
  for (int a = 0; a < kArms; ++a)
    cfg.joint_limits[static_cast<std::size_t>(a)] = kinematic_limits(model().arms[a]);
  return cfg;
}

/// 2,000 cycles (8 s) of the tray skill: left "222331" at danger level 2 (swivel and yaw
/// relaxed), both arms pushed by slowly rotating evasive velocities.
std::vector<Recorded> record(QpOrder order) {
  std::vector<Recorded> seq;
  QpLaw law;
  if (!law.configure(config(order))) std::abort();
  QpInputBuilder builder;
  std::array<JointVec, kArms> q{};
  std::array<JointVec, kArms> qd{JointVec::Zero(), JointVec::Zero()};
  q[0] << -1.2, -1.3, 0.6, 0.4, 0.3, 0.6, 0.2;
  q[1] << 1.2, -1.3, -0.6, 0.4, -0.3, 0.6, -0.2;
  std::array<ArmReference, kArms> ref{};
  ref[0].q_ic = q[0];
  ref[1].q_ic = q[1];
  QpLawInput in;
  if (!builder.build(model(), q, qd, ref, true, in)) std::abort();
  const Eigen::Isometry3d T0 = in.rel.T_rel;
  SelectionVectors sel;
  (void)parse_const_type("222331", sel);
  for (int k = 0; k < 2000; ++k) {
    if (!builder.build(model(), q, qd, ref, true, in)) std::abort();
    in.rel.T_rel_ref = T0;
    for (int i = 0; i < kTaskDim; ++i) {
      const ConstraintClass c = sel.classes[static_cast<std::size_t>(i)];
      in.arm[0].cs[static_cast<std::size_t>(i)] =
          c == ConstraintClass::kNull || c == ConstraintClass::kSoft ? 0 : 1;
    }
    in.arm[0].hard = sel.s_hard;
    const double t = k * kDt;
    for (int j = 0; j < kJoints; ++j) {
      in.arm[0].qd_ev(j) = 0.4 * std::sin(0.7 * t + j);
      in.arm[1].qd_ev(j) = 0.4 * std::cos(0.5 * t + 2 * j);
    }
    seq.push_back({q, qd, in});
    QpLawOutput out;
    law.step(in, kDt, out);
    for (int a = 0; a < kArms; ++a) {
      q[static_cast<std::size_t>(a)] = out.q_ref[static_cast<std::size_t>(a)];
      qd[static_cast<std::size_t>(a)] = out.qd_ref[static_cast<std::size_t>(a)];
    }
  }
  return seq;
}

void run(benchmark::State& state, QpOrder order, bool warm, bool with_kinematics) {
  static const std::vector<Recorded> seq2 = record(QpOrder::kSecondOrder);
  static const std::vector<Recorded> seq1 = record(QpOrder::kFirstOrder);
  const std::vector<Recorded>& seq = order == QpOrder::kSecondOrder ? seq2 : seq1;
  static QpLaw law;
  static QpInputBuilder builder;
  static QpLawInput in;
  static QpLawOutput out;
  if (!law.configure(config(order))) std::abort();
  std::vector<double> times_ns;
  times_ns.reserve(1 << 20);
  long iterations = 0;
  int max_iterations = 0;
  long steps = 0;
  long not_optimal = 0;
  long relaxed = 0;
  std::size_t k = 0;
  std::array<ArmReference, kArms> ref{};
  for (auto _ : state) {
    const Recorded& r = seq[k];
    k = (k + 1) % seq.size();
    if (!warm) law.reset();
    const auto t0 = std::chrono::steady_clock::now();
    if (with_kinematics) {
      // the reference of the recorded run: the initial pose, held
      ref[0].q_ic = seq[0].q[0];
      ref[1].q_ic = seq[0].q[1];
      (void)builder.build(model(), r.q, r.qd, ref, true, in);
      in.rel.T_rel_ref = r.in.rel.T_rel_ref;
      for (int a = 0; a < kArms; ++a) {
        in.arm[static_cast<std::size_t>(a)].cs = r.in.arm[static_cast<std::size_t>(a)].cs;
        in.arm[static_cast<std::size_t>(a)].hard = r.in.arm[static_cast<std::size_t>(a)].hard;
        in.arm[static_cast<std::size_t>(a)].qd_ev = r.in.arm[static_cast<std::size_t>(a)].qd_ev;
      }
      law.step(in, kDt, out);
    } else {
      law.step(r.in, kDt, out);
    }
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(out.qd_ref[0].data());
    if (times_ns.size() < times_ns.capacity())
      times_ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
    not_optimal += out.status == QpStatus::kOptimal ? 0 : 1;
    relaxed += out.relaxation > 0 ? 1 : 0;
    iterations += out.iterations;
    max_iterations = std::max(max_iterations, out.iterations);
    ++steps;
  }
  std::sort(times_ns.begin(), times_ns.end());
  const auto pct = [&](double p) {
    if (times_ns.empty()) return 0.0;
    const auto i = static_cast<std::size_t>(p * static_cast<double>(times_ns.size() - 1));
    return times_ns[i] * 1e-3;
  };
  state.counters["median_us"] = pct(0.5);
  state.counters["p99_us"] = pct(0.99);
  state.counters["max_us"] = pct(1.0);
  state.counters["iter_mean"] =
      steps > 0 ? static_cast<double>(iterations) / static_cast<double>(steps) : 0.0;
  state.counters["iter_max"] = max_iterations;
  state.counters["not_optimal"] = static_cast<double>(not_optimal);
  state.counters["relaxed"] = static_cast<double>(relaxed);
  state.counters["n_eq_last"] = out.n_eq;
}

void BM_QpLawDualArm612Warm(benchmark::State& s) {
  run(s, QpOrder::kSecondOrder, true, false);
}
void BM_QpLawDualArm612Cold(benchmark::State& s) {
  run(s, QpOrder::kSecondOrder, false, false);
}
void BM_QpLawLeaderFollower610Warm(benchmark::State& s) {
  run(s, QpOrder::kFirstOrder, true, false);
}
void BM_QpLawDualArm612WithKinematicsWarm(benchmark::State& s) {
  run(s, QpOrder::kSecondOrder, true, true);
}

}  // namespace

BENCHMARK(BM_QpLawDualArm612Warm)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_QpLawDualArm612Cold)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_QpLawLeaderFollower610Warm)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_QpLawDualArm612WithKinematicsWarm)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
