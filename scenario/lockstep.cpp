#include "scenario/lockstep.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <stdexcept>

#include "control/kinematics.hpp"
#include "control/robot_model.hpp"
#include "control/work_cell.hpp"
#include "drivers/controller/controller_link.hpp"
#include "firmware/control_cycle.hpp"
#include "hal/candump_log.hpp"
#include "hal/clock.hpp"
#include "hal/memory_can_bus.hpp"
#include "hal/periodic_timer.hpp"
#include "sim/emulated_axes_computer.hpp"
#include "sim/irc5_can_channels.hpp"
#include "sim/irc5_routed_channels.hpp"
#include "sim/irc5_runtime.hpp"
#include "sim/joint_stream_tx.hpp"
#include "sim/people.hpp"
#include "sim/simulated_boards.hpp"
#include "sim/task_program.hpp"

namespace tcss::scenario {
namespace {

namespace ctl = drivers::controller;
constexpr std::int64_t kPeriodNs = 4'000'000;
constexpr std::int64_t kStartNs = 1'000'000'000;
/// Ticks run after the programs end, so the firmware sees the last answers settle.
constexpr int kSettleTicks = 10;

double tick_s(std::int64_t tick) {
  return static_cast<double>(tick * 4) / 1000.0;
}

const char* csm_name(std::uint8_t s) {
  switch (static_cast<control::CsmState>(s)) {
    case control::CsmState::kIdle:
      return "idle";
    case control::CsmState::kExecuting:
      return "executing";
    case control::CsmState::kSuspendRequested:
      return "suspend_requested";
    case control::CsmState::kSuspended:
      return "suspended";
    case control::CsmState::kResuming:
      return "resuming";
    case control::CsmState::kDeactivating:
      return "deactivating";
  }
  return "?";
}

struct FileCloser {
  void operator()(std::FILE* f) const noexcept {
    if (f != nullptr) (void)std::fclose(f);
  }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

File open_out(const std::filesystem::path& p) {
  File f(std::fopen(p.string().c_str(), "wb"));
  if (!f) throw std::runtime_error("cannot write " + p.string());
  return f;
}

firmware::ControlStageConfig stage_config(ScenarioLaw law, const firmware::SkillLimits& limits) {
  firmware::ControlStageConfig c;
  c.limits = limits;
  c.law = law == ScenarioLaw::kNullSpace ? firmware::LawKind::kNullSpace : firmware::LawKind::kQp;
  if (law == ScenarioLaw::kOff) c.response = firmware::DangerResponse::kNone;
  if (law == ScenarioLaw::kStopOnly) c.response = firmware::DangerResponse::kStopOnly;
  return c;
}

/// Everything of one run, wired as in the cell: the sensor, controller and axes buses in
/// memory, each with a monitor endpoint that sees every frame (the frame log).
struct Rig {
  control::RobotModel robot;   ///< as loaded (robot base frame), for the IRC5
  control::RobotModel placed;  ///< arms placed in the cell, for the firmware and the world
  control::WorkCellConfig cell;
  hal::FakeClock clock{kStartNs};
  hal::MemoryCanHub sensor_hub{"sensor", clock};
  hal::MemoryCanHub controller_hub{"controller", clock};
  hal::MemoryCanHub axes_hub{"axes", clock};
  hal::MemoryCanBus* fw_sensor = sensor_hub.attach();
  hal::MemoryCanBus* fw_controller = controller_hub.attach();
  hal::MemoryCanBus* fw_controller_tx = controller_hub.attach();
  hal::MemoryCanBus* fw_axes = axes_hub.attach();
  hal::MemoryCanBus* boards_bus = sensor_hub.attach();
  hal::MemoryCanBus* irc_bus = controller_hub.attach();
  hal::MemoryCanBus* ax_bus = axes_hub.attach();
  std::array<hal::MemoryCanBus*, 3> monitor{sensor_hub.attach(), controller_hub.attach(),
                                            axes_hub.attach()};
  std::array<firmware::RxRing, 3> rings{};
  firmware::TelemetryRing telemetry;
  firmware::ControlCycle cycle{
      firmware::CycleConfig{}, {&rings[0], &rings[1], &rings[2]}, *fw_axes, telemetry, nullptr};
  sim::Irc5CanChannels can{*irc_bus};
  sim::RoutedIrc5Channels routed{can};
  std::unique_ptr<sim::Irc5Runtime> rt;
  sim::EmulatedAxesComputer axes_computer{sim::default_axes_limits()};
  std::unique_ptr<sim::SimulatedBoards> boards;
  sim::WorldState world;
  hal::PeriodicTimer timer{clock, kPeriodNs, 500'000, 3};
  std::array<std::uint8_t, 2> counter{0, 0};
  std::uint32_t seq = 0;
  std::int64_t t0_ns = 0;
  sim::PeopleScript people;  ///< the scenario's, with the run state of their triggers
  bool was_suspended = false;
};

void load(const Scenario& s, Rig& r) {
  control::ModelLoadResult res = control::load_robot_model_file(s.robot_path, r.robot);
  if (!res.ok()) throw std::runtime_error(res.message());
  res = control::load_work_cell_file(s.cell_path, r.cell);
  if (!res.ok()) throw std::runtime_error(res.message());
  r.placed = r.robot;
  control::apply_robot_base(r.cell.T_world_robot, r.placed);
  std::vector<sim::Program> progs;
  try {
    for (const std::string& p : s.task_paths)
      progs.push_back(sim::load_task_program(p));
  } catch (const std::exception& e) {
    throw std::runtime_error(e.what());
  }
  for (const BoardFault& f : s.faults) {
    bool fitted = false;
    for (const auto& arm : r.placed.arms) {
      for (int i = 0; i < arm.spot_count; ++i)
        fitted = fitted || arm.spots[static_cast<std::size_t>(i)].board == f.board;
    }
    if (!fitted) {
      throw std::runtime_error(s.file + ": [[fault]] board " + std::to_string(f.board) +
                               " carries no spot of the robot model " + s.robot_path);
    }
  }
  firmware::SensingConfig sc;
  sc.enabled = true;
  sc.robot = r.placed;
  sc.cell = r.cell.cell;
  sc.filter_tolerance_m = r.cell.filter_tolerance_m;
  r.cycle.attach_sensing(sc);
  r.cycle.attach_control(r.placed, stage_config(s.law, s.limits), r.fw_controller_tx);
  try {
    r.rt = std::make_unique<sim::Irc5Runtime>(r.robot, std::move(progs), r.routed,
                                              sim::Irc5RuntimeOptions{});
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("the emulated IRC5 cannot run the tasks: ") + e.what());
  }
  r.boards = std::make_unique<sim::SimulatedBoards>(r.placed, sim::SpotModelParams{}, s.seed);
  sim::add_cell_fixtures(r.cell, r.world);
  r.people = s.people;
  r.t0_ns = r.clock.now_ns() + kPeriodNs;
  for (const BoardFault& f : s.faults) {
    r.boards->silence_board(f.board, r.t0_ns + static_cast<std::int64_t>(f.from_s * 1e9),
                            r.t0_ns + static_cast<std::int64_t>(f.to_s * 1e9));
  }
  r.timer.start(r.t0_ns);
}

void pump(hal::MemoryCanBus& bus, firmware::RxRing& ring) {
  hal::CanFrame f;
  while (bus.try_receive(f) == hal::IoResult::kOk)
    (void)ring.try_push(f);
}

/// The arms' joint positions and velocities in the set points the firmware sent last.
void sent_pose(const Rig& r, std::array<control::JointVec, 2>& q,
               std::array<control::JointVec, 2>& qd, bool& have) {
  const drivers::JointStreamRx& sp = r.axes_computer.setpoints();
  have = sp.has_latest(0) && sp.has_latest(1);
  for (int a = 0; a < 2; ++a) {
    for (int j = 0; j < control::kJoints; ++j) {
      q[a](j) = sp.has_latest(a) ? sp.latest(a).q_rad(j) : 0.0;
      qd[a](j) = sp.has_latest(a) ? sp.latest(a).qdot_rad_s(j) : 0.0;
    }
  }
}

/// One period: the IRC5 ticks and sends 1 ms before the firmware's tick, the boards measure at
/// the same instant; the axes computer follows 1 ms after the tick.
void step(Rig& r, double t_s) {
  const std::int64_t due = r.timer.due_ns(r.timer.stats().ticks);
  r.clock.set_ns(due - 1'000'000);
  if (r.rt->state() == sim::RunState::kRunning) (void)r.rt->tick();
  // People who wait for a suspension start leaving when the IRC5 stops the path.
  if (r.rt->suspended() && !r.was_suspended)
    (void)r.people.trigger(sim::LeaveTrigger::kSuspension, t_s);
  r.was_suspended = r.rt->suspended();
  for (int arm = 0; arm < 2; ++arm) {
    drivers::JointSample js;
    if (drivers::make_joint_sample(r.rt->q_ref(arm).data(), r.rt->qd_ref(arm).data(), r.seq, 0,
                                   js) == drivers::CodecStatus::kOk) {
      (void)sim::send_joint_frame(*r.irc_bus,
                                  arm == 0 ? ctl::kSetpointLeftId : ctl::kSetpointRightId,
                                  arm == 0 ? ctl::kSetpointLeftDataId : ctl::kSetpointRightDataId,
                                  js, r.counter[static_cast<std::size_t>(arm)]);
    }
  }
  std::array<control::JointVec, 2> q{};
  std::array<control::JointVec, 2> qd{};
  bool have = false;
  sent_pose(r, q, qd, have);
  r.people.world_at(t_s, r.world);
  r.boards->set_measuring(have);
  (void)r.boards->step(r.clock.now_ns(), q, r.world, *r.boards_bus);
  pump(*r.fw_sensor, r.rings[0]);
  pump(*r.fw_controller, r.rings[1]);
  pump(*r.fw_axes, r.rings[2]);
  const hal::TickInfo tick = r.timer.wait_next();
  r.cycle.run_tick(tick, r.clock);
  r.clock.set_ns(tick.t_due_ns + 1'000'000);
  hal::CanFrame f;
  while (r.ax_bus->try_receive(f) == hal::IoResult::kOk)
    r.axes_computer.on_frame(f);
  (void)r.axes_computer.step(r.seq, r.clock.now_ns(), *r.ax_bus);
  ++r.seq;
  firmware::CycleRecord rec;
  while (r.telemetry.try_pop(rec)) {
  }
}

/// Smallest distance between a person's surface and a robot link's surface (negative: they
/// overlap); infinity with nobody in the cell.
double min_distance(const sim::WorldState& w, const std::array<control::ArmKinematics, 2>& k) {
  double best = std::numeric_limits<double>::infinity();
  for (int p = 0; p < w.person_count; ++p) {
    const sim::PersonPose& person = w.people[static_cast<std::size_t>(p)];
    for (int c = 0; c < person.part_count; ++c) {
      const sim::Capsule& cap = person.parts[static_cast<std::size_t>(c)];
      for (const auto& ak : k) {
        for (const auto& l : ak.links) {
          const double d = sim::segment_segment_distance(l.r_start_m, l.r_end_m, cap.a, cap.b) -
                           l.radius_m - cap.radius;
          best = std::min(best, d);
        }
      }
    }
  }
  return best;
}

void write_frames(Rig& r, std::FILE* out, std::uint64_t& written) {
  static const std::array<const char*, 3> kIface{"sensor", "controller", "axes"};
  std::vector<std::pair<int, hal::CanFrame>> frames;
  for (int b = 0; b < 3; ++b) {
    hal::CanFrame f;
    while (r.monitor[static_cast<std::size_t>(b)]->try_receive(f) == hal::IoResult::kOk)
      frames.emplace_back(b, f);
  }
  std::stable_sort(frames.begin(), frames.end(), [](const auto& a, const auto& b) {
    return a.second.t_rx_ns < b.second.t_rx_ns;
  });
  char line[hal::kCandumpMaxLineLen + 1];
  for (const auto& [bus, f] : frames) {
    const std::size_t n = hal::format_candump_line(f.t_rx_ns, kIface[static_cast<std::size_t>(bus)],
                                                   f, line, sizeof line);
    if (n == 0) continue;
    (void)std::fwrite(line, 1, n, out);  // the line ends with its newline
    ++written;
  }
}

void trace_header(std::FILE* f) {
  std::fputs("t_s,danger_l,danger_r,csm_l,csm_r,cs_l,cs_r,modified_l,modified_r,suspended", f);
  for (const char* arm : {"l", "r"}) {
    for (const char* what : {"q", "qd"}) {
      for (int j = 1; j <= control::kJoints; ++j)
        std::fprintf(f, ",%s_%s%d", what, arm, j);
    }
  }
  std::fputs(",faults,min_distance_m\n", f);
}

void trace_row(std::FILE* f, double t_s, const firmware::CycleRecord& rec, bool suspended,
               const std::array<control::JointVec, 2>& q,
               const std::array<control::JointVec, 2>& qd, double dist) {
  const auto& arm = rec.control.arm;
  std::fprintf(f, "%.3f,%.6g,%.6g,%s,%s,", t_s, arm[0].cdf, arm[1].cdf, csm_name(arm[0].state),
               csm_name(arm[1].state));
  for (int a = 0; a < 2; ++a) {
    for (const std::uint8_t c : arm[a].cs)
      std::fputc(c != 0 ? '1' : '0', f);
    std::fputc(',', f);
  }
  std::fprintf(f, "%d,%d,%d", arm[0].modified ? 1 : 0, arm[1].modified ? 1 : 0, suspended ? 1 : 0);
  for (int a = 0; a < 2; ++a) {
    for (int j = 0; j < control::kJoints; ++j)
      std::fprintf(f, ",%.6f", q[a](j));
    for (int j = 0; j < control::kJoints; ++j)
      std::fprintf(f, ",%.6f", qd[a](j));
  }
  std::fprintf(f, ",%u", static_cast<unsigned>(rec.faults));
  if (std::isfinite(dist)) {
    std::fprintf(f, ",%.4f\n", dist);
  } else {
    std::fputs(",\n", f);
  }
}

void collect_skills(const Rig& r, RunSummary& sum) {
  for (int a = 0; a < 2; ++a) {
    const sim::Program* p = r.rt->program(a);
    if (p == nullptr) continue;
    for (const sim::Skill& sk : p->skills) {
      SkillSpan sp;
      sp.number = sk.number;
      sp.const_type = sk.types.text.data();
      if (sk.has_rel) sp.rel_type = sk.rel.text.data();
      sum.skills[a].push_back(sp);
    }
  }
  std::int64_t last_end = -1;
  for (const sim::RunEvent& e : r.rt->events()) {
    sum.suspensions += e.kind == sim::RunEventKind::kSuspended ? 1 : 0;
    sum.resumptions += e.kind == sim::RunEventKind::kResumed ? 1 : 0;
    if (e.kind == sim::RunEventKind::kProgramEnd) last_end = std::max(last_end, e.tick);
    if (e.kind != sim::RunEventKind::kSkillStart && e.kind != sim::RunEventKind::kSkillEnd)
      continue;
    for (int a = 0; a < 2; ++a) {
      if (e.arm >= 0 && e.arm != a) continue;
      auto& v = sum.skills[a];
      if (e.skill < 0 || e.skill >= static_cast<int>(v.size())) continue;
      SkillSpan& sp = v[static_cast<std::size_t>(e.skill)];
      if (e.kind == sim::RunEventKind::kSkillStart && sp.start_s < 0) sp.start_s = tick_s(e.tick);
      if (e.kind == sim::RunEventKind::kSkillEnd) sp.end_s = tick_s(e.tick);
    }
  }
  if (sum.completed && last_end >= 0) sum.completion_time_s = tick_s(last_end);
}

nlohmann::ordered_json to_json(const RunSummary& s, const Scenario& sc) {
  using J = nlohmann::ordered_json;
  J j;
  j["scenario"] = s.scenario;
  j["mode"] = "lockstep";
  j["law"] = s.law;
  j["completed"] = s.completed;
  j["completion_time_s"] = s.completed ? J(s.completion_time_s) : J(nullptr);
  if (!s.irc5_error.empty()) j["irc5_error"] = s.irc5_error;
  j["duration_s"] = sc.duration_s;
  j["ticks"] = s.ticks;
  j["people"] = sc.people.people.size();
  j["min_distance_m"] = s.anyone ? J(s.min_distance_m) : J(nullptr);
  const auto per_arm = [](const auto& v) {
    J o;
    o["left"] = v[0];
    o["right"] = v[1];
    return o;
  };
  j["max_danger"] = per_arm(s.max_danger);
  j["forced_danger_ticks"] = per_arm(s.forced_danger_ticks);
  j["relaxed_ticks"] = per_arm(s.relaxed_ticks);
  j["modified_ticks"] = per_arm(s.modified_ticks);
  j["suspensions"] = s.suspensions;
  j["resumptions"] = s.resumptions;
  J skills;
  for (int a = 0; a < 2; ++a) {
    J list = J::array();
    for (const SkillSpan& sp : s.skills[a]) {
      J o;
      o["skill"] = sp.number;
      o["const_type"] = sp.const_type;
      if (!sp.rel_type.empty()) o["rel_type"] = sp.rel_type;
      o["start_s"] = sp.start_s >= 0 ? J(sp.start_s) : J(nullptr);
      o["end_s"] = sp.end_s >= 0 ? J(sp.end_s) : J(nullptr);
      list.push_back(o);
    }
    skills[a == 0 ? "left" : "right"] = list;
  }
  j["skills"] = skills;
  j["deadline_misses"] = s.deadline_misses;
  J faults;
  J injected = J::array();
  for (const BoardFault& f : sc.faults)
    injected.push_back(J{{"board", f.board}, {"from_s", f.from_s}, {"to_s", f.to_s}});
  faults["injected"] = injected;
  faults["firmware_fault_bits"] = s.firmware_faults;
  faults["fault_ticks"] = s.fault_ticks;
  j["faults"] = faults;
  j["frames_logged"] = s.frames_logged;
  return j;
}

}  // namespace

RunSummary run_lockstep(const Scenario& s, const std::string& out_dir) {
  const std::filesystem::path dir(out_dir);
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create " + out_dir + ": " + ec.message());
  auto rig = std::make_unique<Rig>();
  Rig& r = *rig;
  load(s, r);
  File frames = open_out(dir / "frames.log");
  File trace = open_out(dir / "trace.csv");
  trace_header(trace.get());

  RunSummary sum;
  sum.scenario = s.name;
  sum.law = to_string(s.law);
  sum.anyone = !s.people.people.empty();
  sum.min_distance_m = std::numeric_limits<double>::infinity();
  const auto limit = static_cast<std::int64_t>(std::llround(s.duration_s * 1e9 / kPeriodNs));
  int settle = 0;
  std::int64_t k = 0;
  for (; k < limit && settle < kSettleTicks; ++k) {
    const double t_s = tick_s(k);
    step(r, t_s);
    const firmware::CycleRecord& rec = r.cycle.last_record();
    std::array<control::JointVec, 2> q{};
    std::array<control::JointVec, 2> qd{};
    bool have = false;
    sent_pose(r, q, qd, have);
    double dist = std::numeric_limits<double>::infinity();
    if (have && r.world.person_count > 0) {
      std::array<control::ArmKinematics, 2> kin{};
      const std::array<control::JointVec, 2> zero{control::JointVec::Zero(),
                                                  control::JointVec::Zero()};
      (void)control::compute_robot_kinematics(r.placed, q, zero, kin);
      dist = min_distance(r.world, kin);
      sum.min_distance_m = std::min(sum.min_distance_m, dist);
    }
    for (int a = 0; a < 2; ++a) {
      const auto& ar = rec.control.arm[a];
      if (ar.cdf >= 1e9) {
        ++sum.forced_danger_ticks[a];
      } else {
        sum.max_danger[a] = std::max(sum.max_danger[a], ar.cdf);
      }
      bool relaxed = false;
      for (const std::uint8_t c : ar.cs)
        relaxed = relaxed || c == 0;
      sum.relaxed_ticks[a] += relaxed ? 1 : 0;
      sum.modified_ticks[a] += ar.modified ? 1 : 0;
    }
    sum.firmware_faults |= rec.faults;
    sum.fault_ticks += rec.faults != 0 ? 1 : 0;
    trace_row(trace.get(), t_s, rec, r.rt->suspended(), q, qd, dist);
    write_frames(r, frames.get(), sum.frames_logged);
    if (r.rt->state() != sim::RunState::kRunning) ++settle;
  }
  sum.ticks = k;
  sum.completed = r.rt->state() == sim::RunState::kFinished;
  if (r.rt->state() == sim::RunState::kFailed) sum.irc5_error = r.rt->error();
  if (!sum.anyone) sum.min_distance_m = 0.0;
  sum.deadline_misses = r.timer.stats().late_wakeups + r.timer.stats().skipped_ticks;
  collect_skills(r, sum);
  if (std::fflush(frames.get()) != 0 || std::fflush(trace.get()) != 0)
    throw std::runtime_error("cannot write the outputs in " + out_dir);
  File summary = open_out(dir / "summary.json");
  const std::string js = to_json(sum, s).dump(2) + "\n";
  if (std::fwrite(js.data(), 1, js.size(), summary.get()) != js.size())
    throw std::runtime_error("cannot write " + (dir / "summary.json").string());
  return sum;
}

}  // namespace tcss::scenario
