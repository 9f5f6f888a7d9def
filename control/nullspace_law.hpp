// Set-point law of thesis chapter 5: the selection Σ_cs, J_cs and null-space projector N_cs of
// eqs. (5.1)-(5.4), the projection of evasive velocities (5.5) and the closed-loop laws
// (5.13)-(5.14) and (5.19)-(5.20) with the return status rs of eq. (5.15). Bounded-size Eigen,
// no heap, no BDCSVD / CompleteOrthogonalDecomposition.
//
// Pseudo-inverse and damping (docs/control-core.md, "Damping rule"): one symmetric eigen
// decomposition J_cs^T J_cs = V diag(σ_i^2) V^T gives both
//   N_cs  = I - Σ_{σ_i > tol} v_i v_i^T                       (exact projector, rank-truncated)
//   J_cs† = Σ_{top n_c} v_i v_i^T J_cs^T / (σ_i^2 + λ^2)      (damped least squares)
// with σ_min the smallest of the n_c largest singular values and
//   λ^2 = 0 if σ_min >= ε,  λ^2 = λ_max^2 (1 - (σ_min/ε)^2) otherwise.
// N_cs stays idempotent with J_cs N_cs = 0 (to tol) at every configuration, so projected evasive
// velocities never disturb enforced constraints; damping only limits the task term near a
// singularity.
#pragma once

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdint>

#include "control/arm_types.hpp"
#include "control/constraints.hpp"

namespace tcss::control {

struct DampingParams {
  double epsilon = 0.04;     ///< ε: damping starts when σ_min < ε
  double lambda_max = 0.04;  ///< λ_max: damping at σ_min = 0
  double rank_tol = 1e-9;    ///< σ <= rank_tol * max(1, σ_max) counts as zero
  [[nodiscard]] bool valid() const noexcept {
    return std::isfinite(epsilon) && std::isfinite(lambda_max) && std::isfinite(rank_tol) &&
           epsilon > 0.0 && lambda_max >= 0.0 && rank_tol > 0.0 && rank_tol < 1e-3;
  }
};

struct ProjectionInfo {
  int n_c = 0;             ///< eq. (5.1): number of enforced constraints
  int rank = 0;            ///< numerical rank of J_cs
  double sigma_min = 0.0;  ///< smallest of the n_c largest singular values of J_cs
  double lambda2 = 0.0;    ///< λ^2 used in J_cs†
};

/// Eqs. (5.1)-(5.4) for a Jacobian of at most MaxRows rows and MaxCols columns. The control path
/// uses ConstraintProjector (7 × 7); the offline tool instantiates larger bounds.
template <int MaxRows, int MaxCols>
class ProjectorT {
 public:
  using Jac = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, MaxRows, MaxCols>;
  using Square = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, MaxCols, MaxCols>;
  using Pinv = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, MaxCols, MaxRows>;
  using ColVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, MaxCols, 1>;
  using RowVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, MaxRows, 1>;

  /// J is rows × cols (rows <= MaxRows, cols <= MaxCols), cs[i] in {0, 1} for each row.
  /// @rt_safe
  void compute(const Jac& J, const std::uint8_t* cs, const DampingParams& p) noexcept {
    const Eigen::Index m = J.rows();
    const Eigen::Index n = J.cols();
    // eqs. (5.1)-(5.3): ci = indices of enforced rows, J_cs = Σ_cs J
    int n_c = 0;
    for (Eigen::Index i = 0; i < m; ++i)
      n_c += cs[i] != 0 ? 1 : 0;
    J_cs_.resize(n_c, n);
    ci_.resize(n_c);
    int k = 0;
    for (Eigen::Index i = 0; i < m; ++i) {
      if (cs[i] != 0) {
        J_cs_.row(k) = J.row(i);
        ci_[k] = static_cast<double>(i);
        ++k;
      }
    }
    info_ = ProjectionInfo{};
    info_.n_c = n_c;
    N_.setIdentity(n, n);
    pinv_.setZero(n, n_c);
    if (n_c == 0 || n == 0) return;

    A_.noalias() = J_cs_.transpose() * J_cs_;
    eig_.compute(A_);  // ascending eigenvalues σ_i^2
    const auto& ev = eig_.eigenvalues();
    const auto& V = eig_.eigenvectors();
    const double s2_max = std::max(ev[n - 1], 0.0);
    const double tol = p.rank_tol * std::max(1.0, std::sqrt(s2_max));
    const double tol2 = tol * tol;
    const Eigen::Index top = std::min<Eigen::Index>(n_c, n);
    const double s2_min = std::max(ev[n - top], 0.0);
    info_.sigma_min = std::sqrt(s2_min);
    const double lambda2 =
        info_.sigma_min >= p.epsilon
            ? 0.0
            : p.lambda_max * p.lambda_max *
                  (1.0 - (info_.sigma_min / p.epsilon) * (info_.sigma_min / p.epsilon));
    info_.lambda2 = lambda2;
    W_.setZero(n, n);
    for (Eigen::Index i = n - top; i < n; ++i) {
      const double s2 = std::max(ev[i], 0.0);
      if (s2 > tol2) {
        ++info_.rank;
        N_.noalias() -= V.col(i) * V.col(i).transpose();  // eq. (5.4), truncated
      }
      if (s2 > tol2 || lambda2 > 0.0) {
        W_.noalias() += V.col(i) * (V.col(i).transpose() / (s2 + lambda2));
      }
    }
    pinv_.noalias() = W_ * J_cs_.transpose();
  }

