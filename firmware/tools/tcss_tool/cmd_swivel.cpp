// tcss-tool swivel: the swivel angle of eq. (2.1) from shoulder, elbow and wrist points.
//   in  {"shoulder": [x,y,z], "elbow": [x,y,z], "wrist": [x,y,z]}   (base z axis [0,0,1])
//   out {"swivel": rad, "degenerate": bool}
#include "control/kinematics.hpp"
#include "json_input.hpp"
#include "tool_registry.hpp"

namespace tcss::tool {
namespace {

control::Vec3 point(const Json& in, const char* key) {
  const auto v = numbers(field(in, key), key, 3);
  return {v[0], v[1], v[2]};
}

void run_swivel(const Json& in, Json& out) {
  const control::Vec3 shoulder = point(in, "shoulder");
  const control::Vec3 elbow = point(in, "elbow");
  const control::Vec3 wrist = point(in, "wrist");
  if ((wrist - shoulder).norm() < 1e-12) {
    throw InputError("wrist and shoulder coincide; the swivel angle is undefined");
  }
  const control::SwivelAngle sw =
      control::swivel_angle(shoulder, elbow, wrist, control::Vec3::UnitZ());
  out = Json{{"swivel", sw.sw_rad}, {"degenerate", sw.degenerate}};
}

const bool registered = register_command(
    "swivel", "swivel angle of eq. (2.1) from shoulder, elbow and wrist points", &run_swivel);

}  // namespace
}  // namespace tcss::tool
