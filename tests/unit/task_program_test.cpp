// Task-program language: every statement kind parses into the flat program, every error kind
// points at its exact line:col, and the shipped programs list their skills in program order.
#include "sim/task_program.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace tcss::sim {
namespace {

// Module prelude: the body of PROC main() starts on line 6, so body line i is file line 5 + i.
std::string wrap(const std::string& body, const std::string& module = "T_ROB_L") {
  return "MODULE " + module +
         "\n"
         "  CONST robtarget p1 := [[400, 200, 200], [0, 0, 1, 0]];\n"
         "  CONST robtarget p2 := [[450, 200, 200], [0, 0, 1, 0]];\n"
         "  CONST jointtarget home := [[0, -130, -135, 30, 0, 40, 0]];\n"
         "  PROC main()\n" +
         body + "  ENDPROC\nENDMODULE\n";
}

const char* const kActive =
    "constType := \"222111\";\n"
    "activateCollAvSystem;\n"
    "WaitUntil taskStart;\n";  // body lines 1-3 (file lines 6-8)

struct ErrorCase {
  const char* name;
  std::string source;
  int line;
  int col;
  const char* contains;
};

void expect_error(const ErrorCase& c) {
  SCOPED_TRACE(c.name);
  try {
    (void)parse_task_program(c.source, "f.mod");
    ADD_FAILURE() << "no error for case " << c.name;
  } catch (const TaskProgramError& e) {
    EXPECT_EQ(e.loc().line, c.line) << e.what();
    EXPECT_EQ(e.loc().col, c.col) << e.what();
    EXPECT_NE(e.message().find(c.contains), std::string::npos) << e.what();
    const std::string prefix =
        "f.mod:" + std::to_string(c.line) + ":" + std::to_string(c.col) + ": ";
    EXPECT_EQ(std::string(e.what()).rfind(prefix, 0), 0u) << e.what();
  }
}

TEST(TaskProgram, ThesisExampleProgramOfSection441ParsesAsWritten) {
  // GIVEN the two-skill example program of section 4.4.1 in a module
  const std::string src = wrap(
      "constType := \"222111\";\n"
      "activateCollAvSystem;\n"
      "WaitUntil taskStart;\n"
      "MoveL p1, v100, z15, tool0;\n"
      "\n"
      "constType := \"222331\";\n"
      "robTransReq := TRUE;\n"
      "WaitUntil robTransAll;\n"
      "robTransAll := FALSE;\n"
      "MoveL p2, v100, z15, tool0;\n"
      "\n"
      "robTaskCompl := TRUE;\n",
      "T_ROB_R");
  // WHEN parsed
  const Program p = parse_task_program(src, "example.mod");
  // THEN it is the right arm's program with two skills and the statements in order
  EXPECT_EQ(p.arm, 1);
  EXPECT_EQ(p.module, "T_ROB_R");
  ASSERT_EQ(p.skills.size(), 2u);
  EXPECT_STREQ(p.skills[0].types.text.data(), "222111");
  EXPECT_STREQ(p.skills[1].types.text.data(), "222331");
  EXPECT_EQ(p.skills[0].loc.line, 6);
  EXPECT_EQ(p.skills[1].loc.line, 11);
  EXPECT_EQ(p.skills[1].types.cls[3], ConstraintClass::kHard);
  EXPECT_EQ(p.skills[1].types.cls[5], ConstraintClass::kSoft);
  EXPECT_EQ(p.skills[1].types.cls[0], ConstraintClass::kSkill);
  const std::vector<StmtKind> kinds = {
      StmtKind::kConstType, StmtKind::kActivate, StmtKind::kWaitUntil, StmtKind::kMoveL,
      StmtKind::kConstType, StmtKind::kSetFlag,  StmtKind::kWaitUntil, StmtKind::kSetFlag,
      StmtKind::kMoveL,     StmtKind::kSetFlag};
  ASSERT_EQ(p.statements.size(), kinds.size());
  for (std::size_t k = 0; k < kinds.size(); ++k)
    EXPECT_EQ(p.statements[k].kind, kinds[k]) << k;
  EXPECT_EQ(p.statements[3].move.target, 0);
  EXPECT_EQ(p.statements[8].move.target, 1);
  EXPECT_EQ(p.statements[3].skill, 0);
  EXPECT_EQ(p.statements[8].skill, 1);
  EXPECT_EQ(p.skills[0].first_statement, 0);
  EXPECT_EQ(p.skills[0].end_statement, 4);
  EXPECT_EQ(p.skills[1].end_statement, 10);
  EXPECT_EQ(format_skills(p),
            "example.mod: T_ROB_R: skill 1 \"222111\" (line 6), skill 2 \"222331\" (line 11)");
}

TEST(TaskProgram, EveryStatementKindFillsItsFields) {
  // GIVEN a left-arm program using every statement kind, in mixed case, with comments
  const std::string left =
      "module t_rob_l  ! RAPID is case-insensitive\n"
      "  CONST robtarget p1 := [[400, 200, 200], [0, 0, 1, 0]];\n"
      "  PERS robtarget p2 := [[4.5e2, 2E2, -2.5], [0.7071068, 0, 0.7071068, 0]];\n"
      "  VAR jointtarget home := [[0, -130, -135, 30, 0, 40, 0]];\n"
      "  VAR syncident s_on;\n"
      "  VAR syncident s_off;\n"
      "  VAR syncident s_wait;\n"
      "  PERS tasks arms{2} := [[\"T_ROB_L\"], [\"T_ROB_R\"]];\n"
      "  proc MAIN()\n"
      "    MoveAbsJ home, vmax, fine, tool0;  ! before activation: pass-through\n"  // 10
      "    CONSTTYPE := \"222111\";\n"
      "    ActivateCollAvSystem;\n"
      "    waituntil TaskStart;\n"
      "    MoveJ p1, v200, z50, tool0;\n"
      "    WaitTime 0.25;\n"  // 15
      "    WaitSyncTask s_wait, arms;\n"
      "    constType := \"222331\";\n"
      "    relType := \"333333\";\n"
      "    robTransReq := TRUE;\n"
      "    WaitUntil NOT robTransReq;\n"  // 20
      "    robTransAll := FALSE;\n"
      "    SyncMoveOn s_on, arms;\n"
      "    MoveL p2 \\ID:=10, v50, z0, tool0;\n"
      "    SyncMoveOff s_off;\n"
      "    deactivateCollAvSystem;\n"  // 25
      "    MoveL p1, v7000, z200, tool0;  ! after deactivation: pass-through\n"
      "  ENDPROC\n"
      "ENDMODULE\n";
  // WHEN parsed
  const Program p = parse_task_program(left, "left.mod");
  // THEN every statement carries its fields
  EXPECT_EQ(p.arm, 0);
  ASSERT_EQ(p.robtargets.size(), 2u);
  EXPECT_DOUBLE_EQ(p.robtargets[1].pos_mm[0], 450.0);
  EXPECT_DOUBLE_EQ(p.robtargets[1].pos_mm[1], 200.0);
  EXPECT_DOUBLE_EQ(p.robtargets[1].pos_mm[2], -2.5);
  EXPECT_DOUBLE_EQ(p.robtargets[1].quat_wxyz[2], 0.7071068);
  ASSERT_EQ(p.jointtargets.size(), 1u);
  EXPECT_DOUBLE_EQ(p.jointtargets[0].q_deg[2], -135.0);
  ASSERT_EQ(p.syncidents.size(), 3u);
  ASSERT_EQ(p.task_lists.size(), 1u);
  EXPECT_EQ(p.task_lists[0].tasks, (std::vector<std::string>{"T_ROB_L", "T_ROB_R"}));
  const auto& s = p.statements;
  ASSERT_EQ(s.size(), 17u);
  EXPECT_EQ(s[0].kind, StmtKind::kMoveAbsJ);
  EXPECT_EQ(s[0].loc.line, 10);
  EXPECT_EQ(s[0].loc.col, 5);
  EXPECT_EQ(s[0].skill, -1);
  EXPECT_TRUE(s[0].move.vmax);
  EXPECT_TRUE(s[0].move.fine);
  EXPECT_EQ(s[0].move.target, 0);
  EXPECT_EQ(s[1].kind, StmtKind::kConstType);
  EXPECT_EQ(s[2].kind, StmtKind::kActivate);
  EXPECT_EQ(s[3].kind, StmtKind::kWaitUntil);
  EXPECT_EQ(s[3].flag, Flag::kTaskStart);
  EXPECT_TRUE(s[3].value);
  EXPECT_EQ(s[4].kind, StmtKind::kMoveJ);
  EXPECT_DOUBLE_EQ(s[4].move.speed_mmps, 200.0);
  EXPECT_DOUBLE_EQ(s[4].move.zone_mm, 50.0);
  EXPECT_FALSE(s[4].move.fine);
  EXPECT_EQ(s[4].move.sync_id, -1);
  EXPECT_EQ(s[5].kind, StmtKind::kWaitTime);
  EXPECT_DOUBLE_EQ(s[5].wait_s, 0.25);
  EXPECT_EQ(s[6].kind, StmtKind::kWaitSyncTask);
  EXPECT_EQ(s[6].syncident, 2);
  EXPECT_EQ(s[6].tasks, 0);
  EXPECT_EQ(s[8].kind, StmtKind::kRelType);
  EXPECT_STREQ(s[8].types.text.data(), "333333");
  EXPECT_EQ(s[9].kind, StmtKind::kSetFlag);
  EXPECT_EQ(s[9].flag, Flag::kRobTransReq);
  EXPECT_TRUE(s[9].value);
  EXPECT_EQ(s[10].kind, StmtKind::kWaitUntil);
  EXPECT_EQ(s[10].flag, Flag::kRobTransReq);
  EXPECT_FALSE(s[10].value);  // NOT
  EXPECT_EQ(s[11].flag, Flag::kRobTransAll);
  EXPECT_FALSE(s[11].value);
  EXPECT_EQ(s[12].kind, StmtKind::kSyncMoveOn);
  EXPECT_EQ(s[12].syncident, 0);
  EXPECT_EQ(s[13].kind, StmtKind::kMoveL);
  EXPECT_EQ(s[13].move.sync_id, 10);
  EXPECT_TRUE(s[13].in_sync);
  EXPECT_DOUBLE_EQ(s[13].move.zone_mm, 0.0);
  EXPECT_FALSE(s[13].move.fine);
  EXPECT_EQ(s[13].move.target, 1);
  EXPECT_EQ(s[14].kind, StmtKind::kSyncMoveOff);
  EXPECT_EQ(s[14].syncident, 1);
  EXPECT_EQ(s[15].kind, StmtKind::kDeactivate);
  EXPECT_EQ(s[16].kind, StmtKind::kMoveL);
  EXPECT_FALSE(s[16].in_sync);
  EXPECT_DOUBLE_EQ(s[16].move.speed_mmps, 7000.0);
  EXPECT_DOUBLE_EQ(s[16].move.zone_mm, 200.0);
  ASSERT_EQ(p.skills.size(), 2u);
  EXPECT_FALSE(p.skills[0].dual_arm);
  EXPECT_TRUE(p.skills[1].dual_arm);
  EXPECT_TRUE(p.skills[1].has_rel);
  EXPECT_STREQ(p.skills[1].rel.text.data(), "333333");
  EXPECT_EQ(p.skills[1].rel_loc.line, 18);
  EXPECT_EQ(s[16].skill, 1);
  EXPECT_EQ(format_skills(p),
            "left.mod: T_ROB_L: skill 1 \"222111\" (line 11), skill 2 \"222331\" rel \"333333\" "
            "(line 17)");
}

TEST(TaskProgram, EachErrorKindPointsAtItsLineAndColumn) {
  const std::string a = kActive;
  const std::string end = "robTaskCompl := TRUE;\n";
  const std::vector<ErrorCase> cases = {
      // lexical
      {"unexpected character", wrap("constType := \"222111\"; @\n"), 6, 24,
       "unexpected character '@'"},
      {"unterminated string", wrap("constType := \"222111;\n"), 6, 14, "unterminated string"},
      {"malformed number",
       "MODULE T_ROB_L\n  CONST robtarget p1 := [[400.5.1, 0, 0], [1, 0, 0, 0]];\n", 2, 27,
       "malformed number '400.5.1'"},
      {"'=' for ':='", wrap("constType = \"222111\";\n"), 6, 11, "assignment is written ':='"},
      // syntax
      {"missing ';' at end of line", wrap(a + "MoveL p1, v100, z10, tool0\n" + end), 9, 27,
       "expected ';' at the end of the MoveL instruction"},
      {"missing ';' after no-argument instruction",
       wrap("constType := \"222111\";\nactivateCollAvSystem\nWaitUntil taskStart;\n"), 7, 21,
       "expected ';' after activateCollAvSystem"},
      {"unknown instruction with suggestion", wrap(a + "MovL p1, v100, z10, tool0;\n" + end), 9, 1,
       "unknown instruction 'MovL'; did you mean MoveL?"},
      {"unknown instruction", wrap(a + "Frobnicate;\n" + end), 9, 1,
       "unknown instruction 'Frobnicate'; see docs/task-language.md"},
      {"routine instruction", wrap(a + "StopMove;\n" + end), 9, 1,
       "belongs to the interrupt-driven communication routine"},
      {"unknown variable", wrap(a + "robTransReg := TRUE;\n" + end), 9, 1,
       "did you mean robTransReq?"},
      {"flag needs TRUE/FALSE", wrap(a + "robTaskCompl := 1;\n"), 9, 17, "assign TRUE or FALSE"},
      {"WaitUntil unknown flag", wrap(a + "WaitUntil robTransAl;\n"), 9, 11,
       "did you mean robTransAll?"},
      {"wrong arity, too few", wrap(a + "MoveL p1, v100, z10;\n" + end), 9, 1,
       "MoveL takes 4 arguments (target, speed, zone, tool), found 3"},
      {"wrong arity, too many", wrap(a + "MoveL p1, v100, z10, tool0, tool0;\n" + end), 9, 29,
       "found 5"},
      {"WaitTime negative", wrap(a + "WaitTime -1;\n" + end), 9, 10, "from 0 to 3600"},
      {"speed", wrap(a + "MoveL p1, v8000, z10, tool0;\n" + end), 9, 11, "or vmax"},
      {"zone", wrap(a + "MoveL p1, v100, z300, tool0;\n" + end), 9, 17, "or fine"},
      {"tool", wrap(a + "MoveL p1, v100, z10, tGripper;\n" + end), 9, 22, "write tool0"},
      {"unknown optional argument", wrap(a + "MoveL p1 \\V:=100, v100, z10, tool0;\n" + end), 9, 11,
       "only \\ID:=n"},
      {"\\ID outside synchronised mode", wrap(a + "MoveL p1 \\ID:=10, v100, z10, tool0;\n" + end),
       9, 15, "for synchronised moves only"},
      // module structure
      {"empty file", "  ! nothing here\n", 2, 1, "the program is empty"},
      {"no MODULE", "PROC main()\nENDPROC\n", 1, 1, "expected MODULE"},
      {"module names no arm", "MODULE T_ROB_X\nENDMODULE\n", 1, 8, "names no arm"},
      {"no PROC main", "MODULE T_ROB_L\nENDMODULE\n", 2, 1, "has no PROC main()"},
      {"other PROC", "MODULE T_ROB_L\n  PROC pick()\n  ENDPROC\nENDMODULE\n", 2, 8,
       "only PROC main() is supported"},
      {"missing ENDPROC", "MODULE T_ROB_L\n  PROC main()\nENDMODULE\n", 3, 1, "missing ENDPROC"},
      {"missing ENDMODULE", "MODULE T_ROB_L\n  PROC main()\n  ENDPROC\n", 4, 1,
       "missing ENDMODULE"},
      {"second module", wrap("") + "MODULE T_ROB_R\n", 8, 1, "exactly one module"},
      {"statement at module level", "MODULE T_ROB_L\nconstType := \"222111\";\n", 2, 1,
       "belong inside PROC main()"},
      // declarations
      {"unknown data type", "MODULE T_ROB_L\n  CONST robtraget p := [[0, 0, 0], [1, 0, 0, 0]];\n",
       2, 9, "did you mean robtarget?"},
      {"duplicate declaration",
       "MODULE T_ROB_L\n  CONST robtarget p := [[0, 0, 0], [1, 0, 0, 0]];\n"
       "  CONST jointtarget P := [[0, 0, 0, 0, 0, 0, 0]];\n",
       3, 21, "already declared at line 2"},
      {"built-in name", "MODULE T_ROB_L\n  VAR syncident robTransReq;\n", 2, 17, "is built in"},
      {"robtarget position arity",
       "MODULE T_ROB_L\n  CONST robtarget p := [[400, 200], [1, 0, 0, 0]];\n", 2, 25,
       "needs 3 numbers [x, y, z] in mm, found 2"},
      {"value nested too deeply", "MODULE T_ROB_L\n  CONST robtarget p := [[[[[[1]]]]]];\n", 2, 29,
       "nested too deeply"},
      {"robtarget components", "MODULE T_ROB_L\n  CONST robtarget p := [[400, 200, 100]];\n", 2, 24,
       "found 1 components"},
      {"quaternion not unit",
       "MODULE T_ROB_L\n  CONST robtarget p := [[400, 200, 100], [1, 1, 0, 0]];\n", 2, 42,
       "not a unit quaternion"},
      {"jointtarget arity", "MODULE T_ROB_L\n  CONST jointtarget h := [[0, 0, 0, 0, 0, 0]];\n", 2,
       27, "needs 7 numbers"},
      {"syncident must be VAR", "MODULE T_ROB_L\n  CONST syncident s;\n", 2, 3, "declared VAR"},
      {"tasks must be PERS",
       "MODULE T_ROB_L\n  VAR tasks t{2} := [[\"T_ROB_L\"], [\"T_ROB_R\"]];\n", 2, 3,
       "declared PERS"},
      {"task not an arm", "MODULE T_ROB_L\n  PERS tasks t{2} := [[\"T_ROB_L\"], [\"T_ROB_X\"]];\n",
       2, 37, "not an arm task"},
      // names
      {"undeclared target", wrap(a + "MoveL p3, v100, z10, tool0;\n" + end), 9, 7,
       "undeclared target 'p3'; did you mean p1?"},
      {"undeclared target, no suggestion", wrap(a + "MoveL farpoint, v100, z10, tool0;\n" + end), 9,
       7, "declare it at module level"},
      {"target of the wrong type", wrap(a + "MoveJ home, v100, z10, tool0;\n" + end), 9, 7,
       "use MoveAbsJ home"},
      {"undeclared syncident", wrap(a + "SyncMoveOff s1;\n" + end), 9, 13,
       "undeclared syncident 's1'"},
      // constType
      {"constType length", wrap("constType := \"2221\";\n"), 6, 14, "needs 6 characters"},
      {"constType character", wrap("constType := \"222141\";\n"), 6, 19,
       "invalid constraint type '4' for ry"},
      {"constType not a string", wrap("constType := 222111;\n"), 6, 14, "takes a string"},
      // protocol
      {"constType never activated", wrap("constType := \"222111\";\nMoveL p1, v100, z10, tool0;\n"),
       6, 1, "never activated"},
      {"activation without constType", wrap("activateCollAvSystem;\n"), 6, 1, "assign constType"},
      {"activated twice", wrap(a + "activateCollAvSystem;\n" + end), 9, 1, "already activated"},
      {"move before active",
       wrap("constType := \"222111\";\nactivateCollAvSystem;\nMoveL p1, v100, z10, tool0;\n"), 8, 1,
       "add WaitUntil taskStart;"},
      {"move of an unrequested skill",
       wrap(a + "constType := \"233333\";\nMoveL p1, v100, z10, tool0;\n" + end), 10, 1,
       "has not been requested"},
      {"move during a pending transition",
       wrap(a + "constType := \"233333\";\nrobTransReq := TRUE;\nMoveL p1, v100, z10, tool0;\n" +
            end),
       11, 1, "add WaitUntil robTransAll;"},
      {"transition without a new skill", wrap(a + "robTransReq := TRUE;\n" + end), 9, 1,
       "no new skill"},
      {"transition before activation", wrap("constType := \"222111\";\nrobTransReq := TRUE;\n"), 7,
       1, "needs the collision avoidance system active"},
      {"robTransAll not reset",
       wrap(a +
            "constType := \"233333\";\nrobTransReq := TRUE;\nWaitUntil robTransAll;\n"
            "constType := \"222331\";\nrobTransReq := TRUE;\n" +
            end),
       13, 1, "reset it first with robTransAll := FALSE;"},
      {"wait that can never end", wrap(a + "WaitUntil robTransAll;\n" + end), 9, 1,
       "can never end: no skill transition is requested"},
      {"wait racing with a pending transition",
       wrap(a + "constType := \"233333\";\nrobTransReq := TRUE;\nWaitUntil NOT robTransAll;\n" +
            end),
       11, 1, "wait on robTransAll instead"},
      {"wait on robTransReq", wrap(a + "WaitUntil robTransReq;\n" + end), 9, 1,
       "only the program sets robTransReq"},
      {"wait on taskStart before activation", wrap("WaitUntil taskStart;\n"), 6, 1,
       "can never end"},
      {"program sets taskStart", wrap(a + "taskStart := TRUE;\n" + end), 9, 1,
       "set by the communication routine"},
      {"program sets robTransAll", wrap(a + "robTransAll := TRUE;\n" + end), 9, 1,
       "only resets it"},
      {"program clears robTransReq", wrap(a + "robTransReq := FALSE;\n" + end), 9, 1,
       "only sets it TRUE"},
      {"ends active", wrap(a), 9, 3, "end the task with robTaskCompl := TRUE;"},
      {"move while deactivating", wrap(a + end + "MoveL p1, v100, z10, tool0;\n"), 10, 1,
       "WaitUntil NOT taskStart;"},
      {"deactivation never activated", wrap("robTaskCompl := TRUE;\n"), 6, 1, "never activated"},
      // dual-arm structure
      {"relType without a sync block",
       wrap(a +
            "constType := \"222331\";\nrelType := \"333333\";\nrobTransReq := TRUE;\n"
            "WaitUntil robTransAll;\nrobTransAll := FALSE;\nconstType := \"222111\";\n"
            "robTransReq := TRUE;\nWaitUntil robTransAll;\n" +
            end),
       10, 1, "has no SyncMoveOn block"},
      {"relType after the request",
       wrap(a + "constType := \"222331\";\nrobTransReq := TRUE;\nrelType := \"333333\";\n" + end),
       11, 1, "before skill 2 is requested"},
      {"SyncMoveOff without SyncMoveOn",
       "MODULE T_ROB_L\n  VAR syncident s;\n  PROC main()\n    SyncMoveOff s;\n  ENDPROC\n"
       "ENDMODULE\n",
       4, 5, "without a preceding SyncMoveOn"},
      {"ends in sync",
       "MODULE T_ROB_L\n  VAR syncident s;\n  PERS tasks t{2} := [[\"T_ROB_L\"], [\"T_ROB_R\"]];\n"
       "  PROC main()\n    SyncMoveOn s, t;\n  ENDPROC\nENDMODULE\n",
       6, 3, "add SyncMoveOff before ENDPROC"},
      {"move in sync without \\ID",
       "MODULE T_ROB_L\n  CONST robtarget p := [[400, 0, 0], [1, 0, 0, 0]];\n  VAR syncident s;\n"
       "  PERS tasks t{2} := [[\"T_ROB_L\"], [\"T_ROB_R\"]];\n"
       "  PROC main()\n    SyncMoveOn s, t;\n    MoveL p, v10, fine, tool0;\n"
       "    SyncMoveOff s;\n  ENDPROC\nENDMODULE\n",
       7, 5, "needs a move identifier"},
      {"constType inside sync",
       "MODULE T_ROB_L\n  VAR syncident s;\n  PERS tasks t{2} := [[\"T_ROB_L\"], [\"T_ROB_R\"]];\n"
       "  PROC main()\n    SyncMoveOn s, t;\n    constType := \"222111\";\n  ENDPROC\nENDMODULE\n",
       6, 5, "cannot change inside the SyncMoveOn block"},
      {"dual-arm skill without relType",
       "MODULE T_ROB_L\n  VAR syncident s;\n  PERS tasks t{2} := [[\"T_ROB_L\"], [\"T_ROB_R\"]];\n"
       "  PROC main()\n    constType := \"222331\";\n    activateCollAvSystem;\n"
       "    WaitUntil taskStart;\n    SyncMoveOn s, t;\n    SyncMoveOff s;\n"
       "    robTaskCompl := TRUE;\n  ENDPROC\nENDMODULE\n",
       8, 5, "add relType := \"333333\";"},
      {"task list without this arm",
       "MODULE T_ROB_L\n  VAR syncident s;\n  PERS tasks t{1} := [[\"T_ROB_R\"]];\n"
       "  PROC main()\n    WaitSyncTask s, t;\n  ENDPROC\nENDMODULE\n",
       5, 21, "must name both arm tasks"},
  };
  for (const auto& c : cases)
    expect_error(c);
}

// ---- shipped programs

struct Expected {
  const char* text;
  const char* rel;  // nullptr when the skill has no relative-pose constraint
};

Program load_shipped(const std::string& name) {
  return load_task_program(std::string(TCSS_SOURCE_DIR) + "/tasks/" + name);
}

void expect_skills(const Program& p, const std::vector<Expected>& want) {
  SCOPED_TRACE(p.file);
  ASSERT_EQ(p.skills.size(), want.size());
  int last_line = 0;
  for (std::size_t k = 0; k < want.size(); ++k) {
    EXPECT_EQ(p.skills[k].number, static_cast<int>(k) + 1);
    EXPECT_STREQ(p.skills[k].types.text.data(), want[k].text) << "skill " << k + 1;
    EXPECT_EQ(p.skills[k].has_rel, want[k].rel != nullptr) << "skill " << k + 1;
    if (want[k].rel != nullptr) {
      EXPECT_STREQ(p.skills[k].rel.text.data(), want[k].rel);
    }
    EXPECT_GT(p.skills[k].loc.line, last_line) << "skills are listed in program order";
    last_line = p.skills[k].loc.line;
  }
}

TEST(ShippedTasks, PalletisingHasTheFiveSkillsOfSection25) {
  // Tables of section 2.5.2: approach, insertion, displacement, de-insertion, return.
  const Program p = load_shipped("palletising.mod");
  check_task_set({p});
  expect_skills(p, {{"222111", nullptr},
                    {"233333", nullptr},
                    {"222331", nullptr},
                    {"233333", nullptr},
                    {"222111", nullptr}});
  // The forks slide in along x only, the axis of the prismatic pair of Fig. 2.12.
  const auto& s = p.statements;
  const auto pos_of = [&](int k) {
    return p.robtargets[static_cast<std::size_t>(s[static_cast<std::size_t>(k)].move.target)]
        .pos_mm;
  };
  int last_move = -1;
  int checked = 0;
  for (int k = 0; k < p.skills[1].end_statement; ++k) {
    const StmtKind kind = s[static_cast<std::size_t>(k)].kind;
    if (kind != StmtKind::kMoveL && kind != StmtKind::kMoveJ) continue;
    if (k < p.skills[1].first_statement || last_move < 0) {
      last_move = k;
      continue;
    }
    const auto to = pos_of(k);
    const auto from = pos_of(last_move);
    last_move = k;
    ++checked;
    EXPECT_NE(to[0], from[0]);
    EXPECT_EQ(to[1], from[1]);
    EXPECT_EQ(to[2], from[2]);
  }
  EXPECT_EQ(checked, 1);
}

TEST(ShippedTasks, EmergencyStopButtonHasTheTwoSkillsOfSection533) {
  const Program p = load_shipped("estop_button.mod");
  check_task_set({p});
  EXPECT_EQ(p.arm, 1);  // the thesis applies the system to the right arm
  expect_skills(p, {{"222111", nullptr}, {"333331", nullptr}});
}

TEST(ShippedTasks, TrayPickAndPlaceSynchronisesTheArmsForTheLift) {
  const Program l = load_shipped("tray_left.mod");
  const Program r = load_shipped("tray_right.mod");
  check_task_set({l, r});
  EXPECT_EQ(l.arm, 0);
  EXPECT_EQ(r.arm, 1);
  for (const Program* p : {&l, &r}) {
    expect_skills(*p, {{"222111", nullptr}, {"222331", "333333"}, {"222111", nullptr}});
    EXPECT_FALSE(p->skills[0].dual_arm);
    EXPECT_TRUE(p->skills[1].dual_arm);
    EXPECT_FALSE(p->skills[2].dual_arm);
  }
  // The relative pose of the grippers is the same at every synchronised target (rigid tray).
  std::vector<std::array<double, 3>> rel;
  for (std::size_t k = 0; k < l.statements.size(); ++k) {
    if (!l.statements[k].in_sync) continue;
    std::size_t j = 0;
    while (
        j < r.statements.size() &&
        !(r.statements[j].in_sync && r.statements[j].move.sync_id == l.statements[k].move.sync_id))
      ++j;
    ASSERT_LT(j, r.statements.size());
    const auto& pl = l.robtargets[static_cast<std::size_t>(l.statements[k].move.target)].pos_mm;
    const auto& pr = r.robtargets[static_cast<std::size_t>(r.statements[j].move.target)].pos_mm;
    rel.push_back({pr[0] - pl[0], pr[1] - pl[1], pr[2] - pl[2]});
  }
  ASSERT_EQ(rel.size(), 3u);
  for (const auto& d : rel)
    EXPECT_EQ(d, rel.front());
}

// ---- checks across the two arms' programs

std::string tray(const char* module, const std::string& on_sync_moves) {
  return std::string("MODULE ") + module +
         "\n"
         "  CONST robtarget a := [[400, 150, 60], [0, 0, 1, 0]];\n"
         "  CONST robtarget b := [[400, 150, 200], [0, 0, 1, 0]];\n"
         "  VAR syncident s_on;\n"
         "  VAR syncident s_off;\n"
         "  PERS tasks arms{2} := [[\"T_ROB_L\"], [\"T_ROB_R\"]];\n"
         "  PROC main()\n"
         "    constType := \"222331\";\n"
         "    relType := \"333333\";\n"
         "    activateCollAvSystem;\n"  // 10
         "    WaitUntil taskStart;\n"
         "    SyncMoveOn s_on, arms;\n" +
         on_sync_moves +  // from line 13
         "    robTaskCompl := TRUE;\n"
         "  ENDPROC\n"
         "ENDMODULE\n";
}

const std::string kSyncMoves =
    "    MoveL a \\ID:=10, v50, fine, tool0;\n"
    "    MoveL b \\ID:=20, v50, fine, tool0;\n"
    "    SyncMoveOff s_off;\n";

void expect_set_error(const std::string& left, const std::string& right, const char* file, int line,
                      int col, const char* contains) {
  SCOPED_TRACE(contains);
  const Program l = parse_task_program(left, "l.mod");
  const Program r = parse_task_program(right, "r.mod");
  try {
    check_task_set({l, r});
    ADD_FAILURE() << "no error";
  } catch (const TaskProgramError& e) {
    EXPECT_EQ(e.file(), file) << e.what();
    EXPECT_EQ(e.loc().line, line) << e.what();
    EXPECT_EQ(e.loc().col, col) << e.what();
    EXPECT_NE(e.message().find(contains), std::string::npos) << e.what();
  }
}

TEST(TaskSet, MatchingArmsPass) {
  const Program l = parse_task_program(tray("T_ROB_L", kSyncMoves), "l.mod");
  const Program r = parse_task_program(tray("T_ROB_R", kSyncMoves), "r.mod");
  EXPECT_NO_THROW(check_task_set({l, r}));
}

TEST(TaskSet, EachCrossArmErrorIsReported) {
  const std::string good_l = tray("T_ROB_L", kSyncMoves);
  // GIVEN a right arm whose SyncMoveOn has no SyncMoveOff (it ends its block with another id)
  std::string r = tray("T_ROB_R", kSyncMoves);
  r.replace(r.find("SyncMoveOff s_off"), 17, "SyncMoveOff s_on");
  expect_set_error(good_l, r, "l.mod", 15, 5, "meets SyncMoveOff s_on");
  // GIVEN a right arm with a different move id
  r = tray("T_ROB_R", kSyncMoves);
  r.replace(r.find("\\ID:=20"), 7, "\\ID:=30");
  expect_set_error(good_l, r, "l.mod", 14, 5, "pairs with \\ID:=30");
  // GIVEN a right arm with one synchronised move less
  r = tray("T_ROB_R",
           "    MoveL a \\ID:=10, v50, fine, tool0;\n"
           "    SyncMoveOff s_off;\n");
  expect_set_error(good_l, r, "l.mod", 14, 5, "has no partner in T_ROB_R");
  // GIVEN a right arm with another relative-pose constraint
  r = tray("T_ROB_R", kSyncMoves);
  r.replace(r.find("\"333333\""), 8, "\"333331\"");
  expect_set_error(good_l, r, "l.mod", 9, 5, "differs from \"333331\"");
  // GIVEN a left arm with an extra sync point at the end
  std::string l = tray("T_ROB_L", kSyncMoves + "    WaitSyncTask s_on, arms;\n");
  expect_set_error(l, tray("T_ROB_R", kSyncMoves), "l.mod", 16, 5,
                   "has no matching WaitSyncTask s_on in T_ROB_R");
  // GIVEN two programs for the same arm
  expect_set_error(good_l, tray("T_ROB_L", kSyncMoves), "r.mod", 1, 1, "already given (l.mod)");
}

TEST(TaskSet, SynchronisingWithAMissingArmIsReported) {
  const Program l = parse_task_program(tray("T_ROB_L", kSyncMoves), "l.mod");
  try {
    check_task_set({l});
    ADD_FAILURE() << "no error";
  } catch (const TaskProgramError& e) {
    EXPECT_EQ(e.loc().line, 12);
    EXPECT_NE(e.message().find("no program for T_ROB_R is given"), std::string::npos) << e.what();
  }
}

TEST(TaskProgram, MutatedProgramsFailOnlyWithALocatedError) {
  // GIVEN the shipped programs with seeded random edits (byte flips, deletions, insertions of
  // punctuation, truncation) WHEN parsed THEN each parses or throws TaskProgramError at a
  // position inside the file, never anything else.
  const std::vector<std::string> names = {"palletising.mod", "estop_button.mod", "tray_left.mod",
                                          "tray_right.mod"};
  const char kInsert[] = "[];,:=\\\"!{}()-+.eE9xZ \n";
  for (const auto& name : names) {
    std::string text;
    {
      std::ifstream in(std::string(TCSS_SOURCE_DIR) + "/tasks/" + name, std::ios::binary);
      std::ostringstream os;
      os << in.rdbuf();
      text = os.str();
    }
    ASSERT_FALSE(text.empty());
    const int lines = static_cast<int>(std::count(text.begin(), text.end(), '\n')) + 1;
    for (std::uint32_t seed = 1; seed <= 300; ++seed) {
      std::mt19937 rng(seed);
      std::string m = text;
      const int edits = 1 + static_cast<int>(rng() % 4);
      for (int e = 0; e < edits && !m.empty(); ++e) {
        const std::size_t at = rng() % m.size();
        switch (rng() % 4) {
          case 0:
            m[at] = static_cast<char>(rng() % 256);
            break;
          case 1:
            m.erase(at, 1 + rng() % 8);
            break;
          case 2:
            m.insert(at, 1, kInsert[rng() % (sizeof(kInsert) - 1)]);
            break;
          default:
            m.resize(at);
            break;
        }
      }
      try {
        (void)parse_task_program(m, name);
      } catch (const TaskProgramError& e) {
        ASSERT_GE(e.loc().line, 1) << "seed " << seed << ": " << e.what();
        ASSERT_LE(e.loc().line, lines + 1) << "seed " << seed << ": " << e.what();
        ASSERT_GE(e.loc().col, 1) << "seed " << seed << ": " << e.what();
        ASSERT_FALSE(e.message().empty()) << "seed " << seed;
      } catch (const std::exception& e) {
        FAIL() << name << " seed " << seed << ": unexpected exception " << e.what();
      }
    }
  }
}

TEST(TaskProgram, UnreadableFileIsReportedWithItsPath) {
  try {
    (void)load_task_program("/nonexistent/x.mod");
    ADD_FAILURE() << "no error";
  } catch (const TaskProgramError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("/nonexistent/x.mod:0:0: cannot open", 0), 0u);
  }
}

}  // namespace
}  // namespace tcss::sim
