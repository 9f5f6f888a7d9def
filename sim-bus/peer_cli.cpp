#include "sim/peer_cli.hpp"

#include "hal/rt_setup.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace tcss::sim {

std::atomic<bool> g_peer_stop{false};

namespace {
extern "C" void on_stop_signal(int) {
  g_peer_stop.store(true, std::memory_order_relaxed);
}
}  // namespace

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

PeerOptions parse_peer_options(int argc, char** argv, const char* prog, const char* what,
                               const char* default_iface) {
  return parse_peer_options(argc, argv, prog, what, default_iface, "", {});
}

PeerOptions parse_peer_options(int argc, char** argv, const char* prog, const char* what,
                               const char* default_iface, const char* extra_help,
                               const ExtraOptionHandler& extra) {
  PeerOptions o;
  o.iface = default_iface;
  std::string transport = "auto";
  auto fail = [&](const std::string& msg) {
    std::fprintf(stderr, "%s: %s\n(see %s --help)\n", prog, msg.c_str(), prog);
    std::exit(2);
  };
  auto number = [&](const std::string& opt, const char* v) {
    char* end = nullptr;
    const double d = std::strtod(v, &end);
    if (end == v || *end != '\0' || d < 0) fail(opt + " needs a non-negative number");
    return d;
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) fail(a + " needs a value");
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      std::printf(
          "usage: %s [options]\n\n%s\n\noptions:\n"
          "  --transport T     socketcan | sim | auto (default auto: socketcan when the\n"
          "                    interface exists, else sim)\n"
          "  --iface NAME      bus to use (default %s)\n"
          "  --duration-s S    run time in seconds (default 10; 0 = until a signal)\n"
          "  --start-delay-s S wait before the first cycle (default 0)\n"
          "  --record FILE     write the set points sent/received as CSV (docs/logs.md)\n"
          "  --priority N      SCHED_FIFO priority (default 70; 0 = normal scheduling)\n"
          "%s"
          "  -h, --help        this text\n",
          prog, what, default_iface, extra_help);
      std::exit(0);
    } else if (a == "--transport") {
      transport = value();
    } else if (a == "--iface") {
      o.iface = value();
    } else if (a == "--duration-s") {
      o.duration_s = number(a, value());
    } else if (a == "--start-delay-s") {
      o.start_delay_s = number(a, value());
    } else if (a == "--record") {
      o.record_path = value();
    } else if (a == "--priority") {
      o.priority = static_cast<int>(number(a, value()));
      if (o.priority > 99) fail("--priority must be 0..99");
    } else if (!extra || !extra(a, [&]() -> const char* { return value(); })) {
      fail("unknown option '" + a + "'");
    }
  }
  if (transport == "auto") {
    o.transport =
        hal::interface_exists(o.iface) ? hal::Transport::kSocketCan : hal::Transport::kSim;
  } else if (!hal::parse_transport(transport, o.transport)) {
    fail("--transport must be socketcan, sim or auto");
  }
  return o;
}

std::string resolve_default_config(const char* rel) {
  struct stat st {};
  if (::stat(rel, &st) == 0) return rel;
  char exe[4096];
  const ssize_t n = ::readlink("/proc/self/exe", exe, sizeof(exe) - 1);
  if (n > 0) {
    exe[n] = '\0';
    std::string dir(exe);
    const std::string p = dir.substr(0, dir.rfind('/')) + "/../../" + rel;
    if (::stat(p.c_str(), &st) == 0) return p;
  }
  return rel;
}

void setup_peer_rt(const PeerOptions& o, const char* prog) {
  hal::RtOptions rt;
  rt.fifo_priority = o.priority;
  rt.lock_memory = o.priority > 0;
  std::string warnings = hal::setup_process_rt(rt).warnings;
  warnings += hal::setup_thread_rt(rt).warnings;
  if (!warnings.empty()) std::fprintf(stderr, "%s: warning: %s\n", prog, warnings.c_str());
}

bool write_setpoint_csv(const std::string& path, const RecordedSetpoint* rows, std::size_t n) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "seq,arm,flags,q0,q1,q2,q3,q4,q5,q6,qd0,qd1,qd2,qd3,qd4,qd5,qd6\n");
  for (std::size_t i = 0; i < n; ++i) {
    const RecordedSetpoint& r = rows[i];
    std::fprintf(f, "%u,%d,%u", r.sample.seq, r.arm, r.sample.flags);
    for (int j = 0; j < 7; ++j)
      std::fprintf(f, ",%d", r.sample.q_urad[j]);
    for (int j = 0; j < 7; ++j)
      std::fprintf(f, ",%d", r.sample.qdot_urad_s[j]);
    std::fprintf(f, "\n");
  }
  return std::fclose(f) == 0;
}

}  // namespace tcss::sim
