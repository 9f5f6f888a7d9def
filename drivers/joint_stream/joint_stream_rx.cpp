#include "drivers/joint_stream/joint_stream_rx.hpp"

namespace tcss::drivers {

JointStreamRx::JointStreamRx(std::uint32_t id_left, std::uint32_t id_right,
                             std::uint16_t data_id_left, std::uint16_t data_id_right,
                             StreamTimeouts timeouts) noexcept
    : ids_{id_left, id_right},
      data_ids_{data_id_left, data_id_right},
      monitors_{StreamMonitor(timeouts), StreamMonitor(timeouts)} {}

CodecStatus JointStreamRx::on_frame(const hal::CanFrame& f) noexcept {
  const int arm = f.id == ids_[0] ? 0 : 1;
  JointSample s;
  const CodecStatus st = decode_joint_frame(f, data_ids_[arm], s);
  switch (st) {
    case CodecStatus::kOk:
      break;
    case CodecStatus::kBadCrc:
      ++counters_.crc_errors;
      return st;
    case CodecStatus::kBadLength:
      ++counters_.bad_length;
      return st;
    case CodecStatus::kOutOfRange:
      ++counters_.out_of_range;
      return st;
    case CodecStatus::kReserved:
      ++counters_.reserved_bits;
      return st;
    case CodecStatus::kUnknownId:
      return st;
  }
  std::uint32_t lost = 0;
  switch (counter_checks_[arm].check(s.counter, lost)) {
    case E2eStatus::kRepeated:
      ++counters_.counter_errors;
      ++counters_.duplicates;
      return CodecStatus::kOk;  // well-formed but a duplicate: dropped
    case E2eStatus::kLost:
      ++counters_.counter_errors;
      counters_.frames_lost += lost;
      break;
    case E2eStatus::kFirst:
    case E2eStatus::kOk:
      break;
  }
  ++counters_.rx_valid;
  monitors_[arm].on_frame(f.t_rx_ns);
  latest_[arm] = s;
  latest_t_rx_[arm] = f.t_rx_ns;
  has_latest_[arm] = true;
  if (count_[arm] < kMaxPerTick) {
    queue_t_rx_[arm][count_[arm]] = f.t_rx_ns;
    queue_[arm][count_[arm]++] = s;
  } else {
    overflowed_[arm] = true;
    ++counters_.queue_overflows;
  }
  return CodecStatus::kOk;
}

void JointStreamRx::reset() noexcept {
  for (auto& m : monitors_)
    m.reset();
  for (auto& c : counter_checks_)
    c.reset();
  count_ = {0, 0};
  overflowed_ = {false, false};
  has_latest_ = {false, false};
}

}  // namespace tcss::drivers
