#include "firmware/frame_log.hpp"

#include "hal/log_writer.hpp"

namespace tcss::firmware {
namespace {

// Ring per producer thread: the three rx tasks (rings 0..2, one per bus) and the control task
// (ring 3, for the frames it sends). Each ring has exactly one producer.
constexpr std::uint16_t kControlRing = kBuses;

class CandumpFrameLog final : public FrameLog {
 public:
  bool open(const std::string& path, const std::array<std::string, kBuses>& iface,
            std::string& error) {
    hal::LogWriterOptions o;
    o.path = path;
    o.interfaces.assign(iface.begin(), iface.end());
    o.producers = kBuses + 1;
    o.ring_capacity = 8192;
    if (!writer_.open(o)) {
      error = writer_.error();
      return false;
    }
    return true;
  }
  void on_rx(int bus, const hal::CanFrame& f) noexcept override {
    (void)writer_.write_from_rt(hal::LogProducer{static_cast<std::uint16_t>(bus)},
                                static_cast<std::uint16_t>(bus), f, f.t_rx_ns);
  }
  void on_tx(int bus, const hal::CanFrame& f, std::int64_t t_ns) noexcept override {
    (void)writer_.write_from_rt(hal::LogProducer{kControlRing}, static_cast<std::uint16_t>(bus), f,
                                t_ns);
  }
  std::uint64_t lost() const noexcept override { return writer_.frames_lost(); }
  std::uint64_t written() const noexcept override { return writer_.frames_written(); }
  void close() override { (void)writer_.close(); }

 private:
  hal::LogWriter writer_;
};

}  // namespace

std::unique_ptr<FrameLog> open_frame_log(const std::string& path,
                                         const std::array<std::string, kBuses>& iface,
                                         std::string& error) {
  auto log = std::make_unique<CandumpFrameLog>();
  if (!log->open(path, iface, error)) return nullptr;
  return log;
}

}  // namespace tcss::firmware
