// One-sided task limits per arm and skill (docs/skill-limits.md): which coordinate of which
// arm's task vector (eq. 5.24) must stay on one side of a bound while a given skill of the
// arm's program is in force, with the threshold δ of section 6.2.2 (eq. 6.3). The control
// stage hands the limits of the skills in force to the QP law (control/unilateral_limit.hpp);
// the limit only acts while its coordinate is relaxed. Read at init from TOML `[[limit]]`
// tables, in a file of their own (`tcss-firmware --limits FILE`) or in a scenario file.
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "control/robot_model.hpp"
#include "control/unilateral_limit.hpp"

namespace tcss::firmware {

inline constexpr int kMaxSkillLimits = 8;

struct SkillLimit {
  int skill = 1;  ///< the skill's number in the arm's program (1-based, value2 of the protocol)
  control::UnilateralLimitConfig limit{};  ///< arm, coordinate, bound, side, δ (world frame)
};

struct SkillLimits {
  std::array<SkillLimit, kMaxSkillLimits> entries{};
  int count = 0;
  /// Empty string when usable by the control stage, else a sentence (static storage): every
  /// limit valid(), skill >= 1, one limit per arm, skill and coordinate, and at most
  /// control::kMaxUnilateralLimits in force at once (the most of any skill of the left arm
  /// plus the most of any skill of the right arm).
  [[nodiscard]] const char* validate() const noexcept;
};

/// Loaders; never throw. message() is "file:line:col: sentence" on failure, `out` unchanged.
/// The file holds only [[limit]] tables; a section is the [[limit]] tables of a larger
/// document (a scenario file) whose other keys belong to the caller.
[[nodiscard]] control::ModelLoadResult load_skill_limits_file(const std::string& path,
                                                              SkillLimits& out);
[[nodiscard]] control::ModelLoadResult load_skill_limits_string(std::string_view text,
                                                                const std::string& source_name,
                                                                SkillLimits& out);
[[nodiscard]] control::ModelLoadResult load_skill_limits_section(std::string_view text,
                                                                 const std::string& source_name,
                                                                 SkillLimits& out);

/// The limits as a limits file (docs/skill-limits.md) that loads back to the same values
/// (17 significant digits); what a scenario's real-time run hands to tcss-firmware --limits.
[[nodiscard]] std::string format_skill_limits(const SkillLimits& limits);

}  // namespace tcss::firmware
