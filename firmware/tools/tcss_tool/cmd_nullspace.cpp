// tcss-tool nullspace: Σ_cs, J_cs and N_cs of eqs. (5.1)-(5.4) and the projected evasive
// velocities of eq. (5.5). Formats: docs/control-core.md.
#include <string>

#include "control/nullspace_law.hpp"
#include "json_input.hpp"

namespace {

using tcss::tool::InputError;
using tcss::tool::Json;

constexpr int kMax = 16;
using Projector = tcss::control::ProjectorT<kMax, kMax>;

Json matrix_json(const Eigen::Ref<const Eigen::MatrixXd>& m) {
  Json rows = Json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    Json row = Json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j)
      row.push_back(m(i, j));
    rows.push_back(row);
  }
  return rows;
}

void run_nullspace(const Json& in, Json& out) {
  const auto J = tcss::tool::matrix(tcss::tool::field(in, "J"), "J");
  if (J.empty() || J.front().empty()) throw InputError("J must have at least one row and column");
  const std::size_t rows = J.size();
  const std::size_t n = J.front().size();
  if (rows > kMax || n > kMax) {
    throw InputError("J may have at most " + std::to_string(kMax) + " rows and columns");
  }
  const auto cs_in = tcss::tool::numbers(tcss::tool::field(in, "cs"), "cs", rows);
  const auto qdot = tcss::tool::numbers(tcss::tool::field(in, "qdot_ev"), "qdot_ev", n);
  std::uint8_t cs[kMax] = {};
  for (std::size_t i = 0; i < rows; ++i) {
    if (cs_in[i] != 0.0 && cs_in[i] != 1.0) {
      throw InputError("cs[" + std::to_string(i) + "] must be 0 (relaxed) or 1 (enforced)");
    }
    cs[i] = cs_in[i] == 1.0 ? 1 : 0;
  }
  tcss::control::DampingParams damping;
  if (auto it = in.find("damping"); it != in.end()) {
    damping.epsilon = tcss::tool::number(tcss::tool::field(*it, "epsilon"), "damping.epsilon");
    damping.lambda_max =
        tcss::tool::number(tcss::tool::field(*it, "lambda_max"), "damping.lambda_max");
    if (!damping.valid()) {
      throw InputError("damping needs epsilon > 0 and lambda_max >= 0");
    }
  }
  Projector::Jac Jm(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < rows; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      Jm(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = J[i][j];
    }
  }
  Projector p;
  p.compute(Jm, cs, damping);
  Eigen::VectorXd q(static_cast<Eigen::Index>(n));
  for (std::size_t j = 0; j < n; ++j)
    q[static_cast<Eigen::Index>(j)] = qdot[j];
  const Eigen::VectorXd proj = p.N_cs() * q;
  Json qj = Json::array();
  for (Eigen::Index j = 0; j < proj.size(); ++j)
    qj.push_back(proj[j]);
  out = Json{{"N", matrix_json(p.N_cs())},
             {"qdot_ev_cs", qj},
             {"J_cs", matrix_json(p.J_cs())},
             {"J_cs_pinv", matrix_json(p.J_cs_pinv())},
             {"n_c", p.info().n_c},
             {"rank", p.info().rank},
             {"sigma_min", p.info().sigma_min},
             {"lambda2", p.info().lambda2}};
}

const bool registered = tcss::tool::register_command(
    "nullspace", "null-space projector of the enforced constraints (eqs. 5.1-5.5)", &run_nullspace);

}  // namespace
