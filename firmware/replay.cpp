// Bench replay: lockstep and real-time; see replay.hpp and docs/replay.md.
#include "firmware/replay.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "drivers/axes/axes_link.hpp"
#include "drivers/controller/controller_link.hpp"
#include "drivers/controller/protocol_frames.hpp"
#include "drivers/ir_board/ir_board.hpp"
#include "drivers/joint_stream/joint_frame.hpp"
#include "firmware/runtime.hpp"
#include "hal/clock.hpp"
#include "hal/memory_can_bus.hpp"
#include "hal/periodic_timer.hpp"
#include "hal/rt_setup.hpp"

namespace tcss::firmware {
namespace {

// ---------------------------------------------------------------------------------------------
// The wire as the drivers declare it: which IDs live on which bus, who sends them, and their
// signal layout (for naming the field that differs).

struct KnownFrame {
  int bus;
  std::uint32_t id;
  bool sent_by_tcss;
  const drivers::SignalSpec* signals;
  std::size_t signal_count;
};

std::vector<KnownFrame> make_known_frames() {
  using drivers::kJointFrameSignals;
  std::vector<KnownFrame> v;
  const auto add_table = [&](const auto& table) {
    for (const drivers::FrameSpec& f : table) {
      v.push_back({static_cast<int>(f.bus), f.id, std::strcmp(f.sender, "TCSS") == 0,
                   kJointFrameSignals, std::size(kJointFrameSignals)});
    }
  };
  add_table(drivers::controller::kFrames);
  add_table(drivers::axes::kFrames);
  // The protocol's Instruction / value / string channels (requests in, answers out).
  for (const drivers::FrameSpec& f : drivers::controller::kProtocolFrames) {
    v.push_back({static_cast<int>(f.bus), f.id, std::strcmp(f.sender, "TCSS") == 0,
                 drivers::controller::kProtocolSignals,
                 std::size(drivers::controller::kProtocolSignals)});
  }
  // The sensor boards: the table lists boards 0 and 1; every board b uses ID + b.
  namespace ir = drivers::ir_board;
  for (int b = 0; b < ir::kMaxBoards; ++b) {
    v.push_back({0, ir::kReadingBaseId + static_cast<std::uint32_t>(b), false, ir::kReadingSignals,
                 std::size(ir::kReadingSignals)});
    v.push_back({0, ir::kStatusBaseId + static_cast<std::uint32_t>(b), false, ir::kStatusSignals,
                 std::size(ir::kStatusSignals)});
  }
  return v;
}

const std::vector<KnownFrame>& known_frames() {
  static const std::vector<KnownFrame> k = make_known_frames();
  return k;
}

const KnownFrame* find_known(int bus, const hal::CanFrame& f) {
  if (f.is_extended() || f.is_error() || (f.flags & hal::kFlagRtr) != 0) return nullptr;
  for (const KnownFrame& k : known_frames()) {
    if (k.bus == bus && k.id == f.id) return &k;
  }
  return nullptr;
}

const std::array<hal::CanBusOptions, kBuses>& rx_filters() {
  static const std::array<hal::CanBusOptions, kBuses> o = {bus_rx_options(0), bus_rx_options(1),
                                                           bus_rx_options(2)};
  return o;
}

std::int64_t signal_value(const hal::CanFrame& f, const drivers::SignalSpec& s) {
  std::uint64_t v = 0;
  for (int i = 0; i < s.bits; ++i) {
    const int bit = s.start_bit + i;
    const int byte = bit / 8;
    if (byte >= f.len) break;
    if ((f.data[static_cast<std::size_t>(byte)] >> (bit % 8)) & 1u) v |= std::uint64_t{1} << i;
  }
  if (s.is_signed && s.bits < 64 && ((v >> (s.bits - 1)) & 1u) != 0) {
    v |= ~std::uint64_t{0} << s.bits;
  }
  return static_cast<std::int64_t>(v);
}

bool is_check_field(const char* name) {
  return std::strcmp(name, "CRC") == 0 || std::strcmp(name, "Counter") == 0;
}

/// Names the first difference between a recorded and a produced frame of the same ID.
void describe_difference(int bus, const hal::CanFrame& rec, const hal::CanFrame& prod,
                         ReplayDiff& d) {
  const std::size_t n = std::min(rec.len, prod.len);
  for (std::size_t k = 0; k < n; ++k) {
    if (rec.data[k] != prod.data[k]) {
      d.byte = static_cast<int>(k);
      break;
    }
  }
  constexpr std::uint8_t kMask = static_cast<std::uint8_t>(~hal::kFlagEcho);
  if ((rec.flags & kMask) != (prod.flags & kMask)) {
    d.field = "flags";
    d.recorded = rec.flags & kMask;
    d.produced = prod.flags & kMask;
    return;
  }
  if (rec.len != prod.len) {
    d.field = "len";
    d.recorded = rec.len;
    d.produced = prod.len;
    return;
  }
  if (const KnownFrame* k = find_known(bus, rec); k != nullptr) {
    // Payload signals first, then the counter, then the CRC (which follows from the rest).
    for (int pass = 0; pass < 3; ++pass) {
      for (std::size_t i = 0; i < k->signal_count; ++i) {
        const drivers::SignalSpec& s = k->signals[i];
        const int rank = !is_check_field(s.name) ? 0 : (std::strcmp(s.name, "CRC") == 0 ? 2 : 1);
        if (rank != pass) continue;
        const std::int64_t a = signal_value(rec, s);
        const std::int64_t b = signal_value(prod, s);
        if (a != b) {
          d.field = s.name;
          d.recorded = a;
          d.produced = b;
          return;
        }
      }
    }
  }
  if (d.byte >= 0) {
    d.field = "byte " + std::to_string(d.byte);
    d.recorded = rec.data[static_cast<std::size_t>(d.byte)];
    d.produced = prod.data[static_cast<std::size_t>(d.byte)];
  }
}

/// True when two frames of a known layout differ only in their E2E counter and CRC (what
/// follows once one frame of the stream was missing or extra).
bool e2e_only(int bus, const hal::CanFrame& rec, const hal::CanFrame& prod) {
  const KnownFrame* k = find_known(bus, rec);
  if (k == nullptr || rec.len != prod.len || rec.flags != prod.flags) return false;
  // Every byte outside the counter and CRC (signals or not: the protocol's strings) equal.
  std::array<bool, 64> check{};
  bool any = false;
  for (std::size_t i = 0; i < k->signal_count; ++i) {
    const drivers::SignalSpec& s = k->signals[i];
    if (!is_check_field(s.name)) continue;
    any = true;
    for (int bit = s.start_bit; bit < s.start_bit + s.bits && bit / 8 < 64; ++bit)
      check[static_cast<std::size_t>(bit / 8)] = true;
  }
  if (!any) return false;
  for (std::size_t b = 0; b < rec.len && b < check.size(); ++b) {
    if (!check[b] && rec.data[b] != prod.data[b]) return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Comparison of recorded and produced outputs, grouped by tick and paired per ID in order.

struct OutFrame {
  std::int64_t tick = 0;
  int bus = 0;
  hal::CanFrame frame{};
  std::int64_t t_ns = 0;
  std::uint64_t line = 0;
};

class Comparator {
 public:
  Comparator(ReplayReport& r, std::size_t max_diffs) : r_(r), max_diffs_(max_diffs) {}

  void recorded(const OutFrame& o) { rec_.push_back(o); }
  void produced(const OutFrame& o) { prod_.push_back(o); }

  /// Compares every tick <= upto that is buffered.
  void flush(std::int64_t upto) {
    take(rec_, upto, rec_now_);
    take(prod_, upto, prod_now_);
    std::size_t i = 0;
    std::size_t j = 0;
    while (i < rec_now_.size() || j < prod_now_.size()) {
      const std::int64_t ti = i < rec_now_.size() ? rec_now_[i].tick : INT64_MAX;
      const std::int64_t tj = j < prod_now_.size() ? prod_now_[j].tick : INT64_MAX;
      const std::int64_t t = std::min(ti, tj);
      std::size_t ie = i;
      while (ie < rec_now_.size() && rec_now_[ie].tick == t)
        ++ie;
      std::size_t je = j;
      while (je < prod_now_.size() && prod_now_[je].tick == t)
        ++je;
      compare_group(i, ie, j, je);
      i = ie;
      j = je;
    }
  }

 private:
  static void take(std::vector<OutFrame>& from, std::int64_t upto, std::vector<OutFrame>& to) {
    to.clear();
    std::size_t keep = 0;
    for (std::size_t k = 0; k < from.size(); ++k) {
      if (from[k].tick <= upto) {
        to.push_back(from[k]);
      } else {
        from[keep++] = from[k];
      }
    }
    from.resize(keep);
    // Nearly always in tick order already; stable_sort would still take a scratch buffer.
    const auto by_tick = [](const OutFrame& a, const OutFrame& b) { return a.tick < b.tick; };
    if (!std::is_sorted(to.begin(), to.end(), by_tick)) {
      std::stable_sort(to.begin(), to.end(), by_tick);
    }
  }

  void compare_group(std::size_t i0, std::size_t i1, std::size_t j0, std::size_t j1) {
    used_.assign(j1 - j0, false);
    for (std::size_t i = i0; i < i1; ++i) {
      const OutFrame& rec = rec_now_[i];
      std::uint32_t index = 0;
      for (std::size_t k = i0; k < i; ++k) {
        if (rec_now_[k].bus == rec.bus && rec_now_[k].frame.id == rec.frame.id) ++index;
      }
      std::size_t match = j1;
      for (std::size_t j = j0; j < j1; ++j) {
        if (!used_[j - j0] && prod_now_[j].bus == rec.bus &&
            prod_now_[j].frame.id == rec.frame.id) {
          match = j;
          break;
        }
      }
      ReplayCounts& bc = r_.per_bus[static_cast<std::size_t>(rec.bus)];
      if (match == j1) {
        ++r_.total.missing;
        ++bc.missing;
        ReplayDiff d = base(ReplayDiff::Kind::kMissing, rec, index);
        d.t_recorded_ns = rec.t_ns;
        d.line = rec.line;
        keep(std::move(d));
        continue;
      }
      used_[match - j0] = true;
      const OutFrame& prod = prod_now_[match];
      if (rec.frame.same_content(prod.frame)) {
        ++r_.total.identical;
        ++bc.identical;
        continue;
      }
      ++r_.total.differing;
      ++bc.differing;
      if (e2e_only(rec.bus, rec.frame, prod.frame)) {
        ++r_.total.differing_e2e_only;
        ++bc.differing_e2e_only;
      }
      if (r_.diffs.size() < max_diffs_) {
        ReplayDiff d = base(ReplayDiff::Kind::kDiffers, rec, index);
        d.t_recorded_ns = rec.t_ns;
        d.t_produced_ns = prod.t_ns;
        d.line = rec.line;
        describe_difference(rec.bus, rec.frame, prod.frame, d);
        keep(std::move(d));
      }
    }
    for (std::size_t j = j0; j < j1; ++j) {
      if (used_[j - j0]) continue;
      const OutFrame& prod = prod_now_[j];
      ++r_.total.extra;
      ++r_.per_bus[static_cast<std::size_t>(prod.bus)].extra;
      std::uint32_t index = 0;
      for (std::size_t k = j0; k < j; ++k) {
        if (prod_now_[k].bus == prod.bus && prod_now_[k].frame.id == prod.frame.id) ++index;
      }
      ReplayDiff d = base(ReplayDiff::Kind::kExtra, prod, index);
      d.t_produced_ns = prod.t_ns;
      keep(std::move(d));
    }
  }

  static ReplayDiff base(ReplayDiff::Kind kind, const OutFrame& o, std::uint32_t index) {
    ReplayDiff d;
    d.kind = kind;
    d.tick = o.tick;
    d.bus = o.bus;
    d.id = o.frame.id;
    d.index = index;
    return d;
  }
  void keep(ReplayDiff&& d) {
    if (r_.diffs.size() < max_diffs_) r_.diffs.push_back(std::move(d));
  }

  ReplayReport& r_;
  std::size_t max_diffs_;
  std::vector<OutFrame> rec_, prod_, rec_now_, prod_now_;
  std::vector<bool> used_;
};

// ---------------------------------------------------------------------------------------------
// Reading the log: mapping interfaces to buses, classifying, strict / lenient rejection.

struct Rec {
  std::int64_t t_ns = 0;
  int bus = 0;
  FrameRole role = FrameRole::kInput;
  hal::CanFrame frame{};
  std::uint64_t line = 0;
};

class LogSource {
 public:
  LogSource(hal::CandumpReader& reader, const ReplayOptions& opt, ReplayReport& rep)
      : reader_(reader), opt_(opt), rep_(rep) {}

  /// Next usable frame. False at the end or on an error (failed() then).
  bool next(Rec& out) {
    hal::CandumpRecord r;
    for (;;) {
      const hal::ReadResult res = reader_.next(r);
      if (res == hal::ReadResult::kError) {
        error_ = reader_.error();
        failed_ = true;
        return false;
      }
      if (res == hal::ReadResult::kEnd) return false;
      int bus = -1;
      for (const auto& [name, b] : opt_.map) {
        if (r.iface == name) {
          bus = b;
          break;
        }
      }
      if (bus < 0) {
        if (reject(r, rep_.skipped_unmapped,
                   "the interface '" + std::string(r.iface) +
                       "' is not mapped to a bus (use --map " + std::string(r.iface) +
                       "=sensor|controller|axes)")) {
          return false;
        }
        continue;
      }
      const FrameRole role = classify_replay_frame(bus, r.frame);
      if (role == FrameRole::kUnknown) {
        char id[16];
        std::snprintf(id, sizeof id, "%03X", r.frame.id);
        if (reject(r, rep_.skipped_unknown_id,
                   std::string("the ID ") + id + " is not a frame of the " + replay_bus_name(bus) +
                       " bus (interface " + std::string(r.iface) +
                       "); check the --map options, or use --lenient to skip such frames")) {
          return false;
        }
        continue;
      }
      out.t_ns = r.t_log_ns;
      out.bus = bus;
      out.role = role;
      out.frame = r.frame;
      out.frame.t_rx_ns = r.t_log_ns;
      out.line = r.line;
      return true;
    }
  }

  [[nodiscard]] bool failed() const noexcept { return failed_; }
  [[nodiscard]] const std::string& error() const noexcept { return error_; }

 private:
  bool reject(const hal::CandumpRecord& r, std::uint64_t& counter, const std::string& sentence) {
    const std::string msg = reader_.name() + ":" + std::to_string(r.line) + ": " + sentence;
    if (!opt_.lenient) {
      error_ = msg;
      failed_ = true;
      return true;
    }
    ++counter;
    if (rep_.skipped_messages.size() < opt_.max_kept_messages) rep_.skipped_messages.push_back(msg);
    return false;
  }

  hal::CandumpReader& reader_;
  const ReplayOptions& opt_;
  ReplayReport& rep_;
  bool failed_ = false;
  std::string error_;
};

std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  std::int64_t q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return q;
}

/// Due time of tick 0 for a log whose first frame is stamped t_first (ReplayPhase; `t_grid` a
/// due time of the recording's grid, or -1), and the grid's name. False when the phase asks for
/// the recording's grid and there is none.
bool tick_zero(const ReplayOptions& opt, std::int64_t t_grid, std::int64_t t_first,
               std::int64_t& t0, std::string& grid) {
  const std::int64_t period = opt.cycle.period_ns;
  t0 = t_first;
  grid = "first-frame";
  if (opt.phase == ReplayPhase::kOffset) {
    t0 += opt.phase_offset_ns;
    grid = "offset";
  }
  if (opt.phase == ReplayPhase::kOutputs || opt.phase == ReplayPhase::kAuto) {
    if (t_grid >= 0) {
      // The recording's grid; tick 0 is its first point at or after the first frame.
      t0 = t_grid - floor_div(t_grid - t_first, period) * period;
      grid = "outputs";
    } else if (opt.phase == ReplayPhase::kOutputs) {
      return false;
    }
  }
  return true;
}

constexpr int kSensorBus = static_cast<int>(drivers::BusId::kSensor);
constexpr int kControllerBus = static_cast<int>(drivers::BusId::kController);
constexpr int kAxesBus = static_cast<int>(drivers::BusId::kAxes);

/// The part of a lockstep tick that depends on the log alone, computed ahead of the replay on
/// its reading thread (TickAhead, firmware/control_cycle.hpp):
///  - the sensing phase: the firmware's own SensorPath, with an AxesLink of its own for the
///    measured pose, fed the sensor and axes buses' input frames through rings of the cycle's
///    size, drained as the cycle drains them (ControlCycle::drain_ring), so it sees the same
///    frames in the same ticks and computes the same obstacle set;
///  - the task kinematics at the controller's newest set point of each arm (a set-point stream
///    of its own); the control stage takes them only where they are bit for bit its reference.
class AheadStage {
 public:
  explicit AheadStage(const ReplayOptions& opt)
      : sensing_(opt.sensing),
        axes_(opt.cycle.axes_timeouts),
        setpoints_(opt.cycle.controller_timeouts),
        model_(opt.sensing.robot),
        reference_(opt.control_enabled) {}

  /// A record of the tick being read.
  void take(const Rec& r) {
    if (r.role != FrameRole::kInput) return;
    if (r.bus == kSensorBus) {
      if (!sensor_ring_.try_push(r.frame)) ++sensor_bus_.dropped;
    } else if (r.bus == kAxesBus) {
      // The cycle's own axes ring drops (and counts) the same frames.
      (void)axes_ring_.try_push(r.frame);
    } else if (r.bus == kControllerBus && reference_ && !r.frame.is_error()) {
      (void)setpoints_.on_frame(r.frame);
    }
  }

  /// The tick due at `due` has all its records: its inputs, links and sensing phases.
  void finish(std::int64_t due, TickAhead& out) {
    ControlCycle::drain_ring(
        sensor_ring_, due, [this](const hal::CanFrame& f) { sensing_.take_frame(f, sensor_bus_); });
    ControlCycle::drain_ring(axes_ring_, due, [this](const hal::CanFrame& f) {
      if (!f.is_error()) (void)axes_.on_frame(f);
    });
    axes_.update(due);
    sensing_.run(due, axes_.feedback());
    sensing_.stamp_publish(due);  // the lockstep clock reads the due time throughout a tick
    sensing_.board_errors(sensor_bus_);
    out.sensed = true;
    out.obstacles = sensing_.obstacles();
    for (int a = 0; a < 2; ++a)
      out.arm_state[static_cast<std::size_t>(a)] = sensing_.arm_state(a);
    sensing_.fill_record(out.record);
    out.sensor_bus = sensor_bus_;
    axes_.feedback().clear_tick();
    const drivers::JointStreamRx& sp = setpoints_.setpoints();
    for (int a = 0; a < 2; ++a) {
      control::ReferenceKinematics& rk = out.reference[static_cast<std::size_t>(a)];
      rk.valid = false;
      if (reference_ && sp.has_latest(a)) {
        control::compute_reference_kinematics(model_.arms[static_cast<std::size_t>(a)],
                                              ControlStage::q_of(sp.latest(a)),
                                              ControlStage::qd_of(sp.latest(a)), rk);
      }
    }
    setpoints_.setpoints().clear_tick();
    setpoints_.protocol().clear_tick();
  }

 private:
  SensorPath sensing_;
  drivers::axes::AxesLink axes_;
  drivers::controller::ControllerLink setpoints_;
  control::RobotModel model_;
  bool reference_;
  RxRing sensor_ring_;
  RxRing axes_ring_;
  BusCounters sensor_bus_{};
};

/// LogSource on a second thread, a block of records ahead of the lockstep replay (the parsing
/// of the log's text is then off the replay's thread): the same records in the same order,
/// the same rejections and counters. A failure shows (failed(), error()) once every record
/// before it has been taken, as with LogSource. The reader and the report's read counters
/// belong to the reading thread until next() has returned false (or the object is gone).
///
/// With an AheadStage the thread also assigns the records to ticks as the replay does (the
/// same tick grid, the same rule: a record belongs to the first tick due at or after its
/// time) and computes each tick's TickAhead into a ring of kAheadSlots, which the replay takes
/// with ahead_for() and gives back with release(). Before the thread waits for room in the
/// ring it hands over every record it has read, the one that ends the ticks it is computing
/// included; the replay then has the records of every tick in the ring, and the ring has the
/// TickAhead of every tick whose records the replay holds but has not run. So neither side
/// waits for the other in a circle, also across a gap in the log longer than the ring.
class PrefetchSource {
 public:
  static constexpr std::size_t kBlock = 2048;
  /// More ticks than a block of records spans (about 200 at the default scenario's 10 frames
  /// per tick), so a block fills before the ring does: a full ring hands over part-filled
  /// blocks, and the two threads then take turns instead of running side by side.
  static constexpr std::uint64_t kAheadSlots = 512;

  PrefetchSource(hal::CandumpReader& reader, const ReplayOptions& opt, ReplayReport& rep,
                 std::int64_t t_grid, bool ahead)
      : src_(reader, opt, rep), opt_(opt), t_grid_(t_grid) {
    if (ahead) {
      stage_ = std::make_unique<AheadStage>(opt);
      slots_.resize(kAheadSlots);
    }
    worker_ = std::thread([this] { produce(); });
  }
  PrefetchSource(const PrefetchSource&) = delete;
  PrefetchSource& operator=(const PrefetchSource&) = delete;
  ~PrefetchSource() {
    {
      const std::lock_guard<std::mutex> lk(m_);
      stop_ = true;
    }
    cv_.notify_all();
    worker_.join();
  }

  bool next(Rec& out) {
    while (pos_ == cur_.size()) {
      if (last_taken_) {
        failed_ = produced_failed_;
        return false;
      }
      take_block();
    }
    out = cur_[pos_++];
    return true;
  }
  [[nodiscard]] bool failed() const noexcept { return failed_; }
  [[nodiscard]] const std::string& error() const noexcept {
    return error_.empty() ? src_.error() : error_;
  }

  /// The TickAhead of tick k (ticks are taken in order); null if the reading thread ended
  /// without it.
  const TickAhead* ahead_for(std::uint64_t k) {
    if (ticks_done_.load() <= k) {
      std::unique_lock<std::mutex> lk(m_);
      replay_waits_ = true;
      while (ticks_done_.load() <= k && !ahead_ended_)
        cv_.wait_for(lk, std::chrono::milliseconds(50));
      replay_waits_ = false;
      if (ticks_done_.load() <= k) return nullptr;
    }
    return &slots_[static_cast<std::size_t>(k % kAheadSlots)];
  }
  /// Asks the cache for what the replay will read of tick k's TickAhead, if it is there: the
  /// slot was written on the other core, and the tick before gives the loads time to arrive.
  void prefetch(std::uint64_t k) const noexcept {
    if (ticks_done_.load(std::memory_order_acquire) <= k) return;
    const TickAhead& t = slots_[static_cast<std::size_t>(k % kAheadSlots)];
    const auto range = [](const void* from, const void* to) noexcept {
      for (const char* c = static_cast<const char*>(from); c < static_cast<const char*>(to);
           c += 64)
        __builtin_prefetch(c, 0, 2);
    };
    // The obstacle set's first points (its count is not read here: that load would wait), the
    // rest of the set, the sensing record and counters, the references' keys and task parts.
    range(&t, &t.obstacles.points[24]);
    range(&t.obstacles.count, &t.reference[0]);
    for (const control::ReferenceKinematics& r : t.reference) {
      range(&r, &r.kin);
      range(&r.kin.T_world_tcp, &r.kin + 1);
    }
  }
  /// Tick k is done with its TickAhead.
  void release(std::uint64_t k) {
    ticks_released_.store(k + 1);
    if (reader_waits_.load() && ticks_done_.load() - (k + 1) <= kAheadSlots / 2) {
      const std::lock_guard<std::mutex> lk(m_);
      cv_.notify_all();
    }
  }

 private:
  void produce() {
    std::vector<Rec> block;
    try {
      block.reserve(kBlock);
      Rec r;
      bool ticks = stage_ != nullptr;
      bool first = true;
      std::int64_t t0 = 0;
      std::int64_t t_last = 0;
      std::uint64_t k = 0;
      const std::int64_t period = opt_.cycle.period_ns;
      bool more = true;
      while ((more = src_.next(r))) {
        if (ticks && first) {
          std::string grid;
          ticks = period > 0 && tick_zero(opt_, t_grid_, r.t_ns, t0, grid);
          t_last = r.t_ns;
          first = false;
        }
        // The record goes into the block before the ticks it ends are computed: the replay
        // must see it to end the tick before it, and across a gap of more ticks than the ring
        // holds the ring fills before those ticks are all done (finish_tick then hands the
        // block over, this record in it).
        block.push_back(r);
        if (ticks) {
          // The replay runs tick k before it takes a record stamped after k's due time.
          while (r.t_ns > t0 + static_cast<std::int64_t>(k) * period) {
            if (!finish_tick(t0 + static_cast<std::int64_t>(k) * period, block)) return;
            ++k;
          }
          t_last = std::max(t_last, r.t_ns);
          stage_->take(r);
        }
        if (block.size() >= kBlock && !hand_over(block, false)) return;
      }
      const bool failed = src_.failed();
      if (!hand_over(block, true, failed)) return;
      // After the last record the replay runs the tick it is in only if that tick is due by
      // the last record's time (replay: "!have && due > t_last" ends it).
      const std::int64_t due = t0 + static_cast<std::int64_t>(k) * period;
      if (ticks && !first && !failed && due <= t_last && !finish_tick(due, block)) return;
      end_ahead();
    } catch (const std::exception& e) {
      std::unique_lock<std::mutex> lk(m_);
      cv_.wait(lk, [this] { return !full_ || stop_; });
      error_ = std::string("reading the log: ") + e.what();
      ready_.clear();
      full_ = true;
      end_ = true;
      produced_failed_ = true;
      ahead_ended_ = true;
      lk.unlock();
      cv_.notify_all();
    }
  }
  /// Hands `block` over to the replay (waits until it has taken the one before). False when
  /// the replay is gone.
  bool hand_over(std::vector<Rec>& block, bool end, bool failed = false) {
    std::unique_lock<std::mutex> lk(m_);
    cv_.wait(lk, [this] { return !full_ || stop_; });
    if (stop_) return false;
    ready_.swap(block);
    full_ = true;
    end_ = end;
    produced_failed_ = end && failed;
    lk.unlock();
    cv_.notify_all();
    block.clear();
    return true;
  }
  /// Computes the next tick's TickAhead into the ring. False when the replay is gone.
  bool finish_tick(std::int64_t due, std::vector<Rec>& block) {
    const std::uint64_t k = ticks_done_.load();
    if (k - ticks_released_.load() >= kAheadSlots) {
      // The ring is full: let the replay have the records read so far, then wait until it
      // has taken half of the ring.
      if (!block.empty() && !hand_over(block, false)) return false;
      std::unique_lock<std::mutex> lk(m_);
      reader_waits_ = true;
      while (!stop_ && k - ticks_released_.load() > kAheadSlots / 2)
        cv_.wait_for(lk, std::chrono::milliseconds(50));
      reader_waits_ = false;
      if (stop_) return false;
    }
    stage_->finish(due, slots_[static_cast<std::size_t>(k % kAheadSlots)]);
    ticks_done_.store(k + 1);
    if (replay_waits_.load()) {
      const std::lock_guard<std::mutex> lk(m_);
      cv_.notify_all();
    }
    return true;
  }
  void end_ahead() {
    {
      const std::lock_guard<std::mutex> lk(m_);
      ahead_ended_ = true;
    }
    cv_.notify_all();
  }
  void take_block() {
    std::unique_lock<std::mutex> lk(m_);
    cv_.wait(lk, [this] { return full_; });
    cur_.swap(ready_);
    pos_ = 0;
    full_ = false;
    last_taken_ = end_;
    lk.unlock();
    cv_.notify_all();
  }

  LogSource src_;
  const ReplayOptions& opt_;
  std::int64_t t_grid_;
  std::mutex m_;
  std::condition_variable cv_;
  std::vector<Rec> ready_;  // the block handed over (guarded by m_)
  bool full_ = false;
  bool end_ = false;
  bool produced_failed_ = false;
  bool stop_ = false;
  std::string error_;
  // Ticks ahead: slots_[k % kAheadSlots] holds tick k's TickAhead from ticks_done_ > k until
  // ticks_released_ > k. The flags say who waits on cv_ (sequentially consistent with the
  // counters, so a waiter re-checks after any store it could miss).
  std::unique_ptr<AheadStage> stage_;
  std::vector<TickAhead> slots_;
  std::atomic<std::uint64_t> ticks_done_{0};
  std::atomic<std::uint64_t> ticks_released_{0};
  std::atomic<bool> replay_waits_{false};
  std::atomic<bool> reader_waits_{false};
  bool ahead_ended_ = false;  // guarded by m_
  // The replay's side.
  std::vector<Rec> cur_;
  std::size_t pos_ = 0;
  bool last_taken_ = false;
  bool failed_ = false;
  std::thread worker_;  // last: started once everything above exists
};

// The reader's own skipped lines come after the replay's in the kept messages.
void finish_read_stats(const hal::CandumpReader& reader, ReplayReport& rep) {
  rep.read = reader.stats();
  rep.interfaces = reader.interfaces();
  for (const std::string& m : reader.skipped_messages())
    rep.skipped_messages.push_back(m);
}

hal::CandumpReaderOptions reader_options(const ReplayOptions& opt) {
  hal::CandumpReaderOptions o;
  o.lenient = opt.lenient;
  o.time_order = opt.time_order;
  o.max_kept_messages = opt.max_kept_messages;
  return o;
}

// ---------------------------------------------------------------------------------------------
// Lockstep.

/// The firmware's static instances for a lockstep replay: the real ControlCycle on in-memory
/// buses and a fake clock. The cycle sends through one endpoint per bus; a second endpoint on
/// each bus captures whatever it sends.
struct LockstepFirmware {
  explicit LockstepFirmware(const ReplayOptions& opt)
      : cycle(opt.cycle, {&rings[0], &rings[1], &rings[2]}, *tx[2], telemetry, nullptr) {
    if (opt.sensing.enabled) cycle.attach_sensing(opt.sensing);
    if (opt.sensing.enabled && opt.control_enabled) {
      cycle.attach_control(opt.sensing.robot, opt.control, tx[1]);
    }
  }

  hal::FakeClock clock{0};
  std::array<hal::MemoryCanHub, kBuses> hubs{hal::MemoryCanHub{"sensor", clock},
                                             hal::MemoryCanHub{"controller", clock},
                                             hal::MemoryCanHub{"axes", clock}};
  std::array<hal::MemoryCanBus*, kBuses> tx{attach_tx(0), attach_tx(1), attach_tx(2)};
  std::array<hal::MemoryCanBus*, kBuses> capture{hubs[0].attach(), hubs[1].attach(),
                                                 hubs[2].attach()};
  std::array<RxRing, kBuses> rings{};
  TelemetryRing telemetry;
  ControlCycle cycle;

 private:
  hal::MemoryCanBus* attach_tx(int b) {
    hal::CanBusOptions o;
    o.rx_enabled = false;
    return hubs[static_cast<std::size_t>(b)].attach(o);
  }
};

/// A point of the recording firmware's tick grid, found by a first pass over the log. tcss
/// stamps the frames it sends with the wake-up time of the tick that sent them (due time plus
/// wake-up latency), so the phases of the outputs modulo the period cluster just after the due
/// times: the earliest phase of the first outputs — the one after the largest circular gap —
/// is the closest estimate of the grid. False when the log has no recorded output.
bool output_grid(hal::CandumpReader& reader, const ReplayOptions& opt, std::int64_t& t_grid) {
  constexpr std::size_t kOutputsUsed = 1000;
  const std::int64_t period = opt.cycle.period_ns;
  ReplayReport scratch;
  ReplayOptions o = opt;
  o.lenient = true;  // errors are reported by the main pass
  LogSource src(reader, o, scratch);
  Rec r;
  std::int64_t ref = 0;
  std::vector<std::int64_t> phase;
  while (phase.size() < kOutputsUsed && src.next(r)) {
    if (r.role != FrameRole::kOutput) continue;
    if (phase.empty()) ref = r.t_ns;
    phase.push_back(r.t_ns - ref - floor_div(r.t_ns - ref, period) * period);
  }
  if (phase.empty() || period <= 0) return false;
  std::sort(phase.begin(), phase.end());
  std::int64_t best_gap = phase.front() + period - phase.back();
  std::int64_t start = phase.front();
  for (std::size_t k = 1; k < phase.size(); ++k) {
    if (phase[k] - phase[k - 1] > best_gap) {
      best_gap = phase[k] - phase[k - 1];
      start = phase[k];
    }
  }
  t_grid = ref + start;
  return true;
}

std::string bus_iface(const ReplayOptions& opt, int bus) {
  for (const auto& [name, b] : opt.map) {
    if (b == bus && hal::candump_iface_name_ok(name)) return name;
  }
  return replay_bus_name(bus);
}

/// `t_grid`: a due time of the recording's tick grid from its outputs, or -1 (none found).
int run_lockstep(hal::CandumpReader& reader, const ReplayOptions& opt, std::int64_t t_grid,
                 ReplayReport& rep, std::string& error) {
  const std::int64_t t_wall0 = hal::monotonic_now_ns();
  rep.mode = "lockstep";
  rep.log = reader.name();
  rep.firmware = "pass-through";
  if (opt.sensing.enabled) {
    rep.firmware = opt.control_enabled
                       ? std::string("sensing, control ") + to_string(opt.control.law) + " (" +
                             to_string(opt.control.response) + ")"
                       : std::string("sensing");
  }
  const std::int64_t period = opt.cycle.period_ns;
  if (period <= 0) {
    error = "the period must be positive";
    return kReplayBadInput;
  }
  rep.period_ns = period;
  // The sensing phase and the reference kinematics run ahead on the reading thread.
  const bool ahead = opt.ahead && opt.sensing.enabled;
  PrefetchSource src(reader, opt, rep, t_grid, ahead);
  Rec peek;
  bool have = src.next(peek);
  if (!have) {
    finish_read_stats(reader, rep);
    error = src.failed() ? src.error() : reader.name() + ": the log has no usable frames";
    return kReplayBadInput;
  }
  rep.t_first_ns = peek.t_ns;
  std::int64_t t0 = 0;
  if (!tick_zero(opt, t_grid, peek.t_ns, t0, rep.tick_grid)) {
    error = reader.name() + ": --tick-phase outputs needs recorded outputs; the log has none";
    return kReplayBadInput;
  }
  rep.t_tick0_ns = t0;

  auto fw = std::make_unique<LockstepFirmware>(opt);
  hal::PeriodicTimer timer(fw->clock, period, period / 4, 3);
  fw->clock.set_ns(t0 - period);
  timer.start(t0);
  Comparator cmp(rep, opt.max_diffs);

  std::FILE* out = nullptr;
  std::array<std::string, kBuses> iface{bus_iface(opt, 0), bus_iface(opt, 1), bus_iface(opt, 2)};
  if (!opt.outputs_path.empty()) {
    out = std::fopen(opt.outputs_path.c_str(), "w");
    if (out == nullptr) {
      error = opt.outputs_path + ": cannot create the outputs log: " + std::strerror(errno);
      return kReplayBadInput;
    }
  }
  char line[hal::kCandumpMaxLineLen + 1];

  rep.t_last_ns = peek.t_ns;
  std::uint64_t pushed_since_tick = 0;
  for (std::uint64_t k = 0;; ++k) {
    const std::int64_t due = timer.due_ns(k);
    while (have && peek.t_ns <= due) {
      rep.t_last_ns = std::max(rep.t_last_ns, peek.t_ns);
      const auto b = static_cast<std::size_t>(peek.bus);
      if (peek.role == FrameRole::kInput) {
        ++rep.inputs;
        ++rep.inputs_per_bus[b];
        ++pushed_since_tick;
        // Ahead, the sensor bus's frames go to the reading thread's sensing phase instead.
        if (!(ahead && peek.bus == kSensorBus) && !fw->rings[b].try_push(peek.frame)) {
          fw->cycle.count_rx_drop_from_rx(peek.bus, 1);
        }
      } else if (peek.role == FrameRole::kOutput) {
        ++rep.recorded_outputs;
        ++rep.recorded_per_bus[b];
        cmp.recorded(
            {floor_div(peek.t_ns - t0, period), peek.bus, peek.frame, peek.t_ns, peek.line});
      } else {
        ++rep.ignored;
      }
      have = src.next(peek);
    }
    if (src.failed()) {
      if (out != nullptr) std::fclose(out);
      finish_read_stats(reader, rep);
      error = src.error();
      return kReplayBadInput;
    }
    if (!have && due > rep.t_last_ns) {
      rep.inputs_after_last_tick = pushed_since_tick;
      break;
    }
    pushed_since_tick = 0;
    const hal::TickInfo tick = timer.wait_next();
    const TickAhead* pre = ahead ? src.ahead_for(k) : nullptr;
    if (ahead && pre == nullptr) {
      // Cannot happen: the reading thread computes every tick the replay runs.
      if (out != nullptr) std::fclose(out);
      finish_read_stats(reader, rep);
      error = reader.name() + ": the sensing phase computed ahead stopped before tick " +
              std::to_string(k) + " (an internal error; --no-ahead replays without it)";
      return kReplayFailed;
    }
    fw->cycle.set_ahead(pre);
    if (ahead) src.prefetch(k + 1);
    fw->cycle.run_tick(tick, fw->clock);
    fw->cycle.set_ahead(nullptr);
    if (ahead) src.release(k);
    ++rep.ticks;
    CycleRecord r;
    while (fw->telemetry.try_pop(r)) {
      if (opt.on_record) opt.on_record(r);
    }
    for (int b = 0; b < kBuses; ++b) {
      hal::CanFrame f;
      while (fw->capture[static_cast<std::size_t>(b)]->try_receive(f) == hal::IoResult::kOk) {
        ++rep.produced_outputs;
        ++rep.produced_per_bus[static_cast<std::size_t>(b)];
        cmp.produced({static_cast<std::int64_t>(k), b, f, f.t_rx_ns, 0});
        if (out != nullptr) {
          const std::size_t n = hal::format_candump_line(
              f.t_rx_ns, iface[static_cast<std::size_t>(b)], f, line, sizeof line);
          if (n > 0) std::fwrite(line, 1, n, out);
        }
      }
    }
    cmp.flush(static_cast<std::int64_t>(k) - 1);
  }
  cmp.flush(INT64_MAX);
  if (out != nullptr && std::fclose(out) != 0) {
    error = opt.outputs_path + ": cannot write the outputs log";
    return kReplayBadInput;
  }
  finish_read_stats(reader, rep);
  rep.firmware_faults = fw->cycle.last_record().faults;
  rep.wall_s = static_cast<double>(hal::monotonic_now_ns() - t_wall0) / 1e9;
  return rep.identical() ? kReplayIdentical : kReplayDiffers;
}

std::int64_t quantile(std::vector<std::int64_t>& v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  // Nearest rank: the smallest value with at least p of the samples at or below it.
  auto rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
  if (rank == 0) rank = 1;
  return v[std::min(rank, v.size()) - 1];
}

}  // namespace

// ---------------------------------------------------------------------------------------------

const char* replay_bus_name(int bus) noexcept {
  constexpr const char* kNames[kBuses] = {"sensor", "controller", "axes"};
  return bus >= 0 && bus < kBuses ? kNames[bus] : "unknown";
}

bool parse_replay_map(const std::string& text, std::string& iface, int& bus, std::string& error) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == text.size()) {
    error = "a mapping is IFACE=BUS, for example vcan0=sensor, not '" + text + "'";
    return false;
  }
  iface = text.substr(0, eq);
  const std::string b = text.substr(eq + 1);
  for (int k = 0; k < kBuses; ++k) {
    if (b == replay_bus_name(k) || b == std::to_string(k)) {
      bus = k;
      return true;
    }
  }
  error = "unknown bus '" + b + "' in '" + text + "' (sensor, controller or axes)";
  return false;
}

