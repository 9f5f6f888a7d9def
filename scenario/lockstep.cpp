#include "scenario/lockstep.hpp"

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

/// The firmware's cycle as in the cell, with the per-phase CPU times measured: on the fake
/// clock the wall times are zero, and the summary's max_exec_us is this machine's CPU time.
firmware::CycleConfig cycle_config() {
  firmware::CycleConfig c;
  c.phase_cpu_time = true;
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
      cycle_config(), {&rings[0], &rings[1], &rings[2]}, *fw_axes, telemetry, nullptr};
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
  /// The IRC5's set points of the tick as the firmware receives them (quantised).
  struct Reference {
    control::JointVec q = control::JointVec::Zero();
    control::JointVec qd = control::JointVec::Zero();
  };
  std::array<Reference, 2> ref{};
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
      for (int j = 0; j < control::kJoints; ++j) {
        r.ref[static_cast<std::size_t>(arm)].q(j) = js.q_rad(j);
        r.ref[static_cast<std::size_t>(arm)].qd(j) = js.qdot_rad_s(j);
      }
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

void write_frames(Rig& r, std::FILE* out, SummaryAccumulator& acc) {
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
    acc.add_frames(bus, 1);
  }
}

}  // namespace

void collect_skills(const sim::Irc5Runtime& rt, RunSummary& sum) {
  for (int a = 0; a < 2; ++a) {
    const sim::Program* p = rt.program(a);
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
  for (const sim::RunEvent& e : rt.events()) {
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

namespace {

/// The IRC5's skill in force per arm (1-based, 0: none), from the run events since `seen`.
void follow_skills(const Rig& r, std::size_t& seen, std::array<int, 2>& skill) {
  const std::vector<sim::RunEvent>& ev = r.rt->events();
  for (; seen < ev.size(); ++seen) {
    const sim::RunEvent& e = ev[seen];
    if (e.kind != sim::RunEventKind::kSkillStart && e.kind != sim::RunEventKind::kSkillEnd)
      continue;
    for (int a = 0; a < 2; ++a) {
      if (e.arm >= 0 && e.arm != a) continue;
      if (e.kind == sim::RunEventKind::kSkillStart)
        skill[static_cast<std::size_t>(a)] = e.skill + 1;
      if (e.kind == sim::RunEventKind::kSkillEnd &&
          skill[static_cast<std::size_t>(a)] == e.skill + 1)
        skill[static_cast<std::size_t>(a)] = 0;
    }
  }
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
  sum.mode = "lockstep";
  sum.bus = "memory";
  sum.anyone = !s.people.people.empty();
  sum.min_distance_m = std::numeric_limits<double>::infinity();
  SummaryAccumulator acc(r.placed, stage_config(s.law, s.limits).thresholds,
                         static_cast<double>(kPeriodNs) * 1e-9, sum);
  const auto limit = static_cast<std::int64_t>(std::llround(s.duration_s * 1e9 / kPeriodNs));
  const firmware::ControlStage* stage = r.cycle.control();
  std::size_t events_seen = 0;
  int settle = 0;
  TickInput in;
  for (std::int64_t k = 0; k < limit && settle < kSettleTicks; ++k) {
    in.t_s = tick_s(k);
    step(r, in.t_s);
    in.record = &r.cycle.last_record();
    sent_pose(r, in.q_sent, in.qd_sent, in.have_sent);
    for (int a = 0; a < 2; ++a) {
      const auto ai = static_cast<std::size_t>(a);
      in.q_ref[ai] = r.ref[ai].q;
      in.qd_ref[ai] = r.ref[ai].qd;
      const control::ConstraintStateMachine& csm = stage->csm(a);
      in.skill_active[ai] = csm.state() != control::CsmState::kIdle;
      in.classes[ai] = csm.skill().classes;
    }
    follow_skills(r, events_seen, in.skill_number);
    in.suspended = r.rt->suspended();
    in.min_distance_m = std::numeric_limits<double>::infinity();
    if (in.have_sent && r.world.person_count > 0) {
      std::array<control::ArmKinematics, 2> kin{};
      const std::array<control::JointVec, 2> zero{control::JointVec::Zero(),
                                                  control::JointVec::Zero()};
      (void)control::compute_robot_kinematics(r.placed, in.q_sent, zero, kin);
      in.min_distance_m = min_distance(r.world, kin);
    }
    const TickDerived& d = acc.add_tick(in);
    trace_row(trace.get(), in, d);
    write_frames(r, frames.get(), acc);
    if (r.rt->state() != sim::RunState::kRunning) ++settle;
  }
  sum.completed = r.rt->state() == sim::RunState::kFinished;
  if (r.rt->state() == sim::RunState::kFailed) sum.irc5_error = r.rt->error();
  if (!sum.anyone) sum.min_distance_m = 0.0;
  sum.deadline_misses = r.timer.stats().late_wakeups + r.timer.stats().skipped_ticks;
  collect_skills(*r.rt, sum);
  // Nobody in the cell and no fault: the run is its own nominal run.
  if (!sum.anyone && s.faults.empty() && sum.completed)
    sum.nominal_completion_time_s = sum.completion_time_s;
  if (std::fflush(frames.get()) != 0 || std::fflush(trace.get()) != 0)
    throw std::runtime_error("cannot write the outputs in " + out_dir);
  write_json((dir / "summary.json").string(), summary_json(sum, s));
  return sum;
}

}  // namespace tcss::scenario
