// Dense strictly convex QP solver for the chapter-6 problems (eq. (6.4), (6.10), (6.12)):
//
//   min_x  ½ xᵀQx + fᵀx   s.t.  A x = b,  C x ≤ d,  lb ≤ x ≤ ub.
//
// Equalities are eliminated first by the null-space reduction of section 6.4.1,
// x = A†b + N y with N an orthonormal basis of the null space of A (rank-revealing QR of Aᵀ,
// so redundant equality rows are detected and dropped, inconsistent ones reported
// infeasible). The reduced problem in y, whose inequalities are C and the bounds (folded into
// one list of rows), is solved by the dual active-set method of Goldfarb and Idnani (1983):
// Cholesky of the reduced Hessian once per call, then Givens updates of a QR factorisation of
// the active normals. Warm start re-uses the previous optimal active set. Everything is
// statically sized by the template parameters; solve() does not allocate and does not throw.
// docs/qp-solver.md explains the algorithm, tolerances, statuses and the iteration bound.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <utility>

namespace tcss::control {

namespace qp_detail {
/// Eigen storage option for a bounded matrix (Eigen insists on row-major for 1×N maxima).
constexpr int options(int max_rows, int max_cols, bool row_major = false) {
  if (max_rows == 1 && max_cols != 1) return Eigen::RowMajor;
  if (max_cols == 1 && max_rows != 1) return Eigen::ColMajor;
  return row_major ? Eigen::RowMajor : Eigen::ColMajor;
}
}  // namespace qp_detail

enum class QpStatus : std::uint8_t {
  kOptimal,         ///< x is the minimiser; constraints hold within the documented tolerances
  kInfeasible,      ///< no x satisfies the constraints (x is not meaningful)
  kIterationLimit,  ///< the add/drop step bound was hit; x is NOT a solution, do not use it
  kInvalidInput,    ///< sizes mismatch, NaN, lb > ub is NOT this (infeasible), Q not SPD
};

/// "optimal", "infeasible", "iteration_limit", "invalid_input".
[[nodiscard]] const char* to_string(QpStatus status) noexcept;

struct QpSettings {
  /// Bound on the dual active-set steps (each addition or removal of a row with its step is
  /// one). Hitting it returns kIterationLimit. The warm-start phase before them is bounded by
  /// construction (at most kMaxN factor updates each way) and not counted here.
  int max_iterations = 200;
  /// A row counts as satisfied when its slack is ≥ -feasibility_tol·max(1, |d_i|, ‖c_i‖·‖x‖).
  double feasibility_tol = 1e-12;
  /// An equality row whose pivot is below rank_tol·(largest pivot) is taken as redundant.
  double rank_tol = 1e-10;
  /// A violated row that no step can repair (its normal depends on the active ones with no
  /// multiplier to trade) makes the problem infeasible only if its violation exceeds
  /// infeasibility_tol·(the same scale); smaller ones, the rounding left at degenerate vertices
  /// where more than p rows meet, are accepted and the row is skipped. Skipped rows are checked
  /// again at the end and re-enter if they have grown past this tolerance.
  double infeasibility_tol = 1e-10;
  /// Redundant equality rows must then hold within equality_tol·max(1, ‖b‖∞) or the problem
  /// is reported infeasible.
  double equality_tol = 1e-10;
  /// A new active normal is linearly dependent on the active ones when the part of L⁻¹n
  /// outside their span is below dependence_tol·‖L⁻¹n‖.
  double dependence_tol = 1e-12;
  /// Q must be symmetric within symmetry_tol·max|Q_ij|.
  double symmetry_tol = 1e-12;
  /// Q is positive definite when every Cholesky pivot² ≥ pd_tol·max Q_ii.
  double pd_tol = 1e-12;
  /// Added to Q's diagonal before the solve (0: none). Only for callers with a merely
  /// semi-definite Q who accept the slightly perturbed problem; the objective reported is
  /// always that of the caller's Q.
  double regularisation = 0.0;
  /// Compute λ, the equality rows' multipliers (a solve with the reduction's QR). Callers that
  /// read only x (the QP law) turn it off; λ is then all zero. μ is always computed.
  bool equality_multipliers = true;
};

/// Problem data. Sizes: f has n entries, Q is n×n, A is meq×n with b meq entries (meq may be
/// 0), C is mi×n with d mi entries (mi may be 0), lb and ub have n entries or none; lb may
/// hold -inf and ub +inf for one-sided or free variables.
template <int kMaxN = 14, int kMaxEq = 14, int kMaxIneq = 64>
struct QpProblem {
  static constexpr int kMaxVars = kMaxN;
  static constexpr int kMaxEqRows = kMaxEq;
  static constexpr int kMaxIneqRows = kMaxIneq;
  using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxN, 1>;
  using Hessian = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxN, kMaxN>;
  using EqMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                              qp_detail::options(kMaxEq, kMaxN), kMaxEq, kMaxN>;
  using EqVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxEq, 1>;
  using IneqMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                                qp_detail::options(kMaxIneq, kMaxN), kMaxIneq, kMaxN>;
  using IneqVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxIneq, 1>;

  Hessian Q;
  Vec f;
  EqMat A;
  EqVec b;
  /// Optional structure of A: its first `eq_lead_rows` rows are zero in every column from
  /// `eq_lead_cols` on (the dual-arm problem's leader rows act on the leader's joints only).
  /// With it the reduction factors those rows over the first columns, then the other rows
  /// over what they leave free: two small factorisations instead of one of the whole A (the
  /// same null space and minimiser; another rounding). 0 (the default): no structure. The
  /// solver checks the zeros and ignores a hint that does not hold; it also ignores it when
  /// equality multipliers are asked for (QpSettings::equality_multipliers).
  int eq_lead_rows = 0;
  int eq_lead_cols = 0;
  IneqMat C;
  IneqVec d;
  Vec lb;
  Vec ub;

