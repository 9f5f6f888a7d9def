// IrBoardsRx: the firmware's receiver for all sensor boards. Validates and decodes frames,
// checks each board's E2E counter, keeps per-board error counters and a link state machine
// per board, and collects the spot readings of the current tick. Called by the control task
// (or the sensing task) only. Fixed capacity, no allocation.
//
// Staleness: a board's nominal period is its 40 ms status period; a board silent (no valid
// frame of either kind) for more than 3 periods (120 ms) is stale. docs/safety.md gives the
// reaction: maximum danger for the arm the board sits on, then a controlled stop if the board
// stays silent for 1 s (lost).
#pragma once

#include <array>
#include <cstdint>

#include "drivers/e2e/e2e.hpp"
#include "drivers/ir_board/ir_board.hpp"
#include "drivers/joint_stream/stream_monitor.hpp"

namespace tcss::drivers::ir_board {

inline constexpr StreamTimeouts kBoardTimeouts{3 * 40'000'000LL, 1'000'000'000LL};

struct BoardCounters {
  std::uint64_t readings = 0;  ///< valid readings received
  std::uint64_t crc_errors = 0;
  std::uint64_t counter_errors = 0;  ///< jumps and duplicates
  std::uint64_t frames_lost = 0;     ///< frames missing according to the counter
  std::uint64_t out_of_range = 0;    ///< spot index or distance outside the protocol
  std::uint64_t bad_length = 0;
  std::uint64_t unknown_spot = 0;  ///< spot index beyond the spots this board has fitted
};

/// One reading of this tick, with its receive time.
struct TimedReading {
  std::int64_t t_rx_ns = 0;
  std::uint8_t board = 0;
  SpotReading r{};
};

class IrBoardsRx {
 public:
  static constexpr int kMaxReadingsPerTick = 256;

  /// `spots_per_board[b]` = spots board b has fitted; 0 = no such board in this robot.
  explicit IrBoardsRx(const std::array<std::uint8_t, kMaxBoards>& spots_per_board,
                      StreamTimeouts timeouts = kBoardTimeouts) noexcept;

  /// @rt_safe Handles one sensor-bus frame; false for an ID that is no board frame at all.
  bool on_frame(const hal::CanFrame& f) noexcept;
  /// Marks the time from which every configured board is expected to talk: a board never
  /// heard from becomes stale (and lost) by the same timeouts counted from t0_ns.
  void start(std::int64_t t0_ns) noexcept {
    t0_ns_ = t0_ns;
    started_ = true;
  }
  /// @rt_safe Runs the per-board monitors to tick time t_ns.
  void update(std::int64_t t_ns) noexcept;
  /// @rt_safe Forgets this tick's readings.
  void clear_tick() noexcept { count_ = 0; }

  [[nodiscard]] int readings() const noexcept { return count_; }
  [[nodiscard]] const TimedReading& reading(int i) const noexcept { return tick_[i]; }
  /// The board's link state; a configured board never heard from since start() counts as
  /// stale/lost once the timeouts have passed.
  [[nodiscard]] LinkState state(int board) const noexcept;
  [[nodiscard]] bool configured(int board) const noexcept { return spots_[board] != 0; }
  [[nodiscard]] const BoardCounters& counters(int board) const noexcept { return counters_[board]; }
  [[nodiscard]] std::uint64_t unknown_board_frames() const noexcept { return unknown_board_; }
  [[nodiscard]] std::uint64_t overflow() const noexcept { return overflow_; }
  [[nodiscard]] std::uint8_t last_status(int board) const noexcept { return status_[board]; }

 private:
  bool accept_counter(int board, std::uint8_t counter, E2eCounterCheck& check) noexcept;

  std::array<std::uint8_t, kMaxBoards> spots_;
  std::array<StreamMonitor, kMaxBoards> monitors_;
  std::array<E2eCounterCheck, kMaxBoards> reading_counters_;
  std::array<E2eCounterCheck, kMaxBoards> status_counters_;
  std::array<BoardCounters, kMaxBoards> counters_{};
  std::array<std::uint8_t, kMaxBoards> status_{};
  std::array<TimedReading, kMaxReadingsPerTick> tick_{};
  int count_ = 0;
  StreamTimeouts timeouts_;
  std::int64_t t0_ns_ = 0;
  std::int64_t t_now_ns_ = 0;
  bool started_ = false;
  std::uint64_t unknown_board_ = 0;
  std::uint64_t overflow_ = 0;
};

}  // namespace tcss::drivers::ir_board
