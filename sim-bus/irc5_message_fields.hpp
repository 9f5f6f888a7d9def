// What the emulated IRC5 puts in the free fields of its channel messages (irc5_channels.hpp),
// beside the Instruction and the strings (docs/irc5-emulator.md). The external computer may
// use them to tell the two arms' requests apart; the answer echoes the request's fields.
#pragma once

#include <cstdint>

namespace tcss::sim {

/// value[0]: the arm a request is for, 0 = left (T_ROB_L), 1 = right (T_ROB_R); a poll is
/// for the whole robot (kPollWholeRobot).
inline constexpr int kValueArm = 0;
/// value[1]: the 1-based number of the skill an activation or transition request starts.
inline constexpr int kValueSkill = 1;
/// value[kValueArm] of a poll: both arms stop and resume together.
inline constexpr std::int32_t kPollWholeRobot = 2;

}  // namespace tcss::sim