  /// Sets every size to n variables, meq equalities, mi inequalities, with bounds (±inf) or
  /// without; contents are zero. Does not allocate.
  void resize(int n, int meq, int mi, bool with_bounds) noexcept {
    Q.setZero(n, n);
    f.setZero(n);
    A.setZero(meq, n);
    b.setZero(meq);
    C.setZero(mi, n);
    d.setZero(mi);
    if (with_bounds) {
      lb.setConstant(n, -std::numeric_limits<double>::infinity());
      ub.setConstant(n, std::numeric_limits<double>::infinity());
    } else {
      lb.resize(0);
      ub.resize(0);
    }
  }
};

/// Solution and diagnostics. Multipliers follow the Lagrangian
///   ½xᵀQx + fᵀx + λᵀ(Ax − b) + μᵀ(Cx − d) + μ_ubᵀ(x − ub) + μ_lbᵀ(lb − x),
/// so at the optimum Qx + f + Aᵀλ + Cᵀμ + μ_ub − μ_lb = 0 with μ, μ_lb, μ_ub ≥ 0.
template <int kMaxN = 14, int kMaxEq = 14, int kMaxIneq = 64>
struct QpResult {
  using P = QpProblem<kMaxN, kMaxEq, kMaxIneq>;
  QpStatus status = QpStatus::kInvalidInput;
  typename P::Vec x;
  double objective = 0.0;
  typename P::EqVec lambda_eq;  ///< λ (one per equality row; redundant rows get 0)
  typename P::IneqVec mu_ineq;  ///< μ (one per row of C)
  typename P::Vec mu_lb;        ///< μ_lb (size n when bounds were given)
  typename P::Vec mu_ub;        ///< μ_ub
  int iterations = 0;           ///< dual active-set steps (adds + drops)
  int warm_start_rows = 0;      ///< rows kept from the previous active set (no step needed)
  int active_rows = 0;          ///< inequality/bound rows active at the end
  int equality_rank = 0;        ///< rank of A found by the reduction
};

template <int kMaxN = 14, int kMaxEq = 14, int kMaxIneq = 64>
class QpSolver {
 public:
  using Problem = QpProblem<kMaxN, kMaxEq, kMaxIneq>;
  using Result = QpResult<kMaxN, kMaxEq, kMaxIneq>;
  /// Rows of the reduced inequality list: C plus both bounds of every variable.
  static constexpr int kMaxRows = kMaxIneq + 2 * kMaxN;
  static_assert(kMaxN >= 1 && kMaxEq >= 1 && kMaxIneq >= 1, "sizes must be positive");
  static_assert(kMaxRows <= 32767, "row identities are stored as int16");

  QpSolver() noexcept = default;
  explicit QpSolver(const QpSettings& settings) noexcept : settings_(settings) {}

  [[nodiscard]] const QpSettings& settings() const noexcept { return settings_; }
  void set_settings(const QpSettings& settings) noexcept { settings_ = settings; }

  /// Forget the previous active set: the next solve() starts cold.
  void reset_warm_start() noexcept { warm_count_ = 0; }

  /// Solves `problem` into `result` (result.status is also returned). With `warm_start`, the
  /// active set of the previous kOptimal solve is tried first (same n required); any row of it
  /// that is absent, linearly dependent or has a negative multiplier is dropped again.
  /// @rt_safe
  [[nodiscard]] QpStatus solve(const Problem& problem, Result& result,
                               bool warm_start = true) noexcept;

 private:
  using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxN, 1>;
  using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxN, kMaxN>;
  using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                               qp_detail::options(kMaxRows, kMaxN, true), kMaxRows, kMaxN>;
  using RowVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxRows, 1>;
  using EqT = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                            qp_detail::options(kMaxN, kMaxEq), kMaxN, kMaxEq>;
  using EqVec = typename Problem::EqVec;

  // Stable identities of rows across calls (for warm start): row i of C is i, the lower bound
  // of x_j is kMaxIneq + j, the upper bound kMaxIneq + kMaxN + j.
  static constexpr int kIdLower = kMaxIneq;
  static constexpr int kIdUpper = kMaxIneq + kMaxN;

  /// Sizes, finiteness and symmetry of the problem; `diagonal` is whether Q has no nonzero
  /// entry off its diagonal (found on the same pass).
  [[nodiscard]] bool validate(const Problem& pr, bool& diagonal) const noexcept;
  [[nodiscard]] QpStatus reduce_equalities(const Problem& pr) noexcept;
  /// Householder QR with column pivoting of the n×m matrix in H_ (column-major, columns of
  /// n): R in H_'s upper triangle, reflectors in V_, β, the column order in perm_. Returns
  /// the rank; sets qr_n_ and qr_rank_ for apply_q / apply_qt. A column counts as redundant
  /// below rank_tol·pivot_ref, or below rank_tol·(its own first pivot) when pivot_ref is 0.
  [[nodiscard]] int householder_qr(int n, int m, double pivot_ref = 0.0) noexcept;
  /// householder_qr with the column length n == kN fixed at compile time (kN = 0: any n).
  template <int kN>
  [[nodiscard]] int householder_qr_impl(int n, int m, double pivot_ref) noexcept;
  /// After householder_qr(n, ·) of rank r: the orthonormal null-space basis N = Q_a [0; I]
  /// (n × (n − r)) and the minimum-norm solution Q₁w, R₁₁ᵀw = (Pᵀrhs)₁, of the factored rows.
  template <typename Rhs>
  void null_space_and_solution(int n, int r, const Rhs& rhs, Mat& N, Vec& x) const noexcept;
  /// Whether the problem's eq_lead_rows / eq_lead_cols hint can be used.
  [[nodiscard]] bool lead_block_usable(const Problem& pr) const noexcept;
  void build_rows(const Problem& pr) noexcept;
  [[nodiscard]] bool factor_hessian(const Problem& pr) noexcept;
  /// v ← Q_a v = H_0 ⋯ H_{r−1} v.
  template <typename V>
  void apply_q(V&& v) const noexcept {
    // Columns of 7 or 8 entries (householder_qr): each reflection with its length fixed.
    if constexpr (kMaxN >= 7) {
      if (qr_n_ == 7) return apply_q_fixed<7>(v);
    }
    if constexpr (kMaxN >= 8) {
      if (qr_n_ == 8) return apply_q_fixed<8>(v);
    }
    for (int k = qr_rank_ - 1; k >= 0; --k)
      reflect<0>(k, v);
  }
  /// apply_q for qr_n_ == kN: H_{kN−1}, …, H_0 in that order, those below qr_rank_.
  template <int kN, typename V>
  void apply_q_fixed(V& v) const noexcept {
    [&]<int... kK>(std::integer_sequence<int, kK...>) noexcept {
      ((kN - 1 - kK < qr_rank_ ? reflect<kK + 1>(kN - 1 - kK, v) : void()), ...);
    }
    (std::make_integer_sequence<int, kN>{});
  }
  /// v ← Q_aᵀ v.
  template <typename V>
  void apply_qt(V&& v) const noexcept {
    for (int k = 0; k < qr_rank_; ++k)
      reflect<0>(k, v);
  }
  /// v ← H_k v = v − β_k v_k (v_kᵀ v); v is a contiguous vector of n entries. kLen > 0 is
  /// qr_n_ − k known at compile time (0: computed).
  template <int kLen, typename V>
  void reflect(int k, V& v) const noexcept {
    const double* vk = V_.data() + static_cast<std::ptrdiff_t>(k) * qr_n_ + k;
    double* part = v.data() + k;
    const int len = kLen > 0 ? kLen : qr_n_ - k;
    double dot = 0.0;
    for (int i = 0; i < len; ++i)
      dot += vk[i] * part[i];
    const double f = beta_[static_cast<std::size_t>(k)] * dot;
    for (int i = 0; i < len; ++i)
      part[i] -= f * vk[i];
  }
  /// d_ = Jᵀ n_row; returns whether n_row is independent of the active normals.
  [[nodiscard]] bool project(int row) noexcept;
  void add_active(int row, double u) noexcept;
  void drop_active(int pos) noexcept;
  /// y and u from the active set alone (the equality-constrained minimiser and multipliers).
  void solve_on_active_set() noexcept;
  void warm_start_phase(Result& result) noexcept;
  [[nodiscard]] QpStatus dual_loop(Result& result) noexcept;
  void finish(const Problem& pr, Result& result) noexcept;
  [[nodiscard]] double slack(int row) const noexcept {
    return p_ == 0 ? -rb_(row) : rows_.row(row).dot(y_) - rb_(row);
  }
  [[nodiscard]] double infeasibility_factor() const noexcept {
    return std::max(1.0, settings_.infeasibility_tol / settings_.feasibility_tol);
  }
  [[nodiscard]] double tolerance(int row) const noexcept {
    const double scale = std::max({1.0, std::abs(rb_(row)), row_norm_(row) * y_norm_});
    return settings_.feasibility_tol * scale;
  }

