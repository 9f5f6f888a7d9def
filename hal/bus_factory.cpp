#include "hal/bus_factory.hpp"

#include <sys/stat.h>

#include "hal/sim_can_bus.hpp"
#include "hal/socketcan_bus.hpp"

namespace tcss::hal {

const char* to_string(Transport t) noexcept {
  return t == Transport::kSim ? "sim" : "socketcan";
}

bool parse_transport(const std::string& s, Transport& out) noexcept {
  if (s == "sim") {
    out = Transport::kSim;
    return true;
  }
  if (s == "socketcan") {
    out = Transport::kSocketCan;
    return true;
  }
  return false;
}

bool interface_exists(const std::string& name) {
  struct stat st {};
  return !name.empty() && name.find('/') == std::string::npos &&
         ::stat(("/sys/class/net/" + name).c_str(), &st) == 0;
}

std::unique_ptr<CanBus> open_can_bus(Transport t, const std::string& name, const CanBusOptions& opt,
                                     std::string& error) {
  if (t == Transport::kSim) {
    auto bus = std::make_unique<SimCanBus>();
    if (!bus->open(name, opt)) {
      error = bus->error();
      return nullptr;
    }
    return bus;
  }
  auto bus = std::make_unique<SocketCanBus>();
  if (bus->open(name.c_str(), opt) != SocketCanError::kOk) {
    error = bus->error_message();
    return nullptr;
  }
  return bus;
}

}  // namespace tcss::hal
