// tcss-sim-boards: the infrared sensor boards of both arms on the sensor bus.
#include <toml++/toml.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "control/robot_model.hpp"
#include "control/work_cell.hpp"
#include "drivers/axes/axes_link.hpp"
#include "hal/clock.hpp"
#include "hal/periodic_timer.hpp"
#include "sim/peer_cli.hpp"
#include "sim/people.hpp"
#include "sim/simulated_boards.hpp"

namespace {

constexpr const char* kExtraHelp =
    "  --axes-bus NAME   axes bus whose feedback (0x090/0x091) gives the arms' joint\n"
    "                    positions (default vcan2; same transport)\n"
    "  --robot PATH      robot model with the spot layout (default config/robot/yumi.toml)\n"
    "  --cell PATH       work cell: fixtures and robot base (default config/cell/default.toml)\n"
    "  --people PATH     people and their paths (docs/people.md; default: nobody)\n"
    "  --scenario PATH   the people of a scenario file (docs/scenarios.md): its [[person]]\n"
    "                    tables or the people file its [scenario] people names; also its\n"
    "                    robot, cell and seed unless --robot, --cell or --seed are given,\n"
    "                    and its [[fault]] tables (boards silent, in the people's clock)\n"
    "  --people-from-s S the people's clock starts at S: at the boards' time t the people\n"
    "                    are where their script has them at t + S (default 0)\n"
    "  --cone            cast each beam as a 5-ray cone (the Sharp's 12 cm spot at 80 cm)\n"
    "                    instead of one ray\n"
    "  --seed N          noise and timing seed (default 1)\n"
    "  --step-ms MS      simulation step (default 2)\n"
    "  --silent-board B  fault injection: board B sends nothing from --silent-from S to\n"
    "  --silent-from S   --silent-to S (seconds after the start; default 0 to forever);\n"
    "  --silent-to S     repeat the three for more boards\n";

struct Silence {
  int board = -1;
  double from_s = 0.0;
  double to_s = 1e9;
};

[[noreturn]] void die(const std::string& msg) {
  std::fprintf(stderr, "tcss-sim-boards: %s\n", msg.c_str());
  std::exit(2);
}

double to_number(const std::string& opt, const char* v) {
  char* end = nullptr;
  const double d = std::strtod(v, &end);
  if (end == v || *end != '\0' || d < 0) die(opt + " needs a non-negative number");
  return d;
}

/// A path of a scenario file, relative to the file's own directory (as the scenario loader).
std::string relative_to(const std::string& file, const std::string& p) {
  if (p.empty() || p[0] == '/') return p;
  const std::size_t slash = file.rfind('/');
  return slash == std::string::npos ? p : file.substr(0, slash + 1) + p;
}

/// What the boards take from a scenario file: its people (inline [[person]] tables, read by
/// the people loader itself, or the named people file) and its robot, cell and seed.
struct ScenarioFault {
  int board = 0;
  double from_s = 0.0, to_s = 0.0;  ///< scenario time
};
struct ScenarioPart {
  std::string robot, cell, people_file;
  bool has_seed = false;
  std::uint64_t seed = 1;
  std::vector<ScenarioFault> faults;  ///< [[fault]] tables: a board silent from_s..to_s
};

std::string at(const std::string& path, const toml::node& n) {
  return path + ":" + std::to_string(n.source().begin.line) + ":" +
         std::to_string(n.source().begin.column) + ": ";
}

tcss::sim::PeopleScript load_scenario_people(const std::string& path, ScenarioPart& part) {
  std::ifstream in(path, std::ios::binary);
  if (!in) die(path + ": cannot open the scenario file; check the path");
  std::ostringstream text;
  text << in.rdbuf();
  toml::table root;
  try {
    root = toml::parse(text.str(), path);
  } catch (const toml::parse_error& e) {
    die(path + ":" + std::to_string(e.source().begin.line) + ":" +
        std::to_string(e.source().begin.column) + ": " + std::string(e.description()));
  }
  const toml::table* sc = root["scenario"].as_table();
  if (sc == nullptr) die(path + ": not a scenario file (no [scenario] table; docs/scenarios.md)");
  const auto str = [&](const char* key) {
    const auto* v = sc->get_as<std::string>(key);
    return v == nullptr ? std::string() : relative_to(path, v->get());
  };
  part.robot = str("robot");
  part.cell = str("cell");
  part.people_file = str("people");
  if (const auto* seed = sc->get_as<std::int64_t>("seed"); seed != nullptr && seed->get() >= 0) {
    part.has_seed = true;
    part.seed = static_cast<std::uint64_t>(seed->get());
  }
  if (const toml::node* n = root.get("fault")) {
    const toml::array* arr = n->as_array();
    if (arr == nullptr || !arr->is_array_of_tables())
      die(at(path, *n) + "'fault' must be written as [[fault]] tables");
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const toml::table& ft = *arr->get(i)->as_table();
      const std::string what = "[[fault]] number " + std::to_string(i + 1);
      const auto* b = ft.get_as<std::int64_t>("board");
      if (b == nullptr || b->get() < 0 || b->get() >= tcss::drivers::ir_board::kMaxBoards)
        die(at(path, ft) + what + " needs a board, 0 to 31");
      const auto num = [&](const char* key) {
        const toml::node* v = ft.get(key);
        if (v == nullptr || !(v->is_integer() || v->is_floating_point()))
          die(at(path, ft) + what + " needs a number " + key + " (seconds)");
        return v->value<double>().value_or(0.0);
      };
      ScenarioFault f{static_cast<int>(b->get()), num("from_s"), num("to_s")};
      if (f.from_s < 0.0 || !(f.to_s > f.from_s))
        die(at(path, ft) + what + " needs 0 <= from_s < to_s (seconds after the start)");
      part.faults.push_back(f);
    }
  }
  tcss::sim::PeopleScript people;
  const tcss::control::ModelLoadResult r =
      part.people_file.empty() ? tcss::sim::load_people_section(text.str(), path, people)
                               : tcss::sim::load_people_file(part.people_file, people);
  if (!r.ok()) die(r.message());
  return people;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace tcss;
  std::string axes_bus = "vcan2", robot_path, cell_path, people_path, scenario_path;
  bool cone = false;
  bool seed_given = false;
  double people_from_s = 0.0;
  std::uint64_t seed = 1;
  double step_ms = 2.0;
  std::vector<Silence> silences;
  const sim::PeerOptions o = sim::parse_peer_options(
      argc, argv, "tcss-sim-boards",
      "Simulated infrared sensor boards: every spot of the robot model's layout measures like\n"
      "a Sharp GP2Y0A21YK (docs/sensor-model.md) against the people, the work cell's fixtures\n"
      "and both arms at their measured joint positions; the boards send reading frames and a\n"
      "status frame every 40 ms on the sensor bus (docs/can-frames.md).",
      "vcan0", kExtraHelp, [&](const std::string& a, const std::function<const char*()>& value) {
        if (a == "--axes-bus") {
          axes_bus = value();
        } else if (a == "--robot") {
          robot_path = value();
        } else if (a == "--cell") {
          cell_path = value();
        } else if (a == "--people") {
          people_path = value();
        } else if (a == "--scenario") {
          scenario_path = value();
        } else if (a == "--people-from-s") {
          people_from_s = to_number(a, value());
        } else if (a == "--cone") {
          cone = true;
        } else if (a == "--seed") {
          seed = static_cast<std::uint64_t>(to_number(a, value()));
          seed_given = true;
        } else if (a == "--step-ms") {
          step_ms = to_number(a, value());
          if (step_ms < 0.5 || step_ms > 20) die("--step-ms must be 0.5..20");
        } else if (a == "--silent-board") {
          const double b = to_number(a, value());
          if (b >= drivers::ir_board::kMaxBoards) die("--silent-board must be 0..31");
          silences.push_back({static_cast<int>(b)});
        } else if (a == "--silent-from" || a == "--silent-to") {
          if (silences.empty()) die(a + " must follow --silent-board");
          (a == "--silent-from" ? silences.back().from_s : silences.back().to_s) =
              to_number(a, value());
        } else {
          return false;
        }
        return true;
      });
  if (!scenario_path.empty() && !people_path.empty()) die("--people and --scenario: give one");
  sim::PeopleScript people;
  if (!scenario_path.empty()) {
    ScenarioPart part;
    people = load_scenario_people(scenario_path, part);
    if (robot_path.empty()) robot_path = part.robot;
    if (cell_path.empty()) cell_path = part.cell;
    if (!seed_given && part.has_seed) seed = part.seed;
    // The scenario's [[fault]] tables are in scenario time, the people's clock: at the boards'
    // time t the scenario is at t + --people-from-s.
    for (const ScenarioFault& f : part.faults) {
      if (f.to_s <= people_from_s) continue;
      silences.push_back(
          {f.board, std::max(0.0, f.from_s - people_from_s), f.to_s - people_from_s});
    }
  }
  if (robot_path.empty()) robot_path = sim::resolve_default_config(control::kDefaultRobotModelPath);
  if (cell_path.empty()) cell_path = sim::resolve_default_config(control::kDefaultWorkCellPath);
  // Init: robot, cell and people; a bad file stops here with file:line and a sentence.
  control::RobotModel model;
  control::ModelLoadResult r = control::load_robot_model_file(robot_path, model);
  if (!r.ok()) die(r.message());
  control::WorkCellConfig cell;
  r = control::load_work_cell_file(cell_path, cell);
  if (!r.ok()) die(r.message());
  control::apply_robot_base(cell.T_world_robot, model);
  if (!people_path.empty()) {
    r = sim::load_people_file(people_path, people);
    if (!r.ok()) die(r.message());
  }
  sim::WorldState world;
  sim::add_cell_fixtures(cell, world);

