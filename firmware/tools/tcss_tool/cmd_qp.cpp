// tcss-tool qp: solve one dense convex QP with the firmware's solver (control/qp_solver.hpp).
//
//   in:  {"Q": [[..]], "f": [..], "A": [[..]], "b": [..], "C": [[..]], "d": [..],
//         "lb": [..], "ub": [..]}                      (A/b, C/d, lb/ub each optional;
//                                                       a null bound entry means unbounded)
//   out: {"status": "optimal"|"infeasible"|"iteration_limit", "x": [..], "objective": ..,
//         "iterations": .., "active_rows": .., "equality_rank": ..,
//         "multipliers": {"eq": [..], "ineq": [..], "lb": [..], "ub": [..]}}
//        x, objective and multipliers are null unless the status is optimal.
//
// tcss-tool qp-batch: {"problems": [<qp input>, ...], "warm_start": false} →
// {"results": [<qp output or {"error": ..}>, ...]}; for tests that compare many instances with
// a reference solver without one process per instance. See docs/qp-solver.md.
#include <cmath>
#include <limits>
#include <string>

#include "control/qp_solver.hpp"
#include "json_input.hpp"
#include "tool_registry.hpp"

namespace tcss::tool {
namespace {

using Solver = control::QpSolver<>;
using Problem = Solver::Problem;
using Result = Solver::Result;

constexpr int kMaxN = Problem::kMaxVars;
constexpr int kMaxEq = Problem::kMaxEqRows;
constexpr int kMaxIneq = Problem::kMaxIneqRows;

std::string count(std::size_t k) {
  return std::to_string(k);
}

/// Reads an optional matrix/vector pair (A, b) or (C, d) with `cols` columns.
template <typename M, typename V>
void read_pair(const Json& in, const char* mat_name, const char* vec_name, std::size_t cols,
               std::size_t max_rows, M& mat, V& vec) {
  const bool has_mat = in.contains(mat_name);
  const bool has_vec = in.contains(vec_name);
  if (has_mat != has_vec) {
    throw InputError(std::string(has_mat ? mat_name : vec_name) + " is given without " +
                     (has_mat ? vec_name : mat_name) + "; give both or neither");
  }
  if (!has_mat) {
    mat.resize(0, static_cast<Eigen::Index>(cols));
    vec.resize(0);
    return;
  }
  const auto rows = matrix(in.at(mat_name), mat_name, 0, 0);
  if (rows.size() > max_rows) {
    throw InputError(std::string(mat_name) + " has " + count(rows.size()) +
                     " rows; tcss-tool qp handles at most " + count(max_rows));
  }
  if (!rows.empty() && rows.front().size() != cols) {
    throw InputError(std::string(mat_name) + " rows must have " + count(cols) +
                     " entries (one per variable), not " + count(rows.front().size()));
  }
  const auto values = numbers(in.at(vec_name), vec_name, 0);
  if (values.size() != rows.size()) {
    throw InputError(std::string(vec_name) + " must have " + count(rows.size()) +
                     " entries (one per row of " + mat_name + "), not " + count(values.size()));
  }
  mat.resize(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(cols));
  vec.resize(static_cast<Eigen::Index>(rows.size()));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    vec(static_cast<Eigen::Index>(i)) = values[i];
    for (std::size_t j = 0; j < cols; ++j) {
      mat(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = rows[i][j];
    }
  }
}

/// Reads an optional bound vector; null entries are ±infinity.
void read_bound(const Json& in, const char* name, std::size_t n, double none, Problem::Vec& out) {
  if (!in.contains(name)) {
    out.resize(0);
    return;
  }
  const Json& v = in.at(name);
  if (!v.is_array()) throw InputError(std::string(name) + " must be an array of numbers");
  if (v.size() != n) {
    throw InputError(std::string(name) + " must have " + count(n) +
                     " entries (one per variable), not " + count(v.size()));
  }
  out.resize(static_cast<Eigen::Index>(n));
  for (std::size_t j = 0; j < n; ++j) {
    out(static_cast<Eigen::Index>(j)) =
        v[j].is_null() ? none : number(v[j], std::string(name) + "[" + count(j) + "]");
  }
}

void read_problem(const Json& in, Problem& pr) {
  if (!in.is_object()) throw InputError("the input must be a JSON object with at least Q and f");
  const auto q_rows = matrix(field(in, "Q"), "Q", 0, 0);
  const std::size_t n = q_rows.size();
  if (n == 0) throw InputError("Q must have at least one row");
  if (n > static_cast<std::size_t>(kMaxN)) {
    throw InputError("Q is " + count(n) + "x" + count(n) + "; tcss-tool qp handles at most " +
                     count(kMaxN) + " variables");
  }
  if (q_rows.front().size() != n) {
    throw InputError("Q must be square: it has " + count(n) + " rows of " +
                     count(q_rows.front().size()) + " entries");
  }
  const auto f = numbers(field(in, "f"), "f", 0);
  if (f.size() != n) {
    throw InputError("f must have " + count(n) + " entries (one per row of Q), not " +
                     count(f.size()));
  }
  pr.Q.resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
  pr.f.resize(static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    pr.f(static_cast<Eigen::Index>(i)) = f[i];
    for (std::size_t j = 0; j < n; ++j) {
      pr.Q(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = q_rows[i][j];
    }
  }
  const double q_max = pr.Q.cwiseAbs().maxCoeff();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const auto a = static_cast<Eigen::Index>(i);
      const auto b = static_cast<Eigen::Index>(j);
      if (std::abs(pr.Q(a, b) - pr.Q(b, a)) > 1e-12 * q_max) {
        throw InputError("Q must be symmetric, but Q[" + count(i) + "][" + count(j) + "] != Q[" +
                         count(j) + "][" + count(i) + "]");
      }
    }
  }
  read_pair(in, "A", "b", n, kMaxEq, pr.A, pr.b);
  read_pair(in, "C", "d", n, kMaxIneq, pr.C, pr.d);
  constexpr double kInf = std::numeric_limits<double>::infinity();
  read_bound(in, "lb", n, -kInf, pr.lb);
  read_bound(in, "ub", n, kInf, pr.ub);
}

Json vector_json(const Eigen::Ref<const Eigen::VectorXd>& v) {
  Json out = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i)
    out.push_back(v(i));
  return out;
}