FrameRole classify_replay_frame(int bus, const hal::CanFrame& f) noexcept {
  if (bus < 0 || bus >= kBuses) return FrameRole::kUnknown;
  const hal::CanBusOptions& rx = rx_filters()[static_cast<std::size_t>(bus)];
  if (f.is_error()) return rx.error_frames ? FrameRole::kInput : FrameRole::kIgnored;
  const KnownFrame* k = find_known(bus, f);
  if (k == nullptr) return FrameRole::kUnknown;
  if (k->sent_by_tcss) return FrameRole::kOutput;
  return hal::passes_filters(rx, f) ? FrameRole::kInput : FrameRole::kIgnored;
}

int replay_lockstep(const std::string& path, const ReplayOptions& opt, ReplayReport& report,
                    std::string& error) {
  report = ReplayReport{};
  std::int64_t t_grid = -1;
  bool have_grid = false;
  if (opt.phase == ReplayPhase::kOutputs && path == "-") {
    error = "--tick-phase outputs reads the log twice and needs a file, not stdin";
    return kReplayBadInput;
  }
  if ((opt.phase == ReplayPhase::kOutputs || opt.phase == ReplayPhase::kAuto) && path != "-") {
    hal::CandumpReader pre;
    if (pre.open(path, reader_options(opt))) have_grid = output_grid(pre, opt, t_grid);
  }
  hal::CandumpReader reader;
  if (!reader.open(path, reader_options(opt))) {
    error = reader.error();
    return kReplayBadInput;
  }
  return run_lockstep(reader, opt, have_grid ? t_grid : -1, report, error);
}

