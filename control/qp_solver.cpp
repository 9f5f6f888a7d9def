#include "control/qp_solver.hpp"

namespace tcss::control {

const char* to_string(QpStatus status) noexcept {
  switch (status) {
    case QpStatus::kOptimal:
      return "optimal";
    case QpStatus::kInfeasible:
      return "infeasible";
    case QpStatus::kIterationLimit:
      return "iteration_limit";
    case QpStatus::kInvalidInput:
      return "invalid_input";
  }
  return "invalid_input";
}

// The firmware's size (two 7-DoF arms, eq. (6.12)) is compiled once here.
template class QpSolver<14, 14, 64>;

}  // namespace tcss::control
