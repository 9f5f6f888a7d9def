// Opening a CAN bus by transport and name: init-time only.
#pragma once

#include <memory>
#include <string>

#include "hal/can_bus.hpp"

namespace tcss::hal {

enum class Transport { kSocketCan, kSim };

[[nodiscard]] const char* to_string(Transport t) noexcept;
/// Parses "socketcan" / "sim"; false for anything else.
[[nodiscard]] bool parse_transport(const std::string& s, Transport& out) noexcept;

/// True when a network interface of that name exists (/sys/class/net/<name>).
[[nodiscard]] bool interface_exists(const std::string& name);

/// Opens `name` on transport `t`. On failure returns nullptr and sets `error` to a sentence.
std::unique_ptr<CanBus> open_can_bus(Transport t, const std::string& name, const CanBusOptions& opt,
                                     std::string& error);

}  // namespace tcss::hal