  std::string err;
  hal::CanBusOptions so;
  so.rx_enabled = false;
  so.error_frames = false;
  auto sensor = hal::open_can_bus(o.transport, o.iface, so, err);
  if (!sensor) die("cannot open the sensor bus '" + o.iface + "': " + err);
  hal::CanBusOptions ao;
  ao.fd = true;
  ao.filter_count = 1;
  ao.filters[0] = {drivers::axes::kFeedbackFilterId, drivers::axes::kFilterMask, false, true};
  auto axes = hal::open_can_bus(o.transport, axes_bus, ao, err);
  if (!axes) die("cannot open the axes bus '" + axes_bus + "': " + err);
  drivers::JointStreamRx feedback(drivers::axes::kFeedbackLeftId, drivers::axes::kFeedbackRightId,
                                  drivers::axes::kFeedbackLeftDataId,
                                  drivers::axes::kFeedbackRightDataId);

  sim::SpotModelParams params;
  params.cone = cone;
  sim::SimulatedBoards boards(model, params, seed);
  sim::install_stop_handlers();
  sim::setup_peer_rt(o, "tcss-sim-boards");
  hal::MonotonicClock clock;
  const auto period_ns = static_cast<std::int64_t>(step_ms * 1e6);
  hal::PeriodicTimer timer(clock, period_ns, period_ns / 2, 3);
  const std::int64_t t0 = clock.now_ns() + static_cast<std::int64_t>(o.start_delay_s * 1e9);
  for (const Silence& s : silences) {
    boards.silence_board(s.board, t0 + static_cast<std::int64_t>(s.from_s * 1e9),
                         t0 + static_cast<std::int64_t>(s.to_s * 1e9));
  }
  timer.start(t0);
  std::array<control::JointVec, control::kArms> q{};
  q[0].setZero();
  q[1].setZero();
  std::uint64_t with_pose = 0, steps = 0;
  while (!sim::g_peer_stop.load()) {
    const hal::TickInfo t = timer.wait_next();
    const double t_s = static_cast<double>(t.t_due_ns - t0) / 1e9;
    if (o.duration_s != 0 && t_s >= o.duration_s) break;
    hal::CanFrame f;
    while (axes->try_receive(f) == hal::IoResult::kOk) {
      if (feedback.owns(f.id)) (void)feedback.on_frame(f);
    }
    feedback.clear_tick();
    const bool pose = feedback.has_latest(0) && feedback.has_latest(1);
    if (pose) {
      for (int a = 0; a < control::kArms; ++a) {
        for (int j = 0; j < control::kJoints; ++j)
          q[static_cast<std::size_t>(a)](j) = feedback.latest(a).q_rad(j);
      }
      ++with_pose;
    }
    boards.set_measuring(pose);
    people.world_at(t_s + people_from_s, world);
    (void)boards.step(t.t_wake_ns, q, world, *sensor);
    ++steps;
  }
  std::printf(
      "tcss-sim-boards: %llu frames sent (%llu send failures), %llu of %llu steps at a measured "
      "pose, %zu people, %s beams\n",
      static_cast<unsigned long long>(boards.frames_sent()),
      static_cast<unsigned long long>(boards.send_failures()),
      static_cast<unsigned long long>(with_pose), static_cast<unsigned long long>(steps),
      people.people.size(), cone ? "cone" : "ray");
  return 0;
}