Json solve_json(const Json& in, Solver& solver, bool warm_start) {
  static Problem pr;
  static Result r;
  read_problem(in, pr);
  const control::QpStatus status = solver.solve(pr, r, warm_start);
  if (status == control::QpStatus::kInvalidInput) {
    throw InputError(
        "Q is not positive definite; tcss-tool qp solves strictly convex problems only");
  }
  Json out;
  out["status"] = control::to_string(status);
  out["iterations"] = r.iterations;
  out["active_rows"] = r.active_rows;
  out["equality_rank"] = r.equality_rank;
  if (status == control::QpStatus::kOptimal) {
    out["x"] = vector_json(r.x);
    out["objective"] = r.objective;
    out["multipliers"] = Json{{"eq", vector_json(r.lambda_eq)},
                              {"ineq", vector_json(r.mu_ineq)},
                              {"lb", vector_json(r.mu_lb)},
                              {"ub", vector_json(r.mu_ub)}};
  } else {
    out["x"] = nullptr;
    out["objective"] = nullptr;
    out["multipliers"] = nullptr;
  }
  return out;
}

void run_qp(const Json& in, Json& out) {
  static Solver solver;
  out = solve_json(in, solver, false);
}

void run_qp_batch(const Json& in, Json& out) {
  static Solver solver;
  const Json& problems = field(in, "problems");
  if (!problems.is_array()) throw InputError("problems must be an array of qp inputs");
  bool warm_start = false;
  if (in.contains("warm_start")) {
    if (!in.at("warm_start").is_boolean()) throw InputError("warm_start must be true or false");
    warm_start = in.at("warm_start").get<bool>();
  }
  Json results = Json::array();
  for (const Json& p : problems) {
    try {
      results.push_back(solve_json(p, solver, warm_start));
    } catch (const InputError& e) {
      results.push_back(Json{{"error", e.what()}});
    }
  }
  out = Json{{"results", std::move(results)}};
}

const bool registered_qp = register_command(
    "qp", "solve one convex QP (min 1/2 x'Qx + f'x, Ax = b, Cx <= d, lb <= x <= ub)", &run_qp);
const bool registered_qp_batch = register_command(
    "qp-batch", "solve {\"problems\": [qp input, ...]} (for solver comparison tests)",
    &run_qp_batch);

}  // namespace
}  // namespace tcss::tool
