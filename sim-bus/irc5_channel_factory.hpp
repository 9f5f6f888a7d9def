// Selecting the implementation of the IRC5's Instruction/value/string channels
// (irc5_channels.hpp) by name, for tcss-irc5 --channels NAME. Init-time code.
//
//   fake  the in-process cooperative external computer (irc5_fake_server.hpp)
//   can   the channels as frames on the controller bus: not part of this build; selecting it
//         fails with "--channels can: not available in this build"
#pragma once

#include <memory>
#include <string>

#include "sim/irc5_channels.hpp"
#include "sim/irc5_fake_server.hpp"

namespace tcss::sim {

/// The channel implementation named `name`, or nullptr with `error` set to one sentence.
/// `script` configures the fake.
[[nodiscard]] inline std::unique_ptr<Irc5Channels> make_irc5_channels(
    const std::string& name, const FakeServerScript& script, std::string& error) {
  if (name == "fake") return std::make_unique<CooperativeFakeServer>(script);
  if (name == "can") {
    error = "--channels can: the CAN channels are opened on the controller bus by --run";
    return nullptr;
  }
  error = "--channels must be fake or can";
  return nullptr;
}

}  // namespace tcss::sim
