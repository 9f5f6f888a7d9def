// Task programs of the emulated IRC5: a small RAPID-like language (docs/task-language.md).
//
// One file holds one MODULE, the program of one arm (T_ROB_L = left, T_ROB_R = right), with
// module-level data declarations (robtarget, jointtarget, syncident, tasks) and one
// `PROC main()` of straight-line statements. The language carries what chapter 4 of the thesis
// adds to RAPID: `constType` (one character per TCP coordinate, "3" hard, "2" skill, "1" soft),
// `activateCollAvSystem`, the flags robTransReq / robTransAll / robTaskCompl / taskStart, plus
// MoveL / MoveJ / MoveAbsJ and the MultiMove synchronisation SyncMoveOn / SyncMoveOff /
// WaitSyncTask for dual-arm skills (section 6.4).
//
// Init-time code: parsing and checking use std::string / std::vector and throw
// TaskProgramError ("file:line:col: message"). The result, Program, is flat and indexable so a
// cyclic emulator can step through it without further allocation: statements in program order
// with resolved target indices, and the skill table (each constType assignment starts a skill).
#pragma once

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace tcss::sim {

/// A position in a program file: 1-based line and column (columns count bytes).
struct SourceLoc {
  int line = 0;
  int col = 0;
};

/// Thrown for the first lexical, syntax or semantic error; what() is "file:line:col: message".
class TaskProgramError : public std::runtime_error {
 public:
  TaskProgramError(std::string file, SourceLoc loc, std::string message);
  [[nodiscard]] const std::string& file() const noexcept { return file_; }
  [[nodiscard]] SourceLoc loc() const noexcept { return loc_; }
  [[nodiscard]] const std::string& message() const noexcept { return message_; }

 private:
  std::string file_;
  SourceLoc loc_;
  std::string message_;
};

/// Constraint class of one TCP coordinate, as the constType characters encode them
/// (section 4.4.1: "3" hard, "2" skill, "1" soft). The swivel angle is always null.
enum class ConstraintClass : std::uint8_t { kSoft = 1, kSkill = 2, kHard = 3 };

/// The six characters of a constType (or relType) string, one per TCP coordinate
/// [x y z rx ry rz] of eq. (5.24) without the swivel.
struct ConstraintTypes {
  std::array<ConstraintClass, 6> cls{};
  std::array<char, 7> text{};  ///< the six characters, NUL-terminated
};

/// The protocol flags of section 4.4.1 (plus taskStart of the thesis's example program).
enum class Flag : std::uint8_t {
  kTaskStart,     ///< TRUE once activation is answered; FALSE again once deactivation is
  kRobTransReq,   ///< program: request the transition to the skill of the current constType
  kRobTransAll,   ///< routine: the transition is done, the new skill may start
  kRobTaskCompl,  ///< program: the task is complete, deactivate the avoidance system
};
[[nodiscard]] const char* flag_name(Flag f) noexcept;

enum class StmtKind : std::uint8_t {
  kConstType,     ///< constType := "..."; starts skill `skill`
  kRelType,       ///< relType := "..."; relative-pose types of the current (dual-arm) skill
  kActivate,      ///< activateCollAvSystem;
  kDeactivate,    ///< deactivateCollAvSystem; (= robTaskCompl := TRUE; WaitUntil NOT taskStart;)
  kSetFlag,       ///< <flag> := TRUE|FALSE;
  kWaitUntil,     ///< WaitUntil [NOT] <flag>;
  kWaitTime,      ///< WaitTime <seconds>;
  kMoveL,         ///< MoveL <robtarget>, <speed>, <zone>, tool0;  (Cartesian straight line)
  kMoveJ,         ///< MoveJ <robtarget>, ...;                     (joint interpolation)
  kMoveAbsJ,      ///< MoveAbsJ <jointtarget>, ...;                (joint interpolation)
  kSyncMoveOn,    ///< SyncMoveOn <syncident>, <tasks>;
  kSyncMoveOff,   ///< SyncMoveOff <syncident>;
  kWaitSyncTask,  ///< WaitSyncTask <syncident>, <tasks>;
};
[[nodiscard]] const char* stmt_kind_name(StmtKind k) noexcept;

/// Motion arguments of MoveL / MoveJ / MoveAbsJ.
struct MoveArgs {
  int target = -1;          ///< index into Program::robtargets (MoveL/MoveJ) or ::jointtargets
  double speed_mmps = 0.0;  ///< vN: TCP speed N mm/s; 0 when vmax
  bool vmax = false;        ///< vmax: the fastest the arm allows
  double zone_mm = 0.0;     ///< zN: fly-by zone radius N mm; 0 when fine
  bool fine = false;        ///< fine: stop point
  int sync_id = -1;         ///< \ID:=n inside a SyncMoveOn block, else -1
};

/// One statement of PROC main(), flat: the fields that apply to `kind` are set, the others
/// keep their defaults.
struct Statement {
  StmtKind kind = StmtKind::kWaitTime;
  SourceLoc loc{};
  int skill = -1;  ///< index into Program::skills of the skill it belongs to, -1 before any
  ConstraintTypes types{};       ///< kConstType, kRelType
  Flag flag = Flag::kTaskStart;  ///< kSetFlag, kWaitUntil
  bool value = true;             ///< kSetFlag: the value; kWaitUntil: false when NOT <flag>
  double wait_s = 0.0;           ///< kWaitTime
  MoveArgs move{};               ///< kMoveL, kMoveJ, kMoveAbsJ
  int syncident = -1;            ///< kSync*, kWaitSyncTask: index into Program::syncidents
  int tasks = -1;                ///< kSyncMoveOn, kWaitSyncTask: index into Program::task_lists
  bool in_sync = false;          ///< true for moves inside a SyncMoveOn ... SyncMoveOff block
};

/// `CONST robtarget name := [[x, y, z], [q1, q2, q3, q4]];`, base frame, mm, unit quaternion
/// with q1 the scalar part (RAPID order).
struct RobTarget {
  std::string name;
  SourceLoc loc{};
  std::array<double, 3> pos_mm{};
  std::array<double, 4> quat_wxyz{};
};

/// `CONST jointtarget name := [[q1, ..., q7]];`, degrees, in kinematic-chain order.
struct JointTarget {
  std::string name;
  SourceLoc loc{};
  std::array<double, 7> q_deg{};
};

/// `VAR syncident name;`
struct SyncIdent {
  std::string name;
  SourceLoc loc{};
};

/// `PERS tasks name{2} := [["T_ROB_L"], ["T_ROB_R"]];`
struct TaskList {
  std::string name;
  SourceLoc loc{};
  std::vector<std::string> tasks;
};

/// A skill: it starts at a constType assignment and lasts until the next one.
struct Skill {
  int number = 0;  ///< 1-based, in program order
  ConstraintTypes types{};
  bool has_rel = false;  ///< relType given (dual-arm skill, section 6.4)
  ConstraintTypes rel{};
  SourceLoc rel_loc{};      ///< the relType assignment when has_rel
  SourceLoc loc{};          ///< the constType assignment
  int first_statement = 0;  ///< index of the constType statement
  int end_statement = 0;    ///< one past the skill's last statement
  bool dual_arm = false;    ///< contains a SyncMoveOn ... SyncMoveOff block
};

/// One arm's program, checked on its own.
struct Program {
  std::string file;
  std::string module;  ///< T_ROB_L or T_ROB_R (canonical spelling)
  int arm = 0;         ///< 0 = left (T_ROB_L), 1 = right (T_ROB_R)
  SourceLoc module_loc{};
  std::vector<RobTarget> robtargets;
  std::vector<JointTarget> jointtargets;
  std::vector<SyncIdent> syncidents;
  std::vector<TaskList> task_lists;
  std::vector<Statement> statements;  ///< PROC main() in order
  std::vector<Skill> skills;
  SourceLoc endproc_loc{};
};

/// Parses and checks one program text (one MODULE). Throws TaskProgramError on the first error.
[[nodiscard]] Program parse_task_program(std::string_view source, const std::string& file);

/// Reads `path` and parses it; an unreadable file is reported as path:0:0.
[[nodiscard]] Program load_task_program(const std::string& path);

/// Cross-program checks of programs meant to run together (at most one per arm): task lists
/// name given modules, both arms meet the same WaitSyncTask / SyncMoveOn / SyncMoveOff points
/// in the same order, synchronised moves pair up by \ID, dual-arm skills agree on relType.
/// Throws TaskProgramError on the first problem.
void check_task_set(const std::vector<Program>& programs);

/// `file: MODULE: skill 1 "222111" (line 12), skill 2 "222331" rel "333333" (line 30), ...`
[[nodiscard]] std::string format_skills(const Program& p);

}  // namespace tcss::sim