int replay_lockstep_text(std::string text, const std::string& name, const ReplayOptions& opt,
                         ReplayReport& report, std::string& error) {
  report = ReplayReport{};
  std::int64_t t_grid = -1;
  bool have_grid = false;
  if (opt.phase == ReplayPhase::kOutputs || opt.phase == ReplayPhase::kAuto) {
    hal::CandumpReader pre;
    if (pre.open_text(text, name, reader_options(opt))) have_grid = output_grid(pre, opt, t_grid);
  }
  hal::CandumpReader reader;
  if (!reader.open_text(std::move(text), name, reader_options(opt))) {
    error = reader.error();
    return kReplayBadInput;
  }
  return run_lockstep(reader, opt, have_grid ? t_grid : -1, report, error);
}

int replay_realtime(const std::string& path, const ReplayOptions& opt,
                    const ReplayRealtimeOptions& rt, ReplayReport& report, std::string& error) {
  report = ReplayReport{};
  report.mode = "realtime";
  report.period_ns = opt.cycle.period_ns;
  hal::CandumpReader reader;
  if (!reader.open(path, reader_options(opt))) {
    error = reader.error();
    return kReplayBadInput;
  }
  report.log = reader.name();
  // The whole log is read before the first send, so that reading never delays a frame.
  std::vector<Rec> inputs;
  Comparator cmp(report, opt.max_diffs);
  {
    LogSource src(reader, opt, report);
    Rec r;
    bool first = true;
    while (src.next(r)) {
      if (first) report.t_first_ns = r.t_ns;
      first = false;
      report.t_last_ns = std::max(report.t_last_ns, r.t_ns);
      const auto b = static_cast<std::size_t>(r.bus);
      if (r.role == FrameRole::kInput) {
        ++report.inputs;
        ++report.inputs_per_bus[b];
        inputs.push_back(r);
      } else if (r.role == FrameRole::kOutput) {
        ++report.recorded_outputs;
        ++report.recorded_per_bus[b];
        cmp.recorded({0, r.bus, r.frame, r.t_ns, r.line});
      } else {
        ++report.ignored;
      }
    }
    finish_read_stats(reader, report);
    if (src.failed()) {
      error = src.error();
      return kReplayBadInput;
    }
    if (first) {
      error = reader.name() + ": the log has no usable frames";
      return kReplayBadInput;
    }
  }

  // Buses: a send-only handle per bus, and a capture handle per bus taking only the IDs the
  // firmware sends there.
  std::array<std::unique_ptr<hal::CanBus>, kBuses> tx;
  std::array<std::unique_ptr<hal::CanBus>, kBuses> cap;
  for (int b = 0; b < kBuses; ++b) {
    const auto ub = static_cast<std::size_t>(b);
    hal::CanBusOptions to;
    to.rx_enabled = false;
    to.error_frames = false;
    tx[ub] = hal::open_can_bus(rt.transport, rt.bus_names[ub], to, error);
    if (!tx[ub]) {
      error = "cannot open the " + std::string(replay_bus_name(b)) + " bus '" + rt.bus_names[ub] +
              "': " + error;
      return kReplayFailed;
    }
    hal::CanBusOptions co;
    co.error_frames = false;
    for (const KnownFrame& k : known_frames()) {
      if (k.bus == b && k.sent_by_tcss && co.filter_count < hal::kMaxFilters) {
        co.filters[co.filter_count++] = {k.id, 0x7FF, false, true};
      }
    }
    if (co.filter_count == 0) continue;
    cap[ub] = hal::open_can_bus(rt.transport, rt.bus_names[ub], co, error);
    if (!cap[ub]) {
      error = "cannot open the " + std::string(replay_bus_name(b)) + " bus '" + rt.bus_names[ub] +
              "' for capture: " + error;
      return kReplayFailed;
    }
  }
  std::atomic<bool> stop{false};
  std::array<std::vector<hal::CanFrame>, kBuses> captured;
  std::vector<std::thread> threads;
  for (int b = 0; b < kBuses; ++b) {
    const auto ub = static_cast<std::size_t>(b);
    if (!cap[ub]) continue;
    captured[ub].reserve(report.recorded_per_bus[ub] + 1024);
    threads.emplace_back([&, ub] {
      hal::CanFrame f;
      while (!stop.load(std::memory_order_relaxed)) {
        if (!cap[ub]->wait_for_frame(5'000'000)) continue;
        while (cap[ub]->try_receive(f) == hal::IoResult::kOk)
          captured[ub].push_back(f);
      }
      while (cap[ub]->try_receive(f) == hal::IoResult::kOk)
        captured[ub].push_back(f);
    });
  }

  hal::RtOptions ro;
  ro.lock_memory = rt.lock_memory;
  ro.fifo_priority = rt.priority;
  const hal::RtReport pr = hal::setup_process_rt(ro);
  const hal::RtReport tr = hal::setup_thread_rt(ro);
  if (!pr.warnings.empty() || !tr.warnings.empty()) {
    std::fprintf(stderr, "tcss-replay: warning: %s%s\n", pr.warnings.c_str(), tr.warnings.c_str());
  }
  std::vector<std::int64_t> late;
  late.reserve(inputs.size());
  hal::MonotonicClock clock;
  const std::int64_t t_start = clock.now_ns() + rt.lead_ns;
  const std::int64_t t_wall0 = hal::monotonic_now_ns();
  for (const Rec& r : inputs) {
    const std::int64_t target = t_start + (r.t_ns - report.t_first_ns);
    clock.sleep_until_ns(target);
    const std::int64_t t_send = clock.now_ns();
    late.push_back(t_send - target);
    hal::CanFrame f = r.frame;
    f.t_rx_ns = 0;
    hal::IoResult res = tx[static_cast<std::size_t>(r.bus)]->try_send(f);
    if (res == hal::IoResult::kEmpty) res = tx[static_cast<std::size_t>(r.bus)]->try_send(f);
    if (res != hal::IoResult::kOk) ++report.lateness.send_failures;
  }
  clock.sleep_until_ns(clock.now_ns() + rt.settle_ns);
  stop.store(true);
  for (auto& t : threads)
    t.join();
  report.wall_s = static_cast<double>(hal::monotonic_now_ns() - t_wall0) / 1e9;
  report.lateness.frames = late.size();
  report.lateness.p50_ns = quantile(late, 0.5);
  report.lateness.p99_ns = quantile(late, 0.99);
  report.lateness.max_ns = late.empty() ? 0 : late.back();
  for (int b = 0; b < kBuses; ++b) {
    for (const hal::CanFrame& f : captured[static_cast<std::size_t>(b)]) {
      ++report.produced_outputs;
      ++report.produced_per_bus[static_cast<std::size_t>(b)];
      cmp.produced({0, b, f, f.t_rx_ns, 0});
    }
  }
  cmp.flush(INT64_MAX);
  for (ReplayDiff& d : report.diffs)
    d.tick = -1;
  return report.identical() ? kReplayIdentical : kReplayDiffers;
}

