#include "scenario/scenario_file.hpp"

#include <toml++/toml.h>

#include "control/toml_fields.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>
#include <vector>

#include "drivers/ir_board/ir_board.hpp"

namespace tcss::scenario {

const char* to_string(ScenarioBus bus) noexcept {
  switch (bus) {
    case ScenarioBus::kMemory:
      return "memory";
    case ScenarioBus::kSim:
      return "sim";
    case ScenarioBus::kSocketCan:
      return "socketcan";
    case ScenarioBus::kAuto:
      return "auto";
  }
  return "?";
}

const char* to_string(ScenarioLaw law) noexcept {
  switch (law) {
    case ScenarioLaw::kQp:
      return "qp";
    case ScenarioLaw::kNullSpace:
      return "nullspace";
    case ScenarioLaw::kOff:
      return "off";
    case ScenarioLaw::kStopOnly:
      return "stop_only";
  }
  return "?";
}

namespace {

using control::toml_fields::check_keys;
using control::toml_fields::check_keys_in;
using control::toml_fields::fail;
using control::toml_fields::number;

std::string text(const toml::node& n, const std::string& what) {
  const auto* s = n.as_string();
  if (s == nullptr || s->get().empty()) fail(n.source(), what + " must be a non-empty string");
  return s->get();
}

std::string resolve(const std::string& base_dir, const std::string& p) {
  const std::filesystem::path path(p);
  if (path.is_absolute() || base_dir.empty()) return p;
  return (std::filesystem::path(base_dir) / path).lexically_normal().string();
}

const toml::node& required(const toml::table& t, const char* key, const std::string& what) {
  const toml::node* n = t.get(key);
  if (n == nullptr) fail(t.source(), what + " needs '" + key + "'");
  return *n;
}

const toml::table& table(const toml::node& n, const char* name) {
  if (!n.is_table()) fail(n.source(), std::string("'") + name + "' must be a [" + name + "] table");
  return *n.as_table();
}

/// [thresholds], [gains] and [protocol], with the keys of ControlTuning::fields(): each gain
/// and watchdog is checked where it stands; the order of the thresholds once their table is
/// read (a partial override against the defaults).
void parse_tuning(const toml::table& root, firmware::ControlTuning& out) {
  firmware::ControlTuning t;
  const firmware::ControlStageConfig defaults;
  for (const std::string name : {"thresholds", "gains", "protocol"}) {
    const toml::node* n = root.get(name);
    if (n == nullptr) continue;
    const toml::table& tt = table(*n, name.c_str());
    std::vector<const char*> keys;
    for (const firmware::TuningField& f : firmware::ControlTuning::fields()) {
      if (f.table == name) keys.push_back(f.key);
    }
    check_keys_in(tt, keys, "[" + name + "]");
    const bool whole_table = name == "thresholds";
    for (const firmware::TuningField& f : firmware::ControlTuning::fields()) {
      const toml::node* v = f.table == name ? tt.get(f.key) : nullptr;
      if (v == nullptr) continue;
      t.*f.member = number(*v, "[" + name + "] " + f.key);
      if (whole_table) continue;
      firmware::ControlStageConfig c = defaults;
      if (const std::string e = t.apply(c); !e.empty()) fail(v->source(), "[" + name + "] " + e);
    }
    if (whole_table) {
      firmware::ControlStageConfig c = defaults;
      if (const std::string e = t.apply(c); !e.empty()) fail(tt.source(), "[" + name + "]: " + e);
    }
  }
  out = t;
}

void parse(const toml::table& root, const std::string& base_dir, Scenario& s) {
  check_keys(root, {"scenario", "person", "fault", "limit", "thresholds", "gains", "protocol"},
             "the scenario file");
  const toml::node* sn = root.get("scenario");
  if (sn == nullptr || !sn->is_table()) {
    fail(sn != nullptr ? sn->source() : root.source(),
         "a scenario file needs a [scenario] table (name, duration_s, robot, cell, tasks, law)");
  }
  const toml::table& t = *sn->as_table();
  check_keys(t, {"name", "duration_s", "robot", "cell", "tasks", "law", "people", "seed", "bus"},
             "[scenario]");
  s.name = text(required(t, "name", "[scenario]"), "[scenario] name");
  for (const char c : s.name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.';
    if (!ok || s.name == "." || s.name == "..") {
      fail(t.get("name")->source(),
           "[scenario] name names the output directory: letters, digits, '_', '-', '.' only");
    }
  }
  const toml::node& dn = required(t, "duration_s", "[scenario]");
  s.duration_s = number(dn, "[scenario] duration_s");
  if (s.duration_s <= 0.0 || s.duration_s > 3600.0) {
    fail(dn.source(), "[scenario] duration_s must be more than 0 and at most 3600 s");
  }
  s.robot_path = resolve(base_dir, text(required(t, "robot", "[scenario]"), "[scenario] robot"));
  s.cell_path = resolve(base_dir, text(required(t, "cell", "[scenario]"), "[scenario] cell"));
  const toml::node& tn = required(t, "tasks", "[scenario]");
  const toml::array* tasks = tn.as_array();
  if (tasks == nullptr || tasks->empty() || tasks->size() > 2) {
    fail(tn.source(), "[scenario] tasks must list one or two task programs (.mod files)");
  }
  for (std::size_t i = 0; i < tasks->size(); ++i)
    s.task_paths.push_back(resolve(base_dir, text(*tasks->get(i), "[scenario] tasks entry")));
  if (const toml::node* bn = t.get("bus")) {
    const std::string bus = text(*bn, "[scenario] bus");
    if (bus == "memory") {
      s.bus = ScenarioBus::kMemory;
    } else if (bus == "sim") {
      s.bus = ScenarioBus::kSim;
    } else if (bus == "socketcan") {
      s.bus = ScenarioBus::kSocketCan;
    } else if (bus == "auto") {
      s.bus = ScenarioBus::kAuto;
    } else {
      fail(bn->source(),
           "[scenario] bus must be \"memory\" (lockstep), \"sim\", \"socketcan\" or \"auto\"");
    }
  }
  if (const toml::node* ln = t.get("law")) {
    const std::string law = text(*ln, "[scenario] law");
    if (law == "qp") {
      s.law = ScenarioLaw::kQp;
    } else if (law == "nullspace") {
      s.law = ScenarioLaw::kNullSpace;
    } else if (law == "off") {
      s.law = ScenarioLaw::kOff;
    } else if (law == "stop_only") {
      s.law = ScenarioLaw::kStopOnly;
    } else {
      fail(ln->source(), "[scenario] law must be \"qp\", \"nullspace\", \"off\" or \"stop_only\"");
    }
  }
  if (const toml::node* n = t.get("seed")) {
    const auto* i = n->as_integer();
    if (i == nullptr || i->get() < 0) fail(n->source(), "[scenario] seed must be an integer >= 0");
    s.seed = static_cast<std::uint64_t>(i->get());
  }
  if (const toml::node* n = t.get("people")) {
    if (root.get("person") != nullptr) {
      fail(n->source(),
           "[scenario] people names a people file, but the file also has [[person]] tables; "
           "use one or the other");
    }
    s.people_path = resolve(base_dir, text(*n, "[scenario] people"));
  }
  if (const toml::node* n = root.get("fault")) {
    const toml::array* arr = n->as_array();
    if (arr == nullptr || !arr->is_array_of_tables()) {
      fail(n->source(), "'fault' must be written as [[fault]] tables");
    }
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const std::string what = "[[fault]] number " + std::to_string(i + 1);
      const toml::table& ft = *arr->get(i)->as_table();
      std::string kind = "silent_board";
      if (const toml::node* kn = ft.get("kind")) {
        kind = text(*kn, what + " kind");
        if (kind != "silent_board" && kind != "drop")
          fail(kn->source(), what + " kind must be \"silent_board\" or \"drop\"");
      }
      if (kind == "drop") {
        check_keys(ft, {"kind", "bus", "from_s", "to_s", "every", "id"}, what);
        FrameDropFault d;
        const toml::node& busn = required(ft, "bus", what);
        const std::string bus = text(busn, what + " bus");
        if (bus == "sensor") {
          d.bus = 0;
        } else if (bus == "controller") {
          d.bus = 1;
        } else if (bus == "axes") {
          d.bus = 2;
        } else {
          fail(busn.source(), what + " bus must be \"sensor\", \"controller\" or \"axes\"");
        }
        d.from_s = number(required(ft, "from_s", what), what + " from_s");
        const toml::node& to = required(ft, "to_s", what);
        d.to_s = number(to, what + " to_s");
        if (d.from_s < 0.0 || !(d.to_s > d.from_s))
          fail(to.source(), what + " needs 0 <= from_s < to_s (seconds after the start)");
        if (const toml::node* en = ft.get("every")) {
          const auto* e = en->as_integer();
          if (e == nullptr || e->get() < 1 || e->get() > 1000000)
            fail(en->source(), what + " every must be an integer from 1 (every frame) up");
          d.every = static_cast<int>(e->get());
        }
        if (const toml::node* idn = ft.get("id")) {
          const auto* id = idn->as_integer();
          if (id == nullptr || id->get() < 0 || id->get() > 0x1FFFFFFF)
            fail(idn->source(), what + " id must be a CAN ID, 0 to 0x1FFFFFFF");
          d.id = id->get();
        }
        s.drops.push_back(d);
        continue;
      }
      check_keys(ft, {"kind", "board", "from_s", "to_s"}, what);
      BoardFault f;
      const toml::node& bn = required(ft, "board", what);
      const auto* b = bn.as_integer();
      if (b == nullptr || b->get() < 0 || b->get() >= drivers::ir_board::kMaxBoards) {
        fail(bn.source(), what + " board must be a sensor board number, 0 to " +
                              std::to_string(drivers::ir_board::kMaxBoards - 1));
      }
      f.board = static_cast<int>(b->get());
      f.from_s = number(required(ft, "from_s", what), what + " from_s");
      const toml::node& to = required(ft, "to_s", what);
      f.to_s = number(to, what + " to_s");
      if (f.from_s < 0.0 || !(f.to_s > f.from_s)) {
        fail(to.source(), what + " needs 0 <= from_s < to_s (seconds after the start)");
      }
      s.faults.push_back(f);
    }
  }
  parse_tuning(root, s.tuning);
}

}  // namespace