  [[nodiscard]] const Jac& J_cs() const noexcept { return J_cs_; }
  [[nodiscard]] const Pinv& J_cs_pinv() const noexcept { return pinv_; }
  [[nodiscard]] const Square& N_cs() const noexcept { return N_; }
  [[nodiscard]] const ProjectionInfo& info() const noexcept { return info_; }
  /// ci of section 5.2.1 (row indices of enforced constraints, as doubles).
  [[nodiscard]] const RowVec& ci() const noexcept { return ci_; }

 private:
  Jac J_cs_;
  Pinv pinv_;
  Square N_;
  Square A_;
  Square W_;
  RowVec ci_;
  ProjectionInfo info_{};
  Eigen::SelfAdjointEigenSolver<Square> eig_{MaxCols};
};

using ConstraintProjector = ProjectorT<kTaskDim, kJoints>;

enum class SetPointLaw : std::uint8_t {
  kPassThrough = 0,  ///< eqs. (5.6)-(5.7)
  kEvasion,          ///< eqs. (5.13)-(5.14)
  kReturn,           ///< eqs. (5.19)-(5.20)
  kHold,             ///< invalid input (dt <= 0 or non-finite values): q_ref = q_k, qdot_ref = 0
};

struct SetPointInput {
  JointVec q_k = JointVec::Zero();          ///< joint positions at step k
  JointVec q_ref_ic = JointVec::Zero();     ///< controller position reference
  JointVec qdot_ref_ic = JointVec::Zero();  ///< controller velocity reference
  TaskVec x_k = TaskVec::Zero();            ///< task coordinates at q_k (eq. 5.24)
  TaskVec x_ic = TaskVec::Zero();           ///< task coordinates at q_ref_ic
  TaskJacobian J = TaskJacobian::Zero();    ///< 7 × 7 task Jacobian at q_k
  CsVector cs{1, 1, 1, 1, 1, 1, 1};         ///< eq. (3.11)
  CoordFlags rs{};                          ///< eq. (5.15), by task coordinate
  TaskVec x_ret = TaskVec::Zero();          ///< return trajectory positions
  TaskVec xdot_ret = TaskVec::Zero();       ///< return trajectory velocities, eq. (5.16)
  JointVec qdot_ev = JointVec::Zero();      ///< evasive velocities, eq. (3.10)
  bool modify = true;                       ///< false: system idle, pass through
};

struct SetPointOutput {
  JointVec q_ref = JointVec::Zero();
  JointVec qdot_ref = JointVec::Zero();
  JointVec qdot_ev_cs = JointVec::Zero();  ///< eq. (5.5)
  SetPointLaw law = SetPointLaw::kPassThrough;
  ProjectionInfo projection{};
};

/// Wraps an angle difference into (-pi, pi].
/// @rt_safe
[[nodiscard]] double wrap_angle(double a) noexcept;

/// The chapter 5 set-point law for one arm.
class NullSpaceLaw {
 public:
  /// K is the diagonal of the error gain matrix (1/s, >= 0); false keeps the old parameters.
  [[nodiscard]] bool configure(const TaskVec& K_diag, const DampingParams& damping) noexcept;
  /// One step of length dt_s (> 0). Invalid input (dt_s <= 0 or non-finite, or non-finite
  /// vectors or Jacobian) holds the arm: q_ref = q_k (or q_ref_ic if q_k is not finite),
  /// qdot_ref = 0, law kHold. Orientation and swivel errors (rows 3..6) are wrapped to
  /// (-pi, pi]; they are differences of XYZ Euler angles used as angular errors, as in the thesis,
  /// except on rows 3..5 with a return (rs = 1), where the control stage makes x_ret − x_k the
  /// rotation-vector error the return leaves to correct (docs/control-core.md).
  /// @rt_safe
  void step(const SetPointInput& in, double dt_s, SetPointOutput& out) noexcept;
  [[nodiscard]] const ConstraintProjector& projector() const noexcept { return projector_; }

 private:
  TaskVec K_ = TaskVec::Constant(10.0);
  DampingParams damping_{};
  ConstraintProjector projector_;
  ConstraintProjector::Jac J_full_{kTaskDim, kJoints};
};

}  // namespace tcss::control
