// Benchmark of the QP solver on problems shaped like the dual-arm problem (6.12): 14 joint
// velocities of both arms, a diagonal (identity-weighted) Q, 6–13 task equality rows, 28 bound
// rows (lower and upper on every joint) and 4 general inequalities. A slowly varying sequence
// (one problem per 4 ms cycle) is solved cold and warm; each solve is timed so the median and
// p99 are reported as counters together with the iteration counts.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <vector>

#include "control/qp_solver.hpp"

namespace {

using tcss::control::QpSolver;
using tcss::control::QpStatus;
using Solver = QpSolver<14, 14, 64>;
using Problem = Solver::Problem;
using Result = Solver::Result;

constexpr int kN = 14;
constexpr int kIneq = 4;
constexpr int kCycles = 512;

/// A trajectory of kCycles problems: task Jacobian rows, evasive velocity and targets drift
/// slowly, so consecutive cycles share most of their active set.
std::vector<Problem> make_sequence(int meq, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Eigen::MatrixXd J0 = Eigen::MatrixXd::NullaryExpr(meq, kN, [&] { return normal(rng); });
  Eigen::MatrixXd J1 = Eigen::MatrixXd::NullaryExpr(meq, kN, [&] { return normal(rng); });
  Eigen::MatrixXd C0 = Eigen::MatrixXd::NullaryExpr(kIneq, kN, [&] { return normal(rng); });
  Eigen::VectorXd w = Eigen::VectorXd::NullaryExpr(kN, [&] { return 1.0 + 0.2 * uni(rng); });
  Eigen::VectorXd ev0 = Eigen::VectorXd::NullaryExpr(kN, [&] { return 2.0 * normal(rng); });
  Eigen::VectorXd ev1 = Eigen::VectorXd::NullaryExpr(kN, [&] { return 2.0 * normal(rng); });
  Eigen::VectorXd xf0 = Eigen::VectorXd::NullaryExpr(kN, [&] { return 0.6 * uni(rng) - 0.3; });
  std::vector<Problem> seq(kCycles);
  for (int k = 0; k < kCycles; ++k) {
    const double s = std::sin(2.0 * M_PI * k / kCycles);
    const double c = std::cos(2.0 * M_PI * k / kCycles);
    Problem& pr = seq[static_cast<std::size_t>(k)];
    pr.resize(kN, meq, kIneq, true);
    // eq. (6.1): ‖q̇ − q̇_ev‖²_W = ½q̇ᵀ(2W)q̇ − 2(Wq̇_ev)ᵀq̇ + const.
    pr.Q = (2.0 * w).asDiagonal();
    const Eigen::VectorXd ev = c * ev0 + s * ev1;
    pr.f = -2.0 * w.cwiseProduct(ev);
    pr.A = J0 + 0.1 * s * J1;
    const Eigen::VectorXd xf = xf0 * (1.0 + 0.2 * c);
    pr.b = pr.A * xf;
    pr.C = C0;
    pr.d = C0 * xf + Eigen::VectorXd::Constant(kIneq, 0.2);
    pr.lb = Eigen::VectorXd::Constant(kN, -1.0);
    pr.ub = Eigen::VectorXd::Constant(kN, 1.0);
  }
  return seq;
}

void run(benchmark::State& state, bool warm) {
  const int meq = static_cast<int>(state.range(0));
  const std::vector<Problem> seq = make_sequence(meq, 1234 + static_cast<std::uint64_t>(meq));
  static Solver solver;
  static Result r;
  solver.reset_warm_start();
  std::vector<double> times_ns;
  times_ns.reserve(1 << 20);
  long iterations = 0;
  int max_iterations = 0;
  long solves = 0;
  long not_optimal = 0;
  std::size_t k = 0;
  for (auto _ : state) {
    const Problem& pr = seq[k];
    k = (k + 1) % seq.size();
    const auto t0 = std::chrono::steady_clock::now();
    const QpStatus st = solver.solve(pr, r, warm);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(r.x.data());
    if (times_ns.size() < times_ns.capacity()) {
      times_ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
    }
    not_optimal += st == QpStatus::kOptimal ? 0 : 1;
    iterations += r.iterations;
    max_iterations = std::max(max_iterations, r.iterations);
    ++solves;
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
      solves > 0 ? static_cast<double>(iterations) / static_cast<double>(solves) : 0.0;
  state.counters["iter_max"] = max_iterations;
  state.counters["not_optimal"] = static_cast<double>(not_optimal);
  state.counters["active_last"] = r.active_rows;
}

void BM_QpDualArmCold(benchmark::State& state) {
  run(state, false);
}
void BM_QpDualArmWarm(benchmark::State& state) {
  run(state, true);
}

BENCHMARK(BM_QpDualArmCold)->Arg(6)->Arg(10)->Arg(13)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_QpDualArmWarm)->Arg(6)->Arg(10)->Arg(13)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
