// tcss-tool danger: cumulative danger field CDF_i (eq. 3.4), its gradient and the repulsive
// force of eq. (3.7) for links against obstacle points. Formats: docs/control-core.md.
#include <string>

#include "control/danger_field.hpp"
#include "json_input.hpp"

namespace {

using tcss::control::Vec3;
using tcss::tool::InputError;
using tcss::tool::Json;

Vec3 vec3(const Json& v, const std::string& what) {
  const auto x = tcss::tool::numbers(v, what, 3);
  return Vec3(x[0], x[1], x[2]);
}

Json to_json(const Vec3& v) {
  return Json::array({v.x(), v.y(), v.z()});
}

void run_danger(const Json& in, Json& out) {
  const double k1 = tcss::tool::number(tcss::tool::field(in, "k1"), "k1");
  if (k1 < 0.0 || k1 > 1.0) throw InputError("k1 must lie in [0, 1]");
  const Json& links = tcss::tool::field(in, "links");
  if (!links.is_array()) throw InputError("links must be an array of link objects");
  const Json& obs = tcss::tool::field(in, "obstacles");
  if (!obs.is_array()) throw InputError("obstacles must be an array of [x, y, z] points");
  std::vector<Vec3> obstacles;
  for (std::size_t j = 0; j < obs.size(); ++j) {
    obstacles.push_back(vec3(obs[j], "obstacles[" + std::to_string(j) + "]"));
  }
  Json out_links = Json::array();
  for (std::size_t i = 0; i < links.size(); ++i) {
    const std::string name = "links[" + std::to_string(i) + "]";
    const Json& l = links[i];
    if (!l.is_object()) throw InputError(name + " must be an object");
    tcss::control::LinkSegment seg;
    seg.r_start_m = vec3(tcss::tool::field(l, "r_start"), name + ".r_start");
    seg.r_end_m = vec3(tcss::tool::field(l, "r_end"), name + ".r_end");
    seg.v_start_mps = vec3(tcss::tool::field(l, "v_start"), name + ".v_start");
    seg.v_end_mps = vec3(tcss::tool::field(l, "v_end"), name + ".v_end");
    Json cdf = Json::array();
    Json grad = Json::array();
    Json clamped = Json::array();
    for (const Vec3& o : obstacles) {
      const tcss::control::CdfSample s = tcss::control::link_cdf(seg, o, k1);
      cdf.push_back(s.cdf);
      grad.push_back(to_json(s.gradient));
      clamped.push_back(s.clamped);
    }
    tcss::control::LinkForce f;
    tcss::control::link_force(seg, obstacles, k1, f);
    out_links.push_back(Json{{"cdf", cdf},
                             {"gradient", grad},
                             {"force", to_json(f.force)},
                             {"force_sum", to_json(f.force_sum)},
                             {"cdf_max", f.cdf_max},
                             {"argmax", f.argmax},
                             {"clamped", clamped}});
  }
  out = Json{{"links", out_links}, {"min_distance_m", tcss::control::kDangerMinDistance_m}};
}

const bool registered = tcss::tool::register_command(
    "danger", "cumulative danger field, gradient and repulsive force (eqs. 3.3-3.7)", &run_danger);

}  // namespace
