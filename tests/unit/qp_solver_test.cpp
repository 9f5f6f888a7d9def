// Unit tests of the dense QP solver (control/qp_solver.hpp): analytic problems, KKT on random
// problems, warm start, iteration limit, infeasibility and "no heap in solve()".
#include "control/qp_solver.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include "alloc_counter.hpp"

namespace tcss::control {
namespace {

using Solver = QpSolver<14, 14, 64>;
using Problem = Solver::Problem;
using Result = Solver::Result;
constexpr double kInf = std::numeric_limits<double>::infinity();

/// Largest violation of any constraint by x.
double max_violation(const Problem& pr, const Eigen::VectorXd& x) {
  double v = 0.0;
  if (pr.A.rows() > 0) v = std::max(v, (pr.A * x - pr.b).cwiseAbs().maxCoeff());
  if (pr.C.rows() > 0) v = std::max(v, (pr.C * x - pr.d).maxCoeff());
  for (Eigen::Index j = 0; j < pr.lb.size(); ++j)
    v = std::max(v, pr.lb(j) - x(j));
  for (Eigen::Index j = 0; j < pr.ub.size(); ++j)
    v = std::max(v, x(j) - pr.ub(j));
  return v;
}

/// Largest KKT residual: stationarity, dual feasibility and complementarity.
double kkt_residual(const Problem& pr, const Result& r) {
  const Eigen::VectorXd x = r.x;
  Eigen::VectorXd g = pr.Q * x + pr.f;
  double res = 0.0;
  if (pr.A.rows() > 0) g += pr.A.transpose() * r.lambda_eq;
  if (pr.C.rows() > 0) {
    g += pr.C.transpose() * r.mu_ineq;
    res = std::max(res, (-r.mu_ineq).maxCoeff());
    res = std::max(res, (r.mu_ineq.array() * (pr.C * x - pr.d).array()).abs().maxCoeff());
  }
  for (Eigen::Index j = 0; j < pr.lb.size(); ++j) {
    g(j) -= r.mu_lb(j);
    res = std::max(res, -r.mu_lb(j));
    if (r.mu_lb(j) != 0.0) res = std::max(res, std::abs(r.mu_lb(j) * (x(j) - pr.lb(j))));
  }
  for (Eigen::Index j = 0; j < pr.ub.size(); ++j) {
    g(j) += r.mu_ub(j);
    res = std::max(res, -r.mu_ub(j));
    if (r.mu_ub(j) != 0.0) res = std::max(res, std::abs(r.mu_ub(j) * (pr.ub(j) - x(j))));
  }
  return std::max(res, g.cwiseAbs().maxCoeff());
}

/// A random feasible problem: x_feas inside the bounds and C rows, equalities through x_feas.
void random_problem(std::mt19937_64& rng, int n, int meq, int mi, Problem& pr) {
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  pr.resize(n, meq, mi, true);
  Eigen::MatrixXd M = Eigen::MatrixXd::NullaryExpr(n, n, [&] { return normal(rng); });
  pr.Q = M * M.transpose() / n + Eigen::MatrixXd::Identity(n, n);
  pr.f = Eigen::VectorXd::NullaryExpr(n, [&] { return 3.0 * normal(rng); });
  const Eigen::VectorXd x_feas = Eigen::VectorXd::NullaryExpr(n, [&] { return normal(rng); });
  pr.A = Eigen::MatrixXd::NullaryExpr(meq, n, [&] { return normal(rng); });
  pr.b = pr.A * x_feas;
  pr.C = Eigen::MatrixXd::NullaryExpr(mi, n, [&] { return normal(rng); });
  pr.d = pr.C * x_feas + Eigen::VectorXd::NullaryExpr(mi, [&] { return uni(rng); });
  for (int j = 0; j < n; ++j) {
    pr.lb(j) = x_feas(j) - uni(rng);
    pr.ub(j) = x_feas(j) + uni(rng);
  }
}

TEST(QpSolver, UnconstrainedMinimiserIsMinusQInverseF) {
  // GIVEN min ½(2x² + 4y²) − 2x − 4y with no constraints
  Problem pr;
  pr.resize(2, 0, 0, false);
  pr.Q.diagonal() << 2.0, 4.0;
  pr.f << -2.0, -4.0;
  Solver solver;
  Result r;
  // WHEN solved THEN x = (1, 1), objective −3
  ASSERT_EQ(solver.solve(pr, r), QpStatus::kOptimal);
  EXPECT_NEAR(r.x(0), 1.0, 1e-14);
  EXPECT_NEAR(r.x(1), 1.0, 1e-14);
  EXPECT_NEAR(r.objective, -3.0, 1e-14);
  EXPECT_EQ(r.iterations, 0);
}

TEST(QpSolver, ActiveBoundGivesClampedSolutionAndMultiplier) {
  // GIVEN min ½‖x − (2, −3)‖² with 0 ≤ x ≤ 1
  Problem pr;
  pr.resize(2, 0, 0, true);
  pr.Q.setIdentity();
  pr.f << -2.0, 3.0;
  pr.lb.setZero();
  pr.ub.setOnes();
  Solver solver;
  Result r;
  ASSERT_EQ(solver.solve(pr, r), QpStatus::kOptimal);
  // THEN x = (1, 0); μ_ub0 = 1, μ_lb1 = 3
  EXPECT_NEAR(r.x(0), 1.0, 1e-14);
  EXPECT_NEAR(r.x(1), 0.0, 1e-14);
  EXPECT_NEAR(r.mu_ub(0), 1.0, 1e-14);
  EXPECT_NEAR(r.mu_lb(1), 3.0, 1e-14);
  EXPECT_EQ(r.active_rows, 2);
  EXPECT_LE(kkt_residual(pr, r), 1e-13);
}

TEST(QpSolver, EqualityProjectionOntoPlane) {
  // GIVEN min ½‖x‖² s.t. x0 + x1 + x2 = 3 (the projection of 0 onto the plane)
  Problem pr;
  pr.resize(3, 1, 0, false);
  pr.Q.setIdentity();
  pr.A << 1.0, 1.0, 1.0;
  pr.b << 3.0;
  Solver solver;
  Result r;
  ASSERT_EQ(solver.solve(pr, r), QpStatus::kOptimal);
  // THEN x = (1, 1, 1) and λ = −1
  EXPECT_LE((r.x - Eigen::Vector3d::Ones()).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_NEAR(r.lambda_eq(0), -1.0, 1e-14);
  EXPECT_EQ(r.equality_rank, 1);
}

TEST(QpSolver, GeneralInequalityHalfPlane) {
  // GIVEN min ½‖x − (1, 1)‖² s.t. x0 + x1 ≤ 1  →  x = (½, ½), μ = ½
  Problem pr;
  pr.resize(2, 0, 1, false);
  pr.Q.setIdentity();
  pr.f << -1.0, -1.0;
  pr.C << 1.0, 1.0;
  pr.d << 1.0;
  Solver solver;
  Result r;
  ASSERT_EQ(solver.solve(pr, r), QpStatus::kOptimal);
  EXPECT_NEAR(r.x(0), 0.5, 1e-14);
  EXPECT_NEAR(r.x(1), 0.5, 1e-14);
  EXPECT_NEAR(r.mu_ineq(0), 0.5, 1e-14);
}

TEST(QpSolver, RedundantEqualitiesAreDroppedAndInconsistentOnesInfeasible) {
  // GIVEN x0 + x1 = 2 stated twice (once scaled) and x0 − x1 = 0
  Problem pr;
  pr.resize(3, 3, 0, false);
  pr.Q.setIdentity();
  pr.A << 1, 1, 0, 2, 2, 0, 1, -1, 0;
  pr.b << 2, 4, 0;
  Solver solver;
  Result r;
  ASSERT_EQ(solver.solve(pr, r), QpStatus::kOptimal);
  // THEN rank 2 and x = (1, 1, 0)
  EXPECT_EQ(r.equality_rank, 2);
  EXPECT_LE((r.x - Eigen::Vector3d(1, 1, 0)).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LE(kkt_residual(pr, r), 1e-13);
  // WHEN the scaled copy disagrees THEN infeasible
  pr.b(1) = 4.001;
  EXPECT_EQ(solver.solve(pr, r), QpStatus::kInfeasible);
}

TEST(QpSolver, InfeasibleBoxAndHalfPlaneIsDetected) {
  // GIVEN 0 ≤ x ≤ 1 and x0 + x1 ≥ 3 (written −x0 − x1 ≤ −3)
  Problem pr;
  pr.resize(2, 0, 1, true);
  pr.Q.setIdentity();
  pr.lb.setZero();
  pr.ub.setOnes();
  pr.C << -1.0, -1.0;
  pr.d << -3.0;
  Solver solver;
  Result r;
  EXPECT_EQ(solver.solve(pr, r), QpStatus::kInfeasible);
  // AND lb > ub is infeasible too
  pr.resize(2, 0, 0, true);
  pr.Q.setIdentity();
  pr.lb << 0.0, 2.0;
  pr.ub << 1.0, 1.0;
  EXPECT_EQ(solver.solve(pr, r), QpStatus::kInfeasible);
  // AND equalities pushing x outside the box
  pr.resize(2, 1, 0, true);
  pr.Q.setIdentity();
  pr.A << 1.0, 1.0;
  pr.b << 5.0;
  pr.lb.setZero();
  pr.ub.setOnes();
  EXPECT_EQ(solver.solve(pr, r), QpStatus::kInfeasible);
}

TEST(QpSolver, DegenerateVertexWithMoreTightRowsThanVariables) {
  // GIVEN min ½‖x − (2, 2)‖² with x0 ≤ 1, x1 ≤ 1, x0 + x1 ≤ 2, x0 + 2x1 ≤ 3 (all tight at (1, 1))
  Problem pr;
  pr.resize(2, 0, 2, true);
  pr.Q.setIdentity();
  pr.f << -2.0, -2.0;
  pr.ub << 1.0, 1.0;
  pr.C << 1.0, 1.0, 1.0, 2.0;
  pr.d << 2.0, 3.0;
  Solver solver;
  Result r;
  // THEN optimal at the vertex with consistent multipliers
  ASSERT_EQ(solver.solve(pr, r), QpStatus::kOptimal);
  EXPECT_NEAR(r.x(0), 1.0, 1e-14);
  EXPECT_NEAR(r.x(1), 1.0, 1e-14);
  EXPECT_LE(kkt_residual(pr, r), 1e-13);
  // AND with an equality x0 = x1 on top (one reduced variable, four tight rows)
  pr.resize(2, 1, 2, true);
  pr.Q.setIdentity();
  pr.f << -2.0, -2.0;
  pr.A << 1.0, -1.0;
  pr.b << 0.0;
  pr.ub << 1.0, 1.0;
  pr.C << 1.0, 1.0, 1.0, 2.0;
  pr.d << 2.0, 3.0;
  ASSERT_EQ(solver.solve(pr, r), QpStatus::kOptimal);
  EXPECT_NEAR(r.x(0), 1.0, 1e-14);
  EXPECT_NEAR(r.x(1), 1.0, 1e-14);
  EXPECT_LE(kkt_residual(pr, r), 1e-13);
}

TEST(QpSolver, WarmStartSurvivesAChangeOfProblemShape) {
  // GIVEN a warm solver that last solved a 14-variable problem with many active rows
  std::mt19937_64 rng(31);
  Problem big;
  random_problem(rng, 14, 5, 30, big);
  big.f *= 10.0;
  Solver solver;
  Result r;
  ASSERT_EQ(solver.solve(big, r), QpStatus::kOptimal);
  ASSERT_GT(r.active_rows, 0);
  // WHEN it solves problems with fewer rows or other sizes, warm
  Solver cold;
  Result rc;
  for (int trial = 0; trial < 50; ++trial) {
    Problem pr;
    const int n = trial % 2 == 0 ? 14 : 1 + trial % 13;
    random_problem(rng, n, trial % (n + 1), trial % 7, pr);
    ASSERT_EQ(solver.solve(pr, r, true), QpStatus::kOptimal) << "trial " << trial;
    ASSERT_EQ(cold.solve(pr, rc, false), QpStatus::kOptimal) << "trial " << trial;
    // THEN the answers equal the cold ones
    EXPECT_LE((r.x - rc.x).cwiseAbs().maxCoeff(), 1e-9) << "trial " << trial;
  }
}

TEST(QpSolver, InvalidInputIsReported) {
  Solver solver;
  Result r;
  Problem pr;
  pr.resize(2, 0, 0, false);
  pr.Q << 1.0, 0.0, 0.0, -1.0;  // indefinite
  EXPECT_EQ(solver.solve(pr, r), QpStatus::kInvalidInput);
  pr.Q << 1.0, 0.0, 0.0, 0.0;  // only semi-definite
  EXPECT_EQ(solver.solve(pr, r), QpStatus::kInvalidInput);
  QpSettings reg;
  reg.regularisation = 1e-9;  // documented opt-in for semi-definite Q
  Solver regularised(reg);
  EXPECT_EQ(regularised.solve(pr, r), QpStatus::kOptimal);
  pr.Q << 1.0, 0.5, 0.0, 1.0;  // not symmetric
  EXPECT_EQ(solver.solve(pr, r), QpStatus::kInvalidInput);
  pr.Q.setIdentity();
  pr.f(1) = std::nan("");
  EXPECT_EQ(solver.solve(pr, r), QpStatus::kInvalidInput);
  pr.f.setZero();
  pr.b.resize(1);  // b without A
  EXPECT_EQ(solver.solve(pr, r), QpStatus::kInvalidInput);
}

TEST(QpSolver, RandomProblemsMeetKkt) {
  // GIVEN seeded random feasible problems of every size class
  const std::uint64_t seed = 20260101;
  std::mt19937_64 rng(seed);
  Solver solver;
  Result r;
  Problem pr;
  for (int trial = 0; trial < 2000; ++trial) {
    const int n = 1 + static_cast<int>(rng() % 14);
    const int meq = static_cast<int>(rng() % static_cast<std::uint64_t>(n + 1));
    const int mi = static_cast<int>(rng() % 65);
    random_problem(rng, n, meq, mi, pr);
    // WHEN solved cold THEN optimal, feasible within 1e-9 and KKT within 1e-8
    const QpStatus st = solver.solve(pr, r, false);
    ASSERT_EQ(st, QpStatus::kOptimal) << "seed " << seed << " trial " << trial;
    EXPECT_LE(max_violation(pr, r.x), 1e-9) << "seed " << seed << " trial " << trial;
    EXPECT_LE(kkt_residual(pr, r), 1e-8) << "seed " << seed << " trial " << trial;
  }
}

TEST(QpSolver, DiagonalHessianAndSkippedEqualityMultipliers) {
  // GIVEN seeded random feasible problems with a diagonal Q (the firmware's cost (6.1)) and
  // redundant equality rows
  std::mt19937_64 rng(20261215);
  std::uniform_real_distribution<double> uni(0.5, 2.0);
  Solver with;
  QpSettings no_lambda;
  no_lambda.equality_multipliers = false;
  Solver without(no_lambda);
  Result r;
  Result r2;
  Problem pr;
  int with_rows = 0;
  for (int trial = 0; trial < 1000; ++trial) {
    const int n = 1 + static_cast<int>(rng() % 14);
    const int meq = static_cast<int>(rng() % static_cast<std::uint64_t>(n + 1));
    const int mi = static_cast<int>(rng() % 9);
    random_problem(rng, n, meq, mi, pr);
    const Eigen::VectorXd w = Eigen::VectorXd::NullaryExpr(n, [&] { return uni(rng); });
    pr.Q = w.asDiagonal();
    if (meq >= 2 && trial % 3 == 0) {
      pr.A.row(meq - 1) = 2.0 * pr.A.row(0);  // redundant: the QR must drop it
      pr.b(meq - 1) = 2.0 * pr.b(0);
    }
    // WHEN solved cold with and without the equality multipliers
    ASSERT_EQ(with.solve(pr, r, false), QpStatus::kOptimal) << "trial " << trial;
    ASSERT_EQ(without.solve(pr, r2, false), QpStatus::kOptimal) << "trial " << trial;
    // THEN feasible within 1e-9, KKT within 1e-8 with λ, the same x without λ, and λ zero
    EXPECT_LE(max_violation(pr, r.x), 1e-9) << "trial " << trial;
    EXPECT_LE(kkt_residual(pr, r), 1e-8) << "trial " << trial;
    EXPECT_EQ(r2.x, r.x) << "trial " << trial;
    EXPECT_EQ(r2.lambda_eq.size(), meq);
    EXPECT_TRUE((r2.lambda_eq.array() == 0.0).all()) << "trial " << trial;
    with_rows += meq > 0 ? 1 : 0;
  }
  EXPECT_GT(with_rows, 500);
}

TEST(QpSolver, LeadBlockReductionGivesTheSameMinimiser) {
  // GIVEN seeded random feasible problems whose first equality rows act on the first n1
  // variables only (the dual-arm problem's leader rows), some with a redundant leader row,
  // some with a redundant lower row, and some with a wrong hint (a nonzero in the block)
  std::mt19937_64 rng(20261216);
  std::uniform_real_distribution<double> uni(0.5, 2.0);
  QpSettings no_lambda;
  no_lambda.equality_multipliers = false;
  Solver whole(no_lambda);
  Solver split(no_lambda);
  Result r_whole;
  Result r_split;
  Problem pr;
  int compared = 0;
  int rank_deficient = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const int n = 2 + static_cast<int>(rng() % 13);
    const int n1 = 1 + static_cast<int>(rng() % static_cast<std::uint64_t>(n - 1));
    const int meq = 1 + static_cast<int>(rng() % static_cast<std::uint64_t>(n));
    const int m1 = std::min(meq, 1 + static_cast<int>(rng() % static_cast<std::uint64_t>(n1)));
    const int mi = static_cast<int>(rng() % 9);
    random_problem(rng, n, meq, mi, pr);
    const Eigen::VectorXd w = Eigen::VectorXd::NullaryExpr(n, [&] { return uni(rng); });
    pr.Q = w.asDiagonal();
    // Leader rows through the same feasible point: zero their other columns and fix b.
    // A feasible point: the middle of the box (random_problem's bounds hold a point of all
    // rows; this one is made to satisfy the new rows below).
    const Eigen::VectorXd x_feas = 0.5 * (pr.lb + pr.ub);
    pr.A.topRightCorner(m1, n - n1).setZero();
    if (m1 >= 2 && trial % 5 == 0) pr.A.row(m1 - 1) = -3.0 * pr.A.row(0);
    if (meq - m1 >= 2 && trial % 7 == 0) pr.A.row(meq - 1) = 0.5 * pr.A.row(m1);
    // A lower row that depends on a leader row (zero beyond n1): after the first stage only
    // rounding is left of it, and it must be found redundant as in the one-stage QR.
    if (meq > m1 && trial % 13 == 0) pr.A.row(meq - 1) = 0.7 * pr.A.row(0);
    pr.b = pr.A * x_feas;
    const bool wrong_hint = trial % 11 == 0 && n1 < n;
    if (wrong_hint) pr.A(0, n - 1) = 1.0;  // the hint no longer holds: it must be ignored
    if (wrong_hint) pr.b = pr.A * x_feas;
    // bounds and C rows around the new feasible point
    for (int j = 0; j < n; ++j) {
      pr.lb(j) = std::min(pr.lb(j), x_feas(j) - 0.1);
      pr.ub(j) = std::max(pr.ub(j), x_feas(j) + 0.1);
    }
    if (mi > 0) pr.d = pr.C * x_feas + Eigen::VectorXd::Constant(mi, 0.1);
    // WHEN solved as one block and with the lead-block hint
    pr.eq_lead_rows = 0;
    pr.eq_lead_cols = 0;
    const QpStatus s_whole = whole.solve(pr, r_whole, false);
    pr.eq_lead_rows = m1;
    pr.eq_lead_cols = n1;
    const QpStatus s_split = split.solve(pr, r_split, false);
    // THEN the same status, rank and minimiser (to rounding), feasible
    ASSERT_EQ(s_split, s_whole) << "trial " << trial;
    ASSERT_EQ(s_whole, QpStatus::kOptimal) << "trial " << trial;
    EXPECT_EQ(r_split.equality_rank, r_whole.equality_rank) << "trial " << trial;
    const double scale = std::max(1.0, r_whole.x.cwiseAbs().maxCoeff());
    EXPECT_LE((r_split.x - r_whole.x).cwiseAbs().maxCoeff(), 1e-9 * scale) << "trial " << trial;
    EXPECT_LE(max_violation(pr, r_split.x), 1e-9 * scale) << "trial " << trial;
    if (wrong_hint) {
      EXPECT_EQ(r_split.x, r_whole.x) << "trial " << trial;
    }
    rank_deficient += r_whole.equality_rank < meq ? 1 : 0;
    ++compared;
  }
  EXPECT_EQ(compared, 2000);
  EXPECT_GT(rank_deficient, 100);
}

TEST(QpSolver, WarmStartGivesSameAnswerInFewerIterations) {
  // GIVEN a sequence of slowly varying problems, like consecutive 4 ms cycles
  const std::uint64_t seed = 77;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Problem pr;
  random_problem(rng, 14, 8, 6, pr);
  pr.f *= 4.0;  // push the unconstrained optimum well outside the box: many active rows
  Solver cold;
  Solver warm;
  Result rc;
  Result rw;
  int cold_iterations = 0;
  int warm_iterations = 0;
  for (int k = 0; k < 200; ++k) {
    for (int j = 0; j < 14; ++j)
      pr.f(j) += 0.01 * normal(rng);
    ASSERT_EQ(cold.solve(pr, rc, false), QpStatus::kOptimal) << "seed " << seed << " k " << k;
    ASSERT_EQ(warm.solve(pr, rw, true), QpStatus::kOptimal) << "seed " << seed << " k " << k;
    // THEN the same answer
    EXPECT_LE((rc.x - rw.x).cwiseAbs().maxCoeff(), 1e-9) << "seed " << seed << " k " << k;
    cold_iterations += rc.iterations;
    warm_iterations += rw.iterations;
  }
  // AND fewer active-set steps in total (the warm count includes the re-factorised rows)
  EXPECT_GT(cold_iterations, 0);
  EXPECT_LT(warm_iterations, cold_iterations);
  std::printf("cold %d, warm %d iterations over 200 solves\n", cold_iterations, warm_iterations);
}

TEST(QpSolver, IterationLimitIsReportedAndWarmStartCleared) {
  // GIVEN a problem needing several active-set steps and a bound of 1
  std::mt19937_64 rng(5);
  Problem pr;
  random_problem(rng, 10, 0, 20, pr);
  pr.f *= 10.0;
  Solver reference;
  Result r;
  ASSERT_EQ(reference.solve(pr, r), QpStatus::kOptimal);
  ASSERT_GT(r.iterations, 1);
  QpSettings s;
  s.max_iterations = 1;
  Solver limited(s);
  // WHEN solved THEN kIterationLimit with the step count at the bound
  EXPECT_EQ(limited.solve(pr, r), QpStatus::kIterationLimit);
  EXPECT_EQ(r.status, QpStatus::kIterationLimit);
  EXPECT_EQ(r.iterations, 1);
  // AND with the bound raised it recovers, starting cold
  s.max_iterations = 200;
  limited.set_settings(s);
  EXPECT_EQ(limited.solve(pr, r), QpStatus::kOptimal);
  EXPECT_EQ(r.warm_start_rows, 0);
}

TEST(QpSolver, SolveDoesNotAllocate) {
  // GIVEN a solver and problems built before the measurement
  std::mt19937_64 rng(99);
  static Solver solver;
  static Problem problems[8];
  static Result r;
  for (int i = 0; i < 8; ++i)
    random_problem(rng, 14, i, 4 * i, problems[i]);
  problems[7].lb(0) = problems[7].ub(0) + 1.0;  // one infeasible problem among them
  // WHEN solved many times, warm and cold
  const std::size_t before = test::alloc_count();
#ifdef EIGEN_RUNTIME_NO_MALLOC
  Eigen::internal::set_is_malloc_allowed(false);  // debug builds: Eigen asserts on any malloc
#endif
  int optimal = 0;
  for (int k = 0; k < 400; ++k) {
    optimal += solver.solve(problems[k % 8], r, (k % 3) != 0) == QpStatus::kOptimal ? 1 : 0;
  }
#ifdef EIGEN_RUNTIME_NO_MALLOC
  Eigen::internal::set_is_malloc_allowed(true);
#endif
  const std::size_t after = test::alloc_count();
  // THEN no heap operation happened
  EXPECT_EQ(after - before, 0u);
  EXPECT_GT(optimal, 0);
  // AND the counter itself works
  auto* probe = new int(3);
  EXPECT_GT(test::alloc_count(), after);
  delete probe;
}

TEST(QpSolver, SmallInstantiationWorks) {
  // GIVEN a solver sized for 3 variables, 1 equality and 2 inequalities
  using Small = QpSolver<3, 1, 2>;
  Small solver;
  Small::Problem pr;
  Small::Result r;
  pr.resize(3, 1, 2, true);
  pr.Q.setIdentity();
  pr.f << -1.0, -2.0, -3.0;
  pr.A << 1.0, 0.0, 1.0;
  pr.b << 1.0;
  pr.C << 0.0, 1.0, 0.0, 0.0, 0.0, -1.0;
  pr.d << 1.5, 0.0;
  ASSERT_EQ(solver.solve(pr, r), QpStatus::kOptimal);
  // THEN x = (−0.5, 1.5, 1.5): x1 clamped at 1.5, x2 ≥ 0 inactive
  EXPECT_NEAR(r.x(0), -0.5, 1e-13);
  EXPECT_NEAR(r.x(1), 1.5, 1e-13);
  EXPECT_NEAR(r.x(2), 1.5, 1e-13);
}

}  // namespace
}  // namespace tcss::control