control::ModelLoadResult load_scenario_string(std::string_view text_in, const std::string& source,
                                              const std::string& base_dir, Scenario& out) {
  control::ModelLoadResult r;
  r.file = source;
  try {
    toml::table root;
    try {
      root = toml::parse(text_in, std::string_view(source));
    } catch (const toml::parse_error& e) {
      r.status = control::ModelLoadStatus::kSyntaxError;
      r.line = e.source().begin.line;
      r.column = e.source().begin.column;
      r.sentence = "not valid TOML: " + std::string(e.description());
      return r;
    }
    Scenario s;
    s.file = source;
    parse(root, base_dir, s);
    // The people: inline [[person]] tables (same rules as a people file), or a people file.
    const control::ModelLoadResult pr = s.people_path.empty()
                                            ? sim::load_people_section(text_in, source, s.people)
                                            : sim::load_people_file(s.people_path, s.people);
    if (!pr.ok()) return pr;
    // One-sided limits per arm and skill (docs/skill-limits.md).
    const control::ModelLoadResult lr =
        firmware::load_skill_limits_section(text_in, source, s.limits);
    if (!lr.ok()) return lr;
    out = std::move(s);
  } catch (const control::toml_fields::FieldError& f) {
    control::toml_fields::to_result(f, r);
  } catch (...) {
    r.status = control::ModelLoadStatus::kInvalid;
    r.sentence = "unexpected failure while reading the scenario file";
  }
  return r;
}

control::ModelLoadResult load_scenario_file(const std::string& path, Scenario& out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    control::ModelLoadResult r;
    r.status = control::ModelLoadStatus::kFileUnreadable;
    r.file = path;
    r.sentence = "cannot open the scenario file; check the path";
    return r;
  }
  std::ostringstream text_out;
  text_out << in.rdbuf();
  const std::string dir = std::filesystem::path(path).parent_path().string();
  return load_scenario_string(text_out.str(), path, dir.empty() ? "." : dir, out);
}

}  // namespace tcss::scenario