  QpSettings settings_{};
  int n_ = 0;        // variables
  int qr_n_ = 0;     // column length of the last householder_qr (apply_q, apply_qt)
  int qr_rank_ = 0;  // its rank (the reflectors apply_q, apply_qt use)
  int meq_ = 0;      // equality rows given
  int rank_ = 0;
  int p_ = 0;  // reduced variables (n - rank)
  int m_ = 0;  // reduced inequality rows
  bool reduced_ = false;
  bool diagonal_q_ = false;  // Q has no off-diagonal entry (validate)

  // Section 6.4.1 reduction: x = x0 + Z y, x0 = A†b, Z orthonormal null-space basis.
  EqT H_;  // R_a in its upper triangle
  EqT V_;  // Householder vectors v_k in rows k..n−1 of column k
  std::array<double, kMaxN> beta_{};
  std::array<int, kMaxEq> perm_{};
  Mat Z_;
  Vec x0_;
  // The two-stage reduction (eq_lead_rows): the leader rows' null space and solution, then
  // the other rows' over [y_lead; x_rest].
  Mat Z1_;
  Vec x01_;
  Mat Z2_;
  Vec x02_;
  EqVec b2_;
  Vec Qx0_;
  Mat QZ_;

  // Reduced problem: min ½yᵀGy + aᵀy s.t. rows_·y ≥ rb_ (Goldfarb–Idnani sign convention).
  Mat G_;
  Vec a_;
  Eigen::LLT<Mat> llt_;
  RowMat rows_;
  RowVec rb_;
  RowVec row_norm_;
  std::array<std::int16_t, kMaxRows> row_id_{};
  std::array<std::int16_t, kMaxRows> row_of_id_{};
  std::array<bool, kMaxRows> is_active_{};
  std::array<bool, kMaxRows> skipped_{};

  // Goldfarb–Idnani state: J = L⁻ᵀQ_f with L⁻¹N_A = Q_f [R; 0]; active rows and multipliers.
  Mat J_;
  Mat R_;
  std::array<int, kMaxN> active_{};
  std::array<double, kMaxN> u_{};
  int q_ = 0;
  Vec y_;
  Vec y_unc_;
  double y_norm_ = 0.0;
  Vec dvec_;
  Vec z_;
  Vec r_;
  Vec tmp_;
  double dvec_norm_ = 0.0;
  double d2_norm_ = 0.0;
  int iterations_ = 0;

