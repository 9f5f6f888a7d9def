// Command-line plumbing shared by the emulated peers' mains (init and exit time only).
#pragma once

#include <atomic>
#include <cstddef>
#include <functional>
#include <string>

#include "drivers/joint_stream/joint_frame.hpp"

#include "hal/bus_factory.hpp"

namespace tcss::sim {

struct PeerOptions {
  hal::Transport transport = hal::Transport::kSim;
  std::string iface;
  double duration_s = 10.0;  ///< 0: until SIGINT/SIGTERM
  double start_delay_s = 0.0;
  std::string record_path;  ///< CSV of set points sent / received ("" = none)
  int priority = 70;        ///< SCHED_FIFO priority when permitted (0 = normal)
};

/// mlockall + SCHED_FIFO for a peer's main thread; prints one warning if refused.
void setup_peer_rt(const PeerOptions& o, const char* prog);

struct RecordedSetpoint {
  int arm;
  drivers::JointSample sample;
};
/// Writes set points as CSV (docs/logs.md): seq,arm,flags,q0..q6 (µrad),qd0..qd6 (µrad/s).
bool write_setpoint_csv(const std::string& path, const RecordedSetpoint* rows, std::size_t n);

/// Parses the common options; prints usage/errors and exits on bad input or --help.
PeerOptions parse_peer_options(int argc, char** argv, const char* prog, const char* what,
                               const char* default_iface);

/// A peer's own options: called with every option the common set does not know; `value()`
/// takes the option's argument (exits with a message when it is missing). Returns false for an
/// option it does not know either.
using ExtraOptionHandler =
    std::function<bool(const std::string& opt, const std::function<const char*()>& value)>;
/// As above, with the peer's own options (`extra_help` is appended to --help).
PeerOptions parse_peer_options(int argc, char** argv, const char* prog, const char* what,
                               const char* default_iface, const char* extra_help,
                               const ExtraOptionHandler& extra);

/// A default config file (e.g. "config/cell/default.toml"): relative to the current directory,
/// else to the source tree the binary was built in (build/bin/ → ../../); else `rel` itself.
std::string resolve_default_config(const char* rel);

/// Set by SIGINT/SIGTERM once install_stop_handlers() ran.
extern std::atomic<bool> g_peer_stop;
void install_stop_handlers();

}  // namespace tcss::sim
