// Test helper for the python-can interop script (tests/scripts/python_can_interop_test.sh).
//
//   candump_log_tool write OUT.log   writes frames of every kind on vcan0..vcan2 with LogWriter
//                                    and prints them as JSON lines (what the file should hold)
//   candump_log_tool record OUT.log  logs a frame per millisecond until SIGINT/SIGTERM, then
//                                    closes the log and prints the frames offered
//   candump_log_tool dump IN.log [--lenient] [--per-interface]
//                                    reads a log with CandumpReader and prints its frames as
//                                    JSON lines, then one {"stats": ...} line; exit 2 on error
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>
#include <thread>
#include <vector>

#include "hal/candump_log.hpp"
#include "hal/log_writer.hpp"

namespace {

using tcss::hal::CanFrame;

void print_frame(std::int64_t t_ns, const std::string& iface, const CanFrame& f,
                 tcss::hal::LogDirection dir) {
  using namespace tcss::hal;
  std::printf(
      "{\"t_us\": %lld, \"iface\": \"%s\", \"id\": %u, \"ext\": %s, \"err\": %s, \"rtr\": %s, "
      "\"fd\": %s, \"brs\": %s, \"esi\": %s, \"len\": %u, \"data\": \"",
      static_cast<long long>(t_ns / 1000), iface.c_str(), f.id,
      (f.flags & kFlagExtended) != 0 ? "true" : "false",
      (f.flags & kFlagError) != 0 ? "true" : "false", (f.flags & kFlagRtr) != 0 ? "true" : "false",
      (f.flags & kFlagFd) != 0 ? "true" : "false", (f.flags & kFlagBrs) != 0 ? "true" : "false",
      (f.flags & kFlagEsi) != 0 ? "true" : "false", static_cast<unsigned>(f.len));
  if ((f.flags & kFlagRtr) == 0) {
    for (std::size_t k = 0; k < f.len; ++k)
      std::printf("%02X", f.data[k]);
  }
  std::printf("\", \"dir\": \"%s\"}\n",
              dir == LogDirection::kRx ? "R" : (dir == LogDirection::kTx ? "T" : ""));
}

int cmd_write(const char* path) {
  using namespace tcss::hal;
  LogWriterOptions o;
  o.path = path;
  o.interfaces = {"vcan0", "vcan1", "vcan2"};
  o.time_base = LogTimeBase::kAsGiven;
  o.producers = 1;
  o.ring_capacity = 1024;
  LogWriter w;
  if (!w.open(o)) {
    std::fprintf(stderr, "candump_log_tool: %s\n", w.error().c_str());
    return 2;
  }
  static constexpr std::uint8_t kFdLens[] = {0, 1, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  std::int64_t t_ns = 1'700'000'000'000'000'000;
  std::uint32_t n = 0;
  auto put = [&](std::uint16_t iface, CanFrame f) {
    if ((f.flags & kFlagRtr) == 0) {
      for (std::size_t k = 0; k < f.len; ++k)
        f.data[k] = static_cast<std::uint8_t>(n * 7 + k);
    }
    t_ns += 250'000;
    ++n;
    if (!w.write_from_rt(iface, f, t_ns)) {
      std::fprintf(stderr, "candump_log_tool: ring full\n");
    }
    print_frame(t_ns, o.interfaces[iface], f, LogDirection::kNone);
  };
  for (int round = 0; round < 4; ++round) {
    for (std::uint8_t len = 0; len <= 8; ++len) {  // classical, 11-bit
      CanFrame f;
      f.id = 0x100u + len;
      f.len = len;
      put(0, f);
    }
    for (std::uint8_t len = 0; len <= 8; len += 4) {  // classical, 29-bit (small and large ids)
      CanFrame f;
      f.id = len == 4 ? 0x00000123u : 0x18DAF110u + len;
      f.flags = kFlagExtended;
      f.len = len;
      put(1, f);
    }
    for (std::uint8_t len : {0, 3, 8}) {  // remote requests
      CanFrame f;
      f.id = 0x7FF;
      f.flags = kFlagRtr;
      f.len = len;
      put(0, f);
    }
    for (std::uint8_t len : kFdLens) {  // CAN FD with every flag combination
      CanFrame f;
      f.id = 0x200u + len;
      f.flags = static_cast<std::uint8_t>(kFlagFd | ((len % 2) != 0 ? kFlagBrs : 0) |
                                          ((len % 3) == 0 ? kFlagEsi : 0));
      f.len = len;
      put(2, f);
      f.id = 0x1ABCDE00u + len;
      f.flags |= kFlagExtended;
      put(2, f);
    }
    CanFrame e;  // error frame: bus error (CAN_ERR_BUSERROR 0x80) + protocol violation
    e.id = 0x80 | 0x08;
    e.flags = kFlagError;
    e.len = 8;
    put(1, e);
  }
  if (!w.close()) return 2;
  return w.frames_lost() == 0 ? 0 : 1;
}

// Logs a frame every millisecond from a producer thread until SIGINT/SIGTERM, the way a tcss
// main() is meant to use the writer; prints the number of frames offered on stdout.
int cmd_record(const char* path) {
  using namespace tcss::hal;
  if (!install_log_signal_handlers()) {
    std::fprintf(stderr, "candump_log_tool: cannot install signal handlers\n");
    return 2;
  }
  LogWriterOptions o;
  o.path = path;
  o.interfaces = {"vcan0"};
  LogWriter w;
  if (!w.open(o)) {
    std::fprintf(stderr, "candump_log_tool: %s\n", w.error().c_str());
    return 2;
  }
  std::fprintf(stderr, "recording\n");
  std::uint32_t n = 0;
  std::thread producer([&] {
    CanFrame f;
    f.id = 0x321;
    f.len = 4;
    while (!log_stop_requested()) {
      std::memcpy(f.data.data(), &n, 4);
      timespec now{};
      clock_gettime(CLOCK_MONOTONIC, &now);
      (void)w.write_from_rt(0, f, now.tv_sec * 1'000'000'000ll + now.tv_nsec);
      ++n;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  producer.join();
  const bool ok = w.close();
  std::printf("%llu\n", static_cast<unsigned long long>(w.frames_offered()));
  return ok ? 0 : 2;
}

int cmd_dump(const char* path, bool lenient, bool per_interface) {
  using namespace tcss::hal;
  CandumpReaderOptions ro;
  ro.lenient = lenient;
  ro.time_order = per_interface ? TimeOrder::kPerInterface : TimeOrder::kGlobal;
  CandumpReader reader;
  if (!reader.open(path, ro)) {
    std::fprintf(stderr, "%s\n", reader.error().c_str());
    return 2;
  }
  CandumpRecord rec;
  ReadResult r;
  while ((r = reader.next(rec)) == ReadResult::kFrame) {
    print_frame(rec.t_log_ns, std::string(rec.iface), rec.frame, rec.direction);
  }
  const CandumpReadStats& s = reader.stats();
  std::printf(
      "{\"stats\": {\"lines_read\": %llu, \"frames\": %llu, \"blank\": %llu, \"comments\": %llu, "
      "\"skipped\": %llu}}\n",
      static_cast<unsigned long long>(s.lines_read), static_cast<unsigned long long>(s.frames),
      static_cast<unsigned long long>(s.blank_lines),
      static_cast<unsigned long long>(s.comment_lines),
      static_cast<unsigned long long>(s.skipped_lines));
  for (const std::string& m : reader.skipped_messages())
    std::fprintf(stderr, "%s\n", m.c_str());
  if (r == ReadResult::kError) {
    std::fprintf(stderr, "%s\n", reader.error().c_str());
    return 2;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 3 && std::strcmp(argv[1], "write") == 0) return cmd_write(argv[2]);
  if (argc >= 3 && std::strcmp(argv[1], "record") == 0) return cmd_record(argv[2]);
  if (argc >= 3 && std::strcmp(argv[1], "dump") == 0) {
    bool lenient = false;
    bool per_interface = false;
    for (int k = 3; k < argc; ++k) {
      lenient = lenient || std::strcmp(argv[k], "--lenient") == 0;
      per_interface = per_interface || std::strcmp(argv[k], "--per-interface") == 0;
    }
    return cmd_dump(argv[2], lenient, per_interface);
  }
  std::fprintf(stderr,
               "usage: candump_log_tool write OUT.log | record OUT.log | dump IN.log [--lenient] "
               "[--per-interface]\n");
  return 2;
}
