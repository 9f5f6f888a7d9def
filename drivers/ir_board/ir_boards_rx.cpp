#include "drivers/ir_board/ir_boards_rx.hpp"

namespace tcss::drivers::ir_board {

IrBoardsRx::IrBoardsRx(const std::array<std::uint8_t, kMaxBoards>& spots_per_board,
                       StreamTimeouts timeouts) noexcept
    : spots_(spots_per_board), timeouts_(timeouts) {
  for (auto& m : monitors_)
    m = StreamMonitor(timeouts);
  for (auto& c : reading_counters_)
    c = E2eCounterCheck(16);
  for (auto& c : status_counters_)
    c = E2eCounterCheck(16);
}

bool IrBoardsRx::accept_counter(int board, std::uint8_t counter, E2eCounterCheck& check) noexcept {
  std::uint32_t lost = 0;
  switch (check.check(counter, lost)) {
    case E2eStatus::kRepeated:
      ++counters_[board].counter_errors;
      return false;
    case E2eStatus::kLost:
      ++counters_[board].counter_errors;
      counters_[board].frames_lost += lost;
      return true;
    case E2eStatus::kFirst:
    case E2eStatus::kOk:
      return true;
  }
  return true;
}

bool IrBoardsRx::on_frame(const hal::CanFrame& f) noexcept {
  std::uint8_t board = 0;
  const IrFrameKind kind = classify(f.id, board);
  if (kind == IrFrameKind::kNone) return false;
  if (spots_[board] == 0) {
    ++unknown_board_;
    return true;
  }
  BoardCounters& c = counters_[board];
  CodecStatus st;
  if (kind == IrFrameKind::kStatus) {
    StatusFrame s;
    st = decode_status(f, s);
    if (st == CodecStatus::kOk) {
      if (!accept_counter(board, s.counter, status_counters_[board])) return true;
      status_[board] = s.status;
      monitors_[board].on_frame(f.t_rx_ns);
      return true;
    }
  } else {
    ReadingFrame r;
    st = decode_reading(f, r);
    if (st == CodecStatus::kOk) {
      if (!accept_counter(board, r.counter, reading_counters_[board])) return true;
      status_[board] = r.status;
      monitors_[board].on_frame(f.t_rx_ns);
      for (int i = 0; i < r.count; ++i) {
        if (r.reading[i].spot >= spots_[board]) {
          ++c.unknown_spot;
          continue;
        }
        if (count_ == kMaxReadingsPerTick) {
          ++overflow_;
          continue;
        }
        tick_[count_++] = TimedReading{f.t_rx_ns, board, r.reading[i]};
        ++c.readings;
      }
      return true;
    }
  }
  switch (st) {
    case CodecStatus::kBadCrc:
      ++c.crc_errors;
      break;
    case CodecStatus::kBadLength:
      ++c.bad_length;
      break;
    case CodecStatus::kOutOfRange:
    case CodecStatus::kReserved:
      ++c.out_of_range;
      break;
    case CodecStatus::kOk:
    case CodecStatus::kUnknownId:
      break;
  }
  return true;
}

LinkState IrBoardsRx::state(int board) const noexcept {
  const LinkState s = monitors_[board].state();
  if (s != LinkState::kWaitFirstFrame || !started_ || spots_[board] == 0) return s;
  const std::int64_t silent = t_now_ns_ - t0_ns_;
  if (silent > timeouts_.lost_after_ns) return LinkState::kLost;
  if (silent > timeouts_.stale_after_ns) return LinkState::kStale;
  return s;
}

void IrBoardsRx::update(std::int64_t t_ns) noexcept {
  t_now_ns_ = t_ns;
  for (int b = 0; b < kMaxBoards; ++b) {
    if (spots_[b] != 0) monitors_[b].update(t_ns);
  }
}

}  // namespace tcss::drivers::ir_board
