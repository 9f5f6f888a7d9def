// Irc5CanChannels: the emulated main computer's Instruction / value / string channels (section
// 4.2.1) carried as protocol frames on the controller bus (drivers/controller/
// protocol_frames.hpp, docs/protocol.md). One object per bus serves both arms' tasks
// (T_ROB_L, T_ROB_R): arm(i) is the sim::Irc5Channels of task i. Both share the bus, so every
// receive() drains it into per-arm answer slots.
//
// An answer counts for an arm only when it carries the counter of that arm's last request
// (byte 5, ReqCounter): a late answer to an earlier request is counted stale and dropped, so
// the routine never acts on an answer to a message it is no longer asking about (the lost /
// late answer case of the Promela model, tests/promela/protocol.pml).
//
// Single-threaded, like the routine that calls it; no allocation after construction.
#pragma once

#include <array>
#include <cstdint>

#include "drivers/controller/protocol_frames.hpp"
#include "drivers/e2e/e2e.hpp"
#include "hal/can_bus.hpp"
#include "sim/irc5_channels.hpp"

namespace tcss::sim {

struct Irc5CanCounters {
  std::uint64_t requests_sent = 0;
  std::uint64_t send_full = 0;      ///< bus queue full: not sent, the routine retries
  std::uint64_t send_errors = 0;    ///< bus error
  std::uint64_t encode_errors = 0;  ///< a message that does not encode (string without NUL)
  std::uint64_t answers = 0;        ///< answers accepted (for the last request of their arm)
  std::uint64_t stale_answers = 0;  ///< answers to an earlier request
  std::uint64_t bad_frames = 0;     ///< answers failing length, CRC, arm, string checks
  std::uint64_t duplicates = 0;     ///< answer counter repeated
  std::uint64_t frames_lost = 0;    ///< answers missing according to their counter
  std::uint64_t other_frames = 0;   ///< frames that are not protocol answers
};

class Irc5CanChannels {
 public:
  /// `bus` should filter on drivers::controller::kAnswerFilterId / kAnswerFilterMask; other
  /// frames are counted and dropped.
  explicit Irc5CanChannels(hal::CanBus& bus) noexcept;
  Irc5CanChannels(const Irc5CanChannels&) = delete;
  Irc5CanChannels& operator=(const Irc5CanChannels&) = delete;

  /// The channels of arm i (0 left, 1 right).
  [[nodiscard]] Irc5Channels& arm(int i) noexcept { return arms_[i]; }
  /// Reads every pending frame from the bus into the arms' answer slots.
  void pump() noexcept;
  [[nodiscard]] const Irc5CanCounters& counters() const noexcept { return counters_; }

  /// The bus options a main computer's protocol endpoint uses (answers only, FD).
  [[nodiscard]] static hal::CanBusOptions bus_options() noexcept;

 private:
  class Arm final : public Irc5Channels {
   public:
    bool send(const ChannelMessage& m, std::int64_t t_ns) noexcept override;
    [[nodiscard]] ChannelAnswer receive(std::int64_t t_ns) noexcept override;

    Irc5CanChannels* owner = nullptr;
    std::uint8_t index = 0;
    std::uint8_t tx_counter = 0;
    std::uint8_t last_request = 0;
    bool awaiting = false;  ///< a request was sent; answers to it are taken
    ChannelAnswer answer{};
    drivers::E2eCounterCheck rx_check{};
  };

  void on_answer(const drivers::controller::ProtocolMessage& m) noexcept;

  hal::CanBus& bus_;
  std::array<Arm, drivers::controller::kProtocolArms> arms_{};
  Irc5CanCounters counters_{};
};

}  // namespace tcss::sim