// ---------------------------------------------------------------------------------------------
// Reports.

namespace {

const char* kind_name(ReplayDiff::Kind k) {
  switch (k) {
    case ReplayDiff::Kind::kDiffers:
      return "differs";
    case ReplayDiff::Kind::kMissing:
      return "missing";
    case ReplayDiff::Kind::kExtra:
      return "extra";
  }
  return "?";
}

nlohmann::json counts_json(const ReplayCounts& c) {
  return {{"identical", c.identical},
          {"differing", c.differing},
          {"differing_e2e_only", c.differing_e2e_only},
          {"missing", c.missing},
          {"extra", c.extra}};
}

std::string log_time(std::int64_t ns) {
  char b[40];
  std::snprintf(b, sizeof b, "%" PRId64 ".%06" PRId64, ns / 1'000'000'000,
                (ns % 1'000'000'000) / 1000);
  return b;
}

}  // namespace

std::string replay_json(const ReplayReport& r) {
  using nlohmann::json;
  json skipped = json::object();
  for (std::size_t e = 1; e < hal::kCandumpErrorCount; ++e) {
    if (r.read.skipped_by_error[e] != 0) {
      skipped[hal::candump_error_name(static_cast<hal::CandumpError>(e))] =
          r.read.skipped_by_error[e];
    }
  }
  if (r.skipped_unknown_id != 0) skipped["unknown_id"] = r.skipped_unknown_id;
  if (r.skipped_unmapped != 0) skipped["unmapped_interface"] = r.skipped_unmapped;
  json buses = json::object();
  for (int b = 0; b < kBuses; ++b) {
    const auto ub = static_cast<std::size_t>(b);
    json c = counts_json(r.per_bus[ub]);
    c["inputs"] = r.inputs_per_bus[ub];
    c["recorded_outputs"] = r.recorded_per_bus[ub];
    c["produced_outputs"] = r.produced_per_bus[ub];
    buses[replay_bus_name(b)] = c;
  }
  json diffs = json::array();
  for (const ReplayDiff& d : r.diffs) {
    json j = {{"kind", kind_name(d.kind)},
              {"tick", d.tick},
              {"bus", replay_bus_name(d.bus)},
              {"id", d.id},
              {"index", d.index}};
    if (d.kind == ReplayDiff::Kind::kDiffers) {
      j["field"] = d.field;
      j["byte"] = d.byte;
      j["recorded"] = d.recorded;
      j["produced"] = d.produced;
    }
    if (d.kind != ReplayDiff::Kind::kExtra) {
      j["line"] = d.line;
      j["t_recorded"] = log_time(d.t_recorded_ns);
    }
    if (d.kind != ReplayDiff::Kind::kMissing) j["t_produced"] = log_time(d.t_produced_ns);
    diffs.push_back(j);
  }
  json j = {
      {"mode", r.mode},
      {"log", r.log},
      {"firmware", r.firmware.empty() ? json(nullptr) : json(r.firmware)},
      {"result", r.bad_input ? "bad_input" : (r.identical() ? "identical" : "differs")},
      {"lines",
       {{"read", r.read.lines_read},
        {"used", r.lines_used()},
        {"skipped", r.lines_skipped()},
        {"blank", r.read.blank_lines},
        {"comment", r.read.comment_lines},
        {"skipped_by_reason", skipped}}},
      {"frames",
       {{"inputs", r.inputs},
        {"recorded_outputs", r.recorded_outputs},
        {"produced_outputs", r.produced_outputs},
        {"ignored", r.ignored},
        {"inputs_after_last_tick", r.inputs_after_last_tick}}},
      {"interfaces", r.interfaces},
      {"period_ms", static_cast<double>(r.period_ns) / 1e6},
      {"ticks", r.ticks},
      {"t_first", log_time(r.t_first_ns)},
      {"t_last", log_time(r.t_last_ns)},
      {"t_tick0", log_time(r.t_tick0_ns)},
      {"tick_grid", r.tick_grid},
      {"wall_s", r.wall_s},
      {"comparison", counts_json(r.total)},
      {"buses", buses},
      {"first_divergence", r.diffs.empty() ? json(nullptr) : diffs[0]},
      {"differences", diffs},
      {"skipped_messages", r.skipped_messages},
      {"firmware_faults", r.firmware_faults},
  };
  if (r.mode == "realtime") {
    j["lateness_us"] = {{"frames", r.lateness.frames},
                        {"p50", static_cast<double>(r.lateness.p50_ns) / 1e3},
                        {"p99", static_cast<double>(r.lateness.p99_ns) / 1e3},
                        {"max", static_cast<double>(r.lateness.max_ns) / 1e3},
                        {"send_failures", r.lateness.send_failures}};
  }
  return j.dump(2) + "\n";
}

std::string replay_text(const ReplayReport& r) {
  std::string s;
  char b[512];
  std::snprintf(b, sizeof b, "replay (%s) of %s: %s\n", r.mode.c_str(), r.log.c_str(),
                r.bad_input ? "stopped at bad input"
                            : (r.identical() ? "outputs IDENTICAL" : "outputs DIFFER"));
  s += b;
  std::snprintf(b, sizeof b,
                "  lines: %" PRIu64 " read, %" PRIu64 " used, %" PRIu64 " skipped (%" PRIu64
                " blank, %" PRIu64 " comment)\n",
                r.read.lines_read, r.lines_used(), r.lines_skipped(), r.read.blank_lines,
                r.read.comment_lines);
  s += b;
  std::snprintf(b, sizeof b,
                "  frames: %" PRIu64 " inputs fed, %" PRIu64 " recorded outputs, %" PRIu64
                " produced, %" PRIu64 " ignored\n",
                r.inputs, r.recorded_outputs, r.produced_outputs, r.ignored);
  s += b;
  if (r.mode == "lockstep") {
    s += "  firmware: " + r.firmware + "\n";
    std::snprintf(b, sizeof b,
                  "  ticks: %" PRIu64
                  " of %.3f ms from %s (log time, grid: %s), %.2f s of log in "
                  "%.3f s\n",
                  r.ticks, static_cast<double>(r.period_ns) / 1e6, log_time(r.t_tick0_ns).c_str(),
                  r.tick_grid.c_str(), static_cast<double>(r.t_last_ns - r.t_first_ns) / 1e9,
                  r.wall_s);
    s += b;
  } else {
    std::snprintf(b, sizeof b,
                  "  sent %" PRIu64
                  " frames, lateness p50 %.1f us, p99 %.1f us, max %.1f us; %" PRIu64
                  " send failures\n",
                  r.lateness.frames, static_cast<double>(r.lateness.p50_ns) / 1e3,
                  static_cast<double>(r.lateness.p99_ns) / 1e3,
                  static_cast<double>(r.lateness.max_ns) / 1e3, r.lateness.send_failures);
    s += b;
  }
  std::snprintf(b, sizeof b,
                "  comparison: %" PRIu64 " identical, %" PRIu64 " differing (%" PRIu64
                " only in counter/CRC), %" PRIu64 " missing, %" PRIu64 " extra\n",
                r.total.identical, r.total.differing, r.total.differing_e2e_only, r.total.missing,
                r.total.extra);
  s += b;
  for (int bus = 0; bus < kBuses; ++bus) {
    const auto ub = static_cast<std::size_t>(bus);
    if (r.recorded_per_bus[ub] == 0 && r.produced_per_bus[ub] == 0) continue;
    const ReplayCounts& c = r.per_bus[ub];
    std::snprintf(b, sizeof b,
                  "    %-10s %" PRIu64 " identical, %" PRIu64 " differing, %" PRIu64
                  " missing, %" PRIu64 " extra\n",
                  replay_bus_name(bus), c.identical, c.differing, c.missing, c.extra);
    s += b;
  }
  if (!r.diffs.empty()) {
    const ReplayDiff& d = r.diffs[0];
    char where[96];
    if (d.tick >= 0) {
      std::snprintf(where, sizeof where, "tick %" PRId64 ", %s bus, ID 0x%03X (#%u in the tick)",
                    d.tick, replay_bus_name(d.bus), d.id, d.index);
    } else {
      std::snprintf(where, sizeof where, "%s bus, ID 0x%03X (#%u of that ID in the run)",
                    replay_bus_name(d.bus), d.id, d.index);
    }
    if (d.kind == ReplayDiff::Kind::kDiffers) {
      std::snprintf(b, sizeof b,
                    "  first divergence: %s, field %s: recorded %" PRId64 ", produced %" PRId64
                    " (log line %" PRIu64 ")\n",
                    where, d.field.c_str(), d.recorded, d.produced, d.line);
    } else if (d.kind == ReplayDiff::Kind::kMissing) {
      std::snprintf(b, sizeof b,
                    "  first divergence: %s recorded but not produced (log line %" PRIu64 ")\n",
                    where, d.line);
    } else {
      std::snprintf(b, sizeof b, "  first divergence: %s produced but not recorded\n", where);
    }
    s += b;
  }
  for (std::size_t k = 0; k < r.skipped_messages.size() && k < 5; ++k) {
    s += "  skipped: " + r.skipped_messages[k] + "\n";
  }
  return s;
}

}  // namespace tcss::firmware
