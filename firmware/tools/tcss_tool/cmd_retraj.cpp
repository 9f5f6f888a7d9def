// tcss-tool retraj: the time-optimal return trajectory with initial and final velocity of
// thesis section 6.3, sampled every dt. Formats: docs/control-core.md.
#include <cmath>
#include <string>

#include "control/return_trajectory.hpp"
#include "json_input.hpp"

namespace {

using tcss::tool::InputError;
using tcss::tool::Json;

double positive(const Json& in, const char* key) {
  const double x = tcss::tool::number(tcss::tool::field(in, key), key);
  if (!(x > 0.0)) throw InputError(std::string(key) + " must be greater than zero");
  return x;
}

void run_retraj(const Json& in, Json& out) {
  using tcss::tool::field;
  using tcss::tool::number;
  const double p_i = number(field(in, "p_i"), "p_i");
  const double v_i = number(field(in, "v_i"), "v_i");
  const double p_f = number(field(in, "p_f"), "p_f");
  const double v_f = number(field(in, "v_f"), "v_f");
  const double a_max = positive(in, "a_max");
  const double v_max = positive(in, "v_max");
  const double dt = positive(in, "dt");
  if (std::abs(v_f) > v_max) throw InputError("|v_f| must not exceed v_max");
  tcss::control::Profile prof;
  if (tcss::control::plan_time_optimal(p_i, v_i, p_f, v_f, a_max, v_max, prof) !=
      tcss::control::PlanStatus::kOk) {
    throw InputError("the return trajectory could not be planned from these values");
  }
  const double n_steps = std::ceil(prof.duration_s / dt - 1e-9);
  if (!(n_steps <= 1e6)) throw InputError("more than 10^6 samples: choose a larger dt");
  const auto n = static_cast<long>(n_steps);
  Json samples = Json::array();
  for (long k = 0; k <= n; ++k) {
    const double t = std::min(static_cast<double>(k) * dt, prof.duration_s);
    double p = 0.0, v = 0.0, a = 0.0;
    prof.sample(t, p, v, a);
    samples.push_back(Json::array({t, p, v, a}));
  }
  Json phases = Json::array();
  for (int k = 0; k < prof.n_phases; ++k) {
    const auto& ph = prof.phases[static_cast<std::size_t>(k)];
    phases.push_back(Json{{"duration_s", ph.duration_s}, {"a", ph.accel}});
  }
  out = Json{{"profile", tcss::control::to_string(prof.type)},
             {"shape", tcss::control::to_string(prof.shape)},
             {"duration_s", prof.duration_s},
             {"phases", phases},
             {"start_outside_limits", prof.start_outside_bounds},
             {"samples", samples}};
}

const bool registered = tcss::tool::register_command(
    "retraj", "time-optimal return trajectory with initial and final velocity (section 6.3)",
    &run_retraj);

}  // namespace