  // Warm start: identities of the last optimal active set.
  std::array<std::int16_t, kMaxN> warm_ids_{};
  int warm_count_ = 0;
  int warm_n_ = -1;
};

// ---- implementation (header-only template; qp_solver.cpp instantiates the firmware size) ----

template <int kMaxN, int kMaxEq, int kMaxIneq>
bool QpSolver<kMaxN, kMaxEq, kMaxIneq>::validate(const Problem& pr, bool& diagonal) const noexcept {
  diagonal = false;
  const Eigen::Index n = pr.f.size();
  if (n < 1 || pr.Q.rows() != n || pr.Q.cols() != n) return false;
  if (pr.A.rows() > 0 && pr.A.cols() != n) return false;
  if (pr.b.size() != pr.A.rows()) return false;
  if (pr.C.rows() > 0 && pr.C.cols() != n) return false;
  if (pr.d.size() != pr.C.rows()) return false;
  if ((pr.lb.size() != 0 && pr.lb.size() != n) || (pr.ub.size() != 0 && pr.ub.size() != n)) {
    return false;
  }
  // x − x is 0 for finite x and NaN for ±inf and NaN; one vectorised pass over each
  // contiguous array (the order of the sum does not matter: it is 0 or NaN).
  const auto finite = [](const double* data, Eigen::Index size) noexcept {
    if (size == 0) return true;
    const Eigen::Map<const Eigen::ArrayXd> a(data, size);
    return (a - a).sum() == 0.0;
  };
  if (!finite(pr.Q.data(), pr.Q.size()) || !finite(pr.f.data(), pr.f.size()) ||
      !finite(pr.A.data(), pr.A.size()) || !finite(pr.b.data(), pr.b.size()) ||
      !finite(pr.C.data(), pr.C.size()) || !finite(pr.d.data(), pr.d.size())) {
    return false;
  }
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (Eigen::Index j = 0; j < pr.lb.size(); ++j) {
    if (std::isnan(pr.lb(j)) || pr.lb(j) == kInf) return false;
  }
  for (Eigen::Index j = 0; j < pr.ub.size(); ++j) {
    if (std::isnan(pr.ub(j)) || pr.ub(j) == -kInf) return false;
  }
  double q_max = 0.0;
  double asym_max = 0.0;
  bool off_diagonal = false;
  for (Eigen::Index j = 0; j < n; ++j) {
    q_max = std::max(q_max, std::abs(pr.Q(j, j)));
    for (Eigen::Index i = j + 1; i < n; ++i) {
      q_max = std::max(q_max, std::abs(pr.Q(i, j)));
      asym_max = std::max(asym_max, std::abs(pr.Q(i, j) - pr.Q(j, i)));
      off_diagonal = off_diagonal || pr.Q(i, j) != 0.0 || pr.Q(j, i) != 0.0;
    }
  }
  diagonal = !off_diagonal;
  return asym_max <= settings_.symmetry_tol * q_max;
}

template <int kMaxN, int kMaxEq, int kMaxIneq>
bool QpSolver<kMaxN, kMaxEq, kMaxIneq>::factor_hessian(const Problem& pr) noexcept {
  // Q must be positive definite (the firmware's Q = diag weights is). Checked on the full Q,
  // then the reduced Hessian G = NᵀQN (section 6.4.1) is factored for the dual method.
  Vec q_diag = pr.Q.diagonal();
  q_diag.array() += settings_.regularisation;
  const double diag_max = q_diag.maxCoeff();
  if (!(diag_max > 0.0)) return false;
  // A diagonal Q (the weighted cost (6.1) of the firmware) is positive definite exactly when
  // its diagonal is; then NᵀQN is a row scaling of N and the full Cholesky is skipped.
  // diagonal_q_ was found by validate().
  if (diagonal_q_ && reduced_) {
    if (!(q_diag.minCoeff() >= settings_.pd_tol * diag_max)) return false;
    // Q_new = NᵀQN, f_new = NᵀQ(A†b) + Nᵀf (section 6.4.1).
    QZ_.noalias() = q_diag.asDiagonal() * Z_;
    Qx0_ = q_diag.cwiseProduct(x0_) + pr.f;
  } else {
    G_ = pr.Q;
    G_.diagonal() = q_diag;
    llt_.compute(G_);
    if (llt_.info() != Eigen::Success) return false;
    const double pivot_min = llt_.matrixLLT().diagonal().minCoeff();
    if (!(pivot_min * pivot_min >= settings_.pd_tol * diag_max)) return false;
    if (!reduced_) {
      a_ = pr.f;
      return true;
    }
    // Q_new = NᵀQN, f_new = NᵀQ(A†b) + Nᵀf (section 6.4.1).
    QZ_.noalias() = G_ * Z_;
    Qx0_.noalias() = G_ * x0_;
    Qx0_ += pr.f;
  }
  G_.resize(p_, p_);
  if (p_ == 0) {
    a_.resize(0);
    return true;
  }
  G_.noalias() = Z_.transpose() * QZ_;
  a_.noalias() = Z_.transpose() * Qx0_;
  llt_.compute(G_);
  if (llt_.info() != Eigen::Success) return false;
  const double g_pivot_min = llt_.matrixLLT().diagonal().minCoeff();
  return g_pivot_min * g_pivot_min >= settings_.pd_tol * G_.diagonal().maxCoeff();
}

template <int kMaxN, int kMaxEq, int kMaxIneq>
int QpSolver<kMaxN, kMaxEq, kMaxIneq>::householder_qr(int n, int m, double pivot_ref) noexcept {
  // The firmware's columns have 7 entries (one arm's joints) or 8 (the dual-arm problem's second
  // stage, docs/qp-solver.md): for those the column length is a compile-time constant and
  // every loop over a column is unrolled. The operations and their order are the same, so is
  // the result, bit for bit.
  if constexpr (kMaxN >= 7) {
    if (n == 7) return householder_qr_impl<7>(n, m, pivot_ref);
  }
  if constexpr (kMaxN >= 8) {
    if (n == 8) return householder_qr_impl<8>(n, m, pivot_ref);
  }
  return householder_qr_impl<0>(n, m, pivot_ref);
}

template <int kMaxN, int kMaxEq, int kMaxIneq>
template <int kN>
int QpSolver<kMaxN, kMaxEq, kMaxIneq>::householder_qr_impl(int n, int m,
                                                           double pivot_ref) noexcept {
  // Rank-revealing QR of Aᵀ by Householder reflections with column pivoting: Aᵀ P = Q_a R_a,
  // Q_a = H_0 ⋯ H_{r−1}, H_k = I − β_k v_k v_kᵀ. The first r columns of Q_a span the row space
  // of A, the remaining ones are the orthonormal null-space basis N of section 6.4.1. It stops
  // once the largest remaining column is below rank_tol·(first pivot): those rows are redundant.
  // (Hand-written: for these sizes Eigen's blocked ColPivHouseholderQR costs several times more.)
  // kN > 0: n == kN, and step k below runs with the column part's length kN − k known.
  qr_n_ = n;
  int rank = 0;
  const int kmax = std::min(n, m);
  V_.resize(n, kmax);
  // Column j of H_ (and of V_) starts at data() + j·n: raw loops, the columns are short.
  double* const h = H_.data();
  double* const vbase = V_.data();
  const auto column = [n](double* base, int j) noexcept {
    return base + static_cast<std::ptrdiff_t>(j) * n;
  };
  // Squared norms of the remaining part (rows k..n−1) of every column, downdated after each
  // reflection (r_kj² leaves the remaining part) and computed again when the downdate has
  // cancelled more than 1e-4 of the last exact value (the pivot choice then stays reliable).
  std::array<double, kMaxEq> norm2{};
  std::array<double, kMaxEq> norm2_exact{};
  for (int j = 0; j < m; ++j) {
    perm_[static_cast<std::size_t>(j)] = j;
    const double* c = column(h, j);
    double s2 = 0.0;
    for (int i = 0; i < (kN > 0 ? kN : n); ++i)
      s2 += c[i] * c[i];
    norm2[static_cast<std::size_t>(j)] = s2;
    norm2_exact[static_cast<std::size_t>(j)] = s2;
  }
  double pivot0 = 0.0;
  // One reflection: step k on the column parts of length kLen (0: n − k at run time). False
  // when the factorisation ends at k (all columns taken, or the rest is redundant).
  const auto step = [&]<int kLen>(int k) noexcept -> bool {
    if (k >= kmax) return false;
    const int len = kLen > 0 ? kLen : n - k;
    int best = k;
    double best_norm2 = -1.0;
    for (int j = k; j < m; ++j) {
      if (norm2[static_cast<std::size_t>(j)] > best_norm2) {
        best_norm2 = norm2[static_cast<std::size_t>(j)];
        best = j;
      }
    }
    if (best != k) {
      std::swap_ranges(column(h, k), column(h, k) + (kN > 0 ? kN : n), column(h, best));
      std::swap(perm_[static_cast<std::size_t>(k)], perm_[static_cast<std::size_t>(best)]);
      std::swap(norm2[static_cast<std::size_t>(k)], norm2[static_cast<std::size_t>(best)]);
      std::swap(norm2_exact[static_cast<std::size_t>(k)],
                norm2_exact[static_cast<std::size_t>(best)]);
    }
    double* x = column(h, k) + k;
    double s2 = 0.0;  // the pivot's norm from its entries, not from the downdate
    for (int i = 0; i < len; ++i)
      s2 += x[i] * x[i];
    const double norm = std::sqrt(s2);
    if (k == 0) pivot0 = pivot_ref > 0.0 ? pivot_ref : norm;
    if (!(norm > settings_.rank_tol * pivot0) || norm == 0.0) return false;
    // v = x − α e_1 with α = −sign(x_0)‖x‖ (no cancellation), β = 2 / vᵀv with
    // vᵀv = 2(‖x‖² − α x_0).
    const double alpha = x[0] > 0.0 ? -norm : norm;
    double* v = column(vbase, k) + k;
    for (int i = 0; i < len; ++i)
      v[i] = x[i];
    v[0] -= alpha;
    const double vtv = 2.0 * (s2 - alpha * x[0]);
    const double beta = vtv > 0.0 ? 2.0 / vtv : 0.0;
    beta_[static_cast<std::size_t>(k)] = beta;
    x[0] = alpha;
    for (int i = 1; i < len; ++i)
      x[i] = 0.0;
    for (int j = k + 1; j < m; ++j) {
      double* c = column(h, j) + k;
      double dot = 0.0;
      for (int i = 0; i < len; ++i)
        dot += v[i] * c[i];
      const double f = beta * dot;
      for (int i = 0; i < len; ++i)
        c[i] -= f * v[i];
      const auto uj = static_cast<std::size_t>(j);
      norm2[uj] -= c[0] * c[0];
      if (!(norm2[uj] > 1e-4 * norm2_exact[uj])) {
        double t = 0.0;
        for (int i = 1; i < len; ++i)
          t += c[i] * c[i];
        norm2[uj] = t;
        norm2_exact[uj] = t;
      }
    }
    ++rank;
    return true;
  };
  if constexpr (kN > 0) {
    // Steps 0..kN−1 in order, each with its own compile-time length; && stops at the first
    // step that ends the factorisation.
    [&]<int... kK>(std::integer_sequence<int, kK...>) noexcept {
      (step.template operator()<kN - kK>(kK) && ...);
    }
    (std::make_integer_sequence<int, kN>{});
  } else {
    for (int k = 0; step.template operator()<0>(k); ++k) {
    }
  }
  qr_rank_ = rank;
  return rank;
}

template <int kMaxN, int kMaxEq, int kMaxIneq>
template <typename Rhs>
void QpSolver<kMaxN, kMaxEq, kMaxIneq>::null_space_and_solution(int n, int r, const Rhs& rhs,
                                                                Mat& N, Vec& x) const noexcept {
  // N = Q_a [0; I]: the reflectors applied to the last n − r unit vectors (Q_a is never
  // formed).
  const int p = n - r;
  N.setZero(n, p);
  for (int j = 0; j < p; ++j) {
    N(r + j, j) = 1.0;
    apply_q(N.col(j));
  }
  // x = A†rhs: the minimum-norm solution Q₁w with R₁₁ᵀw = (Pᵀrhs)₁ (forward substitution).
  x.setZero(n);
  for (int i = 0; i < r; ++i) {
    double w = rhs(perm_[static_cast<std::size_t>(i)]);
    for (int k = 0; k < i; ++k)
      w -= H_(k, i) * x(k);
    x(i) = w / H_(i, i);
  }
  apply_q(x);
}

template <int kMaxN, int kMaxEq, int kMaxIneq>
bool QpSolver<kMaxN, kMaxEq, kMaxIneq>::lead_block_usable(const Problem& pr) const noexcept {
  const int m1 = pr.eq_lead_rows;
  const int n1 = pr.eq_lead_cols;
  if (settings_.equality_multipliers || m1 <= 0 || m1 > meq_ || n1 <= 0 || n1 >= n_) {
    return false;
  }
  return (pr.A.topRightCorner(m1, n_ - n1).array() == 0.0).all();
}

template <int kMaxN, int kMaxEq, int kMaxIneq>
QpStatus QpSolver<kMaxN, kMaxEq, kMaxIneq>::reduce_equalities(const Problem& pr) noexcept {
  rank_ = 0;
  reduced_ = meq_ > 0;
  p_ = n_;
  if (!reduced_) return QpStatus::kOptimal;
  // Rank-revealing QR of Aᵀ (householder_qr): the first r columns of Q_a span the row space of
  // A, the remaining ones are the orthonormal null-space basis N of section 6.4.1; x0 = A†b.
  if (!lead_block_usable(pr)) {
    H_ = pr.A.transpose();
    rank_ = householder_qr(n_, meq_);
    p_ = n_ - rank_;
    null_space_and_solution(n_, rank_, pr.b, Z_, x0_);
  } else {
    // Two stages. The leader rows A₁ act on x₁ (the first n₁ variables) only:
    // x₁ = x₀₁ + N₁y₁. The other rows [A₂₁ A₂₂] then read A₂₁N₁y₁ + A₂₂x₂ = b₂ − A₂₁x₀₁ over
    // u = [y₁; x₂]: u = u₀ + N₂y. Together x = x₀ + Ny with N = diag(N₁, I) N₂ (orthonormal
    // as both factors are) and x₀ = [x₀₁; 0] + diag(N₁, I) u₀.
    // Both stages test the rank against the largest row of the whole A, the first pivot of
    // the one-stage QR: a lower row that depends on the leader rows leaves a column of
    // rounding size after the first stage and must count as redundant there too.
    const int m1 = pr.eq_lead_rows;
    const int n1 = pr.eq_lead_cols;
    const int m2 = meq_ - m1;
    const int n2 = n_ - n1;
    const double pivot_ref = std::sqrt(pr.A.rowwise().squaredNorm().maxCoeff());
    H_ = pr.A.topLeftCorner(m1, n1).transpose();
    const int r1 = householder_qr(n1, m1, pivot_ref);
    const int p1 = n1 - r1;
    null_space_and_solution(n1, r1, pr.b.head(m1), Z1_, x01_);
    const int nu = p1 + n2;
    H_.resize(nu, m2);
    b2_.resize(m2);
    for (int i = 0; i < m2; ++i) {
      const auto a21 = pr.A.row(m1 + i).head(n1);
      if (p1 > 0) H_.col(i).head(p1).noalias() = (a21 * Z1_).transpose();
      H_.col(i).tail(n2) = pr.A.row(m1 + i).tail(n2).transpose();
      b2_(i) = pr.b(m1 + i) - a21.dot(x01_);
    }
    int r2 = 0;
    if (m2 > 0) {
      r2 = householder_qr(nu, m2, pivot_ref);
    } else {
      qr_n_ = nu;
      qr_rank_ = 0;
    }
    null_space_and_solution(nu, r2, b2_, Z2_, x02_);
    rank_ = r1 + r2;
    p_ = n_ - rank_;
    Z_.resize(n_, p_);
    x0_.resize(n_);
    if (p1 > 0) {
      Z_.topRows(n1).noalias() = Z1_ * Z2_.topRows(p1);
      x0_.head(n1) = x01_;
      x0_.head(n1).noalias() += Z1_ * x02_.head(p1);
    } else {
      Z_.topRows(n1).setZero();
      x0_.head(n1) = x01_;
    }
    Z_.bottomRows(n2) = Z2_.bottomRows(n2);
    x0_.tail(n2) = x02_.tail(n2);
  }
  // Redundant rows must agree with the independent ones.
  double worst = 0.0;
  for (int i = 0; i < meq_; ++i) {
    worst = std::max(worst, std::abs(pr.A.row(i).dot(x0_) - pr.b(i)));
  }
  const double b_max = pr.b.size() > 0 ? pr.b.cwiseAbs().maxCoeff() : 0.0;
  if (!(worst <= settings_.equality_tol * std::max(1.0, b_max))) return QpStatus::kInfeasible;
  return QpStatus::kOptimal;
}

template <int kMaxN, int kMaxEq, int kMaxIneq>
void QpSolver<kMaxN, kMaxEq, kMaxIneq>::build_rows(const Problem& pr) noexcept {
  // Every inequality in Goldfarb–Idnani form n_iᵀy ≥ b_i over the reduced variables y.
  const int mi = static_cast<int>(pr.C.rows());
  int count = 0;
  for (int i = 0; i < mi; ++i)
    ++count;
  for (Eigen::Index j = 0; j < pr.lb.size(); ++j)
    count += std::isfinite(pr.lb(j)) ? 1 : 0;
  for (Eigen::Index j = 0; j < pr.ub.size(); ++j)
    count += std::isfinite(pr.ub(j)) ? 1 : 0;
  m_ = count;
  rows_.resize(m_, p_);
  rb_.resize(m_);
  row_norm_.resize(m_);
  row_of_id_.fill(-1);
  int k = 0;
  // C x ≤ d  →  −C N y ≥ −(d − C x0).
  for (int i = 0; i < mi; ++i, ++k) {
    if (reduced_) {
      if (p_ > 0) rows_.row(k).noalias() = -(pr.C.row(i) * Z_);
      rb_(k) = pr.C.row(i).dot(x0_) - pr.d(i);
    } else {
      rows_.row(k) = -pr.C.row(i);
      rb_(k) = -pr.d(i);
    }
    row_id_[k] = static_cast<std::int16_t>(i);
  }
  // x_j ≥ lb_j  →  N_j y ≥ lb_j − x0_j.
  for (int j = 0; j < static_cast<int>(pr.lb.size()); ++j) {
    if (!std::isfinite(pr.lb(j))) continue;
    if (reduced_) {
      if (p_ > 0) rows_.row(k) = Z_.row(j);
      rb_(k) = pr.lb(j) - x0_(j);
    } else {
      rows_.row(k).setZero();
      rows_(k, j) = 1.0;
      rb_(k) = pr.lb(j);
    }
    row_id_[k] = static_cast<std::int16_t>(kIdLower + j);
    ++k;
  }
  // x_j ≤ ub_j  →  −N_j y ≥ x0_j − ub_j.
  for (int j = 0; j < static_cast<int>(pr.ub.size()); ++j) {
    if (!std::isfinite(pr.ub(j))) continue;
    if (reduced_) {
      if (p_ > 0) rows_.row(k) = -Z_.row(j);
      rb_(k) = x0_(j) - pr.ub(j);
    } else {
      rows_.row(k).setZero();
      rows_(k, j) = -1.0;
      rb_(k) = -pr.ub(j);
    }
    row_id_[k] = static_cast<std::int16_t>(kIdUpper + j);
    ++k;
  }
  for (int i = 0; i < m_; ++i) {
    row_norm_(i) = p_ > 0 ? rows_.row(i).norm() : 0.0;
    row_of_id_[static_cast<std::size_t>(row_id_[i])] = static_cast<std::int16_t>(i);
    is_active_[i] = false;
    skipped_[i] = false;
  }
}

template <int kMaxN, int kMaxEq, int kMaxIneq>
bool QpSolver<kMaxN, kMaxEq, kMaxIneq>::project(int row) noexcept {
  // d = Jᵀn = [d1; d2]; d1 are the coordinates along the active normals, d2 the rest.
  dvec_.noalias() = J_.transpose() * rows_.row(row).transpose();
  dvec_norm_ = dvec_.norm();
  d2_norm_ = dvec_.tail(p_ - q_).norm();
  return dvec_norm_ > 0.0 && d2_norm_ > settings_.dependence_tol * dvec_norm_;
}

template <int kMaxN, int kMaxEq, int kMaxIneq>
void QpSolver<kMaxN, kMaxEq, kMaxIneq>::add_active(int row, double u) noexcept {
  // Givens rotations zero d(q+1..p-1) into d(q); the same rotations applied to J's columns keep
  // Jᵀ N_A = [R; 0]. Precondition: project(row) was the last factorisation call and q < p.
  for (int j = p_ - 1; j > q_; --j) {
    const double a = dvec_(j - 1);
    const double b = dvec_(j);
    if (b == 0.0) continue;
    const double h = std::hypot(a, b);
    const double c = a / h;
    const double s = b / h;
    dvec_(j - 1) = h;
    dvec_(j) = 0.0;
    for (int k = 0; k < p_; ++k) {
      const double t1 = J_(k, j - 1);
      const double t2 = J_(k, j);
      J_(k, j - 1) = c * t1 + s * t2;
      J_(k, j) = -s * t1 + c * t2;
    }
  }
  R_.col(q_).head(q_ + 1) = dvec_.head(q_ + 1);
  active_[static_cast<std::size_t>(q_)] = row;
  u_[static_cast<std::size_t>(q_)] = u;
  is_active_[static_cast<std::size_t>(row)] = true;
  ++q_;
}

template <int kMaxN, int kMaxEq, int kMaxIneq>
void QpSolver<kMaxN, kMaxEq, kMaxIneq>::drop_active(int pos) noexcept {
  // Remove column `pos` of R; Givens rotations on rows (i, i+1) restore the upper triangle and
  // are applied to J's columns i, i+1 as well.
  is_active_[static_cast<std::size_t>(active_[static_cast<std::size_t>(pos)])] = false;
  for (int i = pos; i < q_ - 1; ++i) {
    active_[static_cast<std::size_t>(i)] = active_[static_cast<std::size_t>(i + 1)];
    u_[static_cast<std::size_t>(i)] = u_[static_cast<std::size_t>(i + 1)];
    R_.col(i).head(i + 2) = R_.col(i + 1).head(i + 2);
  }
  --q_;
  for (int i = pos; i < q_; ++i) {
    const double a = R_(i, i);
    const double b = R_(i + 1, i);
    if (b == 0.0) continue;
    const double h = std::hypot(a, b);
    const double c = a / h;
    const double s = b / h;
    R_(i, i) = h;
    R_(i + 1, i) = 0.0;
    for (int k = i + 1; k < q_; ++k) {
      const double t1 = R_(i, k);
      const double t2 = R_(i + 1, k);
      R_(i, k) = c * t1 + s * t2;
      R_(i + 1, k) = -s * t1 + c * t2;
    }
    for (int k = 0; k < p_; ++k) {
      const double t1 = J_(k, i);
      const double t2 = J_(k, i + 1);
      J_(k, i) = c * t1 + s * t2;
      J_(k, i + 1) = -s * t1 + c * t2;
    }
  }
}

template <int kMaxN, int kMaxEq, int kMaxIneq>
void QpSolver<kMaxN, kMaxEq, kMaxIneq>::solve_on_active_set() noexcept {
  // With G⁻¹N_A = J₁R and N_AᵀG⁻¹N_A = RᵀR, the minimiser on the active set is
  //   y = y_unc + J₁R⁻ᵀc,  u = R⁻¹R⁻ᵀc,  c = b_A − N_Aᵀy_unc.
  tmp_.resize(q_);
  for (int j = 0; j < q_; ++j) {
    const int row = active_[static_cast<std::size_t>(j)];
    tmp_(j) = rb_(row) - rows_.row(row).dot(y_unc_);
  }
  R_.topLeftCorner(q_, q_).template triangularView<Eigen::Upper>().transpose().solveInPlace(tmp_);
  y_ = y_unc_;
  y_.noalias() += J_.leftCols(q_) * tmp_;
  R_.topLeftCorner(q_, q_).template triangularView<Eigen::Upper>().solveInPlace(tmp_);
  for (int j = 0; j < q_; ++j)
    u_[static_cast<std::size_t>(j)] = tmp_(j);
}

template <int kMaxN, int kMaxEq, int kMaxIneq>
void QpSolver<kMaxN, kMaxEq, kMaxIneq>::warm_start_phase(Result& result) noexcept {
  // At most kMaxN additions (q < p) and as many removals: bounded without the step counter.
  for (int k = 0; k < warm_count_ && q_ < p_; ++k) {
    const int row = row_of_id_[static_cast<std::size_t>(warm_ids_[static_cast<std::size_t>(k)])];
    if (row < 0 || is_active_[static_cast<std::size_t>(row)]) continue;
    if (!project(row)) continue;
    add_active(row, 0.0);
    ++result.warm_start_rows;
  }
  if (q_ == 0) return;
  // Keep only a dual-feasible subset: the minimiser on the active set with u ≥ 0 is a valid
  // starting pair (x, A) for the dual method.
  for (;;) {
    solve_on_active_set();
    int worst = -1;
    double u_min = 0.0;
    for (int j = 0; j < q_; ++j) {
      if (u_[static_cast<std::size_t>(j)] < u_min) {
        u_min = u_[static_cast<std::size_t>(j)];
        worst = j;
      }
    }
    if (worst < 0) return;
    drop_active(worst);
    --result.warm_start_rows;
  }
}

template <int kMaxN, int kMaxEq, int kMaxIneq>
QpStatus QpSolver<kMaxN, kMaxEq, kMaxIneq>::dual_loop(Result& /*result*/) noexcept {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (;;) {
    // Step 1: the most violated row, by slack over ‖n_i‖.
    y_norm_ = p_ > 0 ? y_.template lpNorm<Eigen::Infinity>() : 0.0;
    int pick = -1;
    double worst = 0.0;
    for (int i = 0; i < m_; ++i) {
      if (is_active_[static_cast<std::size_t>(i)]) continue;
      const double s = slack(i);
      if (s >= -tolerance(i)) continue;
      if (skipped_[static_cast<std::size_t>(i)]) {
        if (s >= -tolerance(i) * infeasibility_factor()) continue;
        skipped_[static_cast<std::size_t>(i)] = false;  // grown past the margin: take it again
      }
      const double v = s / std::max(row_norm_(i), 1e-300);
      if (v < worst) {
        worst = v;
        pick = i;
      }
    }
    if (pick < 0) return QpStatus::kOptimal;
    double u_plus = 0.0;
    // Step 2: primal and dual directions, partial or full step, until `pick` joins the set.
    for (;;) {
      if (iterations_ >= settings_.max_iterations) return QpStatus::kIterationLimit;
      const bool independent = project(pick);
      // z = J₂d₂ (primal direction), r = R⁻¹d₁ (change of the active multipliers).
      if (independent) z_.noalias() = J_.rightCols(p_ - q_) * dvec_.tail(p_ - q_);
      r_ = dvec_.head(q_);
      R_.topLeftCorner(q_, q_).template triangularView<Eigen::Upper>().solveInPlace(r_);
      const double r_tol = q_ > 0 ? 1e-14 * (1.0 + r_.cwiseAbs().maxCoeff()) : 0.0;
      double t1 = kInf;  // largest dual step keeping u ≥ 0
      int drop = -1;
      for (int j = 0; j < q_; ++j) {
        if (r_(j) > r_tol) {
          const double ratio = u_[static_cast<std::size_t>(j)] / r_(j);
          if (ratio < t1) {
            t1 = ratio;
            drop = j;
          }
        }
      }
      const double t2 = independent ? -slack(pick) / (d2_norm_ * d2_norm_) : kInf;
      if (t1 == kInf && t2 == kInf) {
        // No step can repair `pick`: infeasible, unless the violation is only rounding.
        if (slack(pick) < -tolerance(pick) * infeasibility_factor()) return QpStatus::kInfeasible;
        skipped_[static_cast<std::size_t>(pick)] = true;
        break;
      }
      const double t = std::min(t1, t2);
      if (t2 < kInf) y_.noalias() += t * z_;
      for (int j = 0; j < q_; ++j)
        u_[static_cast<std::size_t>(j)] -= t * r_(j);
      u_plus += t;
      ++iterations_;
      if (t2 <= t1) {
        add_active(pick, u_plus);
        break;
      }
      u_[static_cast<std::size_t>(drop)] = 0.0;
      drop_active(drop);
    }
  }
}

template <int kMaxN, int kMaxEq, int kMaxIneq>
void QpSolver<kMaxN, kMaxEq, kMaxIneq>::finish(const Problem& pr, Result& res) noexcept {
  if (reduced_) {
    res.x = x0_;
    if (p_ > 0) res.x.noalias() += Z_ * y_;
  } else {
    res.x = y_;
  }
  // Qx (the diagonal Q of the firmware's cost: a product by the diagonal).
  Vec qx(n_);
  if (diagonal_q_) {
    qx = pr.Q.diagonal().cwiseProduct(res.x);
  } else {
    qx.noalias() = pr.Q * res.x;
  }
  res.objective = 0.5 * res.x.dot(qx) + pr.f.dot(res.x);
  res.mu_ineq.setZero(pr.C.rows());
  res.mu_lb.setZero(pr.lb.size());
  res.mu_ub.setZero(pr.ub.size());
  for (int j = 0; j < q_; ++j) {
    const int id = row_id_[static_cast<std::size_t>(active_[static_cast<std::size_t>(j)])];
    const double u = u_[static_cast<std::size_t>(j)];
    if (id < kIdLower) {
      res.mu_ineq(id) = u;
    } else if (id < kIdUpper) {
      res.mu_lb(id - kIdLower) = u;
    } else {
      res.mu_ub(id - kIdUpper) = u;
    }
  }
  res.active_rows = q_;
  res.equality_rank = rank_;
  res.lambda_eq.setZero(meq_);
  if (rank_ > 0 && settings_.equality_multipliers) {
    // Aᵀλ = g with g = −(Qx + f + Cᵀμ + μ_ub − μ_lb): λ = P [R₁₁⁻¹(Q_aᵀg)₁; 0].
    Vec g = -(qx + pr.f);
    if (pr.C.rows() > 0) g.noalias() -= pr.C.transpose() * res.mu_ineq;
    if (pr.ub.size() > 0) g -= res.mu_ub;
    if (pr.lb.size() > 0) g += res.mu_lb;
    apply_qt(g);
    for (int i = rank_ - 1; i >= 0; --i) {
      double v = g(i);
      for (int k = i + 1; k < rank_; ++k)
        v -= H_(i, k) * g(k);
      g(i) = v / H_(i, i);
    }
    for (int i = 0; i < rank_; ++i)
      res.lambda_eq(perm_[static_cast<std::size_t>(i)]) = g(i);
  }
}

template <int kMaxN, int kMaxEq, int kMaxIneq>
QpStatus QpSolver<kMaxN, kMaxEq, kMaxIneq>::solve(const Problem& pr, Result& res,
                                                  bool warm_start) noexcept {
  res.iterations = 0;
  res.warm_start_rows = 0;
  res.active_rows = 0;
  res.equality_rank = 0;
  res.objective = 0.0;
  iterations_ = 0;
  q_ = 0;
  const auto fail = [&](QpStatus status) noexcept {
    res.status = status;
    res.iterations = iterations_;
    warm_count_ = 0;
    return status;
  };
  if (!validate(pr, diagonal_q_)) {
    res.x.setZero(std::clamp<Eigen::Index>(pr.f.size(), 0, kMaxN));
    return fail(QpStatus::kInvalidInput);
  }
  n_ = static_cast<int>(pr.f.size());
  meq_ = static_cast<int>(pr.A.rows());
  res.x.setZero(n_);
  if (pr.lb.size() > 0 && pr.ub.size() > 0) {
    for (int j = 0; j < n_; ++j) {
      if (pr.lb(j) > pr.ub(j)) return fail(QpStatus::kInfeasible);
    }
  }
  if (reduce_equalities(pr) == QpStatus::kInfeasible) {
    // The Q check still decides between invalid input and infeasibility.
    reduced_ = false;
    p_ = n_;
    return fail(factor_hessian(pr) ? QpStatus::kInfeasible : QpStatus::kInvalidInput);
  }
  if (!factor_hessian(pr)) return fail(QpStatus::kInvalidInput);
  build_rows(pr);
  // Unconstrained minimiser y = −G⁻¹a, J = L⁻ᵀ, no active rows.
  J_.setIdentity(p_, p_);
  R_.setZero(p_, p_);
  y_.resize(p_);
  dvec_.resize(p_);
  z_.setZero(p_);
  if (p_ > 0) {
    y_unc_ = -a_;
    llt_.solveInPlace(y_unc_);
    llt_.matrixU().solveInPlace(J_);
  } else {
    y_unc_.resize(0);
  }
  y_ = y_unc_;
  if (warm_start && warm_n_ == n_) warm_start_phase(res);
  const QpStatus status = dual_loop(res);
  finish(pr, res);
  res.iterations = iterations_;
  res.status = status;
  if (status != QpStatus::kOptimal) {
    warm_count_ = 0;
    return status;
  }
  for (int j = 0; j < q_; ++j) {
    warm_ids_[static_cast<std::size_t>(j)] =
        row_id_[static_cast<std::size_t>(active_[static_cast<std::size_t>(j)])];
  }
  warm_count_ = q_;
  warm_n_ = n_;
  return status;
}

}  // namespace tcss::control
