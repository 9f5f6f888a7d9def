#include "firmware/skill_limits.hpp"

#include <toml++/toml.h>

#include "control/qp_law.hpp"
#include "control/toml_fields.hpp"

#include <algorithm>
#include <cstdio>

namespace tcss::firmware {

const char* SkillLimits::validate() const noexcept {
  if (count < 0 || count > kMaxSkillLimits) return "at most 8 [[limit]] tables";
  std::array<int, 2> most{0, 0};
  for (int i = 0; i < count; ++i) {
    const SkillLimit& e = entries[static_cast<std::size_t>(i)];
    if (e.skill < 1) return "a limit's skill is the skill's number in the program, 1 or more";
    if (!e.limit.valid())
      return "a limit needs arm 0/1, coordinate 0..6, a finite bound, delta, a_max, v_max > 0";
    int same_skill = 0;
    for (int j = 0; j < count; ++j) {
      const SkillLimit& f = entries[static_cast<std::size_t>(j)];
      if (f.limit.arm != e.limit.arm || f.skill != e.skill) continue;
      ++same_skill;
      if (j < i && f.limit.coordinate == e.limit.coordinate)
        return "two limits on the same coordinate of the same arm and skill";
    }
    auto& m = most[static_cast<std::size_t>(e.limit.arm)];
    m = std::max(m, same_skill);
  }
  if (most[0] + most[1] > control::kMaxUnilateralLimits)
    return "more than 4 limits could be in force at once (both arms' skills together)";
  return "";
}

namespace {

using control::toml_fields::check_keys;
using control::toml_fields::fail;
using control::toml_fields::number;

struct Coordinate {
  const char* name;
  bool linear;
};
constexpr std::array<Coordinate, control::kTaskDim> kCoordinates{{{"x", true},
                                                                  {"y", true},
                                                                  {"z", true},
                                                                  {"rx", false},
                                                                  {"ry", false},
                                                                  {"rz", false},
                                                                  {"swivel", false}}};

SkillLimit parse_limit(const toml::table& t, const std::string& what) {
  check_keys(t,
             {"arm", "skill", "coordinate", "min_m", "max_m", "delta_m", "min_rad", "max_rad",
              "delta_rad", "accel", "speed"},
             what);
  SkillLimit e;
  const toml::node* an = t.get("arm");
  const auto* arm = an != nullptr ? an->as_string() : nullptr;
  if (arm == nullptr || (arm->get() != "left" && arm->get() != "right")) {
    fail(an != nullptr ? an->source() : t.source(), what + " needs arm = \"left\" or \"right\"");
  }
  e.limit.arm = arm->get() == "left" ? 0 : 1;
  const toml::node* sn = t.get("skill");
  const auto* skill = sn != nullptr ? sn->as_integer() : nullptr;
  if (skill == nullptr || skill->get() < 1 || skill->get() > 1000) {
    fail(sn != nullptr ? sn->source() : t.source(),
         what + " needs skill = the skill's number in the arm's program (1 for the first)");
  }
  e.skill = static_cast<int>(skill->get());
  const toml::node* cn = t.get("coordinate");
  const auto* coord = cn != nullptr ? cn->as_string() : nullptr;
  int c = -1;
  for (int i = 0; coord != nullptr && i < control::kTaskDim; ++i) {
    if (coord->get() == kCoordinates[static_cast<std::size_t>(i)].name) c = i;
  }
  if (c < 0) {
    fail(cn != nullptr ? cn->source() : t.source(),
         what + " needs coordinate = \"x\", \"y\", \"z\", \"rx\", \"ry\", \"rz\" or \"swivel\"");
  }
  e.limit.coordinate = c;
  const bool linear = kCoordinates[static_cast<std::size_t>(c)].linear;
  const char* unit = linear ? "_m" : "_rad";
  const std::string min_key = std::string("min") + unit;
  const std::string max_key = std::string("max") + unit;
  const std::string delta_key = std::string("delta") + unit;
  for (const char* k : {"min_m", "max_m", "delta_m", "min_rad", "max_rad", "delta_rad"}) {
    const std::string key(k);
    if (t.get(key) != nullptr && key != min_key && key != max_key && key != delta_key) {
      fail(t.get(key)->source(), what + " coordinate \"" + coord->get() + "\" takes " + min_key +
                                     " or " + max_key + " and " + delta_key + ", not " + key);
    }
  }
  const toml::node* lo = t.get(min_key);
  const toml::node* hi = t.get(max_key);
  if ((lo != nullptr) == (hi != nullptr)) {
    fail(t.source(), what + " needs exactly one of " + min_key +
                         " (the coordinate stays above) or " + max_key + " (it stays below)");
  }
  e.limit.upper = hi != nullptr;
  e.limit.bound = number(hi != nullptr ? *hi : *lo, what + " bound");
  const toml::node* dn = t.get(delta_key);
  if (dn == nullptr) fail(t.source(), what + " needs " + delta_key + " (the threshold δ, > 0)");
  e.limit.threshold = number(*dn, what + " " + delta_key);
  if (!(e.limit.threshold > 0.0) || e.limit.threshold > (linear ? 0.5 : 1.0)) {
    fail(dn->source(), what + " " + delta_key + " must be more than 0 and at most " +
                           (linear ? "0.5 m" : "1 rad"));
  }
  if (const toml::node* n = t.get("accel")) {
    e.limit.a_max = number(*n, what + " accel");
    if (!(e.limit.a_max > 0.0)) fail(n->source(), what + " accel must be more than 0");
  }
  if (const toml::node* n = t.get("speed")) {
    e.limit.v_max = number(*n, what + " speed");
    if (!(e.limit.v_max > 0.0)) fail(n->source(), what + " speed must be more than 0");
  }
  return e;
}

control::ModelLoadResult load(std::string_view text, const std::string& source, bool whole_file,
                              SkillLimits& out) {
  control::ModelLoadResult r;
  r.file = source;
  try {
    toml::table root;
    try {
      root = toml::parse(text, std::string_view(source));
    } catch (const toml::parse_error& e) {
      r.status = control::ModelLoadStatus::kSyntaxError;
      r.line = e.source().begin.line;
      r.column = e.source().begin.column;
      r.sentence = "not valid TOML: " + std::string(e.description());
      return r;
    }
    if (whole_file) check_keys(root, {"limit"}, "the limits file");
    SkillLimits s;
    if (const toml::node* n = root.get("limit")) {
      const toml::array* arr = n->as_array();
      if (arr == nullptr || !arr->is_array_of_tables()) {
        fail(n->source(), "'limit' must be written as [[limit]] tables");
      }
      if (arr->size() > static_cast<std::size_t>(kMaxSkillLimits)) {
        fail(n->source(), "more than " + std::to_string(kMaxSkillLimits) + " [[limit]] tables");
      }
      for (std::size_t i = 0; i < arr->size(); ++i) {
        s.entries[i] =
            parse_limit(*arr->get(i)->as_table(), "[[limit]] number " + std::to_string(i + 1));
        s.count = static_cast<int>(i + 1);
        const char* why = s.validate();
        if (why[0] != '\0')
          fail(arr->get(i)->source(), "[[limit]] number " + std::to_string(i + 1) + ": " + why);
      }
    }
    out = s;
  } catch (const control::toml_fields::FieldError& f) {
    control::toml_fields::to_result(f, r);
  } catch (...) {
    r.status = control::ModelLoadStatus::kInvalid;
    r.sentence = "unexpected failure while reading the limits";
  }
  return r;
}

}  // namespace

control::ModelLoadResult load_skill_limits_string(std::string_view text, const std::string& source,
                                                  SkillLimits& out) {
  return load(text, source, true, out);
}

control::ModelLoadResult load_skill_limits_section(std::string_view text, const std::string& source,
                                                   SkillLimits& out) {
  return load(text, source, false, out);
}

control::ModelLoadResult load_skill_limits_file(const std::string& path, SkillLimits& out) {
  control::ModelLoadResult r;
  std::string text;
  if (!control::toml_fields::read_file(path, "limits file", text, r)) return r;
  return load_skill_limits_string(text, path, out);
}

std::string format_skill_limits(const SkillLimits& limits) {
  std::string out;
  char buf[160];
  for (int i = 0; i < limits.count; ++i) {
    const SkillLimit& e = limits.entries[static_cast<std::size_t>(i)];
    const Coordinate& c = kCoordinates[static_cast<std::size_t>(e.limit.coordinate)];
    const char* unit = c.linear ? "_m" : "_rad";
    std::snprintf(buf, sizeof buf, "[[limit]]\narm = \"%s\"\nskill = %d\ncoordinate = \"%s\"\n",
                  e.limit.arm == 0 ? "left" : "right", e.skill, c.name);
    out += buf;
    std::snprintf(buf, sizeof buf,
                  "%s%s = %.17g\ndelta%s = %.17g\naccel = %.17g\nspeed = %.17g\n\n",
                  e.limit.upper ? "max" : "min", unit, e.limit.bound, unit, e.limit.threshold,
                  e.limit.a_max, e.limit.v_max);
    out += buf;
  }
  return out;
}

}  // namespace tcss::firmware
