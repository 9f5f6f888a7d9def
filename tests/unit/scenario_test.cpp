// Scenario files and their lockstep runs (docs/scenarios.md): every shipped scenario runs to
// completion with the behaviour it was written for, two runs give the same bytes, and bad
// scenario files are refused with file:line:col and a sentence.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "scenario/lockstep.hpp"
#include "scenario/scenario_file.hpp"

namespace tcss::scenario {
namespace {

std::string source(const std::string& rel) {
  return std::string(TCSS_SOURCE_DIR) + "/" + rel;
}

std::string out_dir(const std::string& tag) {
  return std::string(TCSS_BINARY_DIR) + "/test-out/scenario/" + tag;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Scenario load(const std::string& name) {
  Scenario s;
  const auto r = load_scenario_file(source("scenarios/" + name + ".toml"), s);
  EXPECT_TRUE(r.ok()) << r.message();
  return s;
}

nlohmann::json run(const std::string& name, const std::string& tag) {
  const Scenario s = load(name);
  const RunSummary sum = run_lockstep(s, out_dir(tag));
  const nlohmann::json j = nlohmann::json::parse(slurp(out_dir(tag) + "/summary.json"));
  EXPECT_EQ(j["completed"].get<bool>(), sum.completed);
  EXPECT_EQ(j["scenario"], name);
  EXPECT_EQ(j["mode"], "lockstep");
  EXPECT_EQ(j["deadline_misses"], 0);
  return j;
}

void expect_all_skills_ran(const nlohmann::json& j) {
  for (const char* arm : {"left", "right"}) {
    ASSERT_EQ(j["skills"][arm].size(), 3u) << arm;
    double last_end = 0.0;
    for (const auto& sk : j["skills"][arm]) {
      ASSERT_FALSE(sk["start_s"].is_null()) << arm << " skill " << sk["skill"];
      ASSERT_FALSE(sk["end_s"].is_null()) << arm << " skill " << sk["skill"];
      EXPECT_GE(sk["start_s"].get<double>(), last_end);
      EXPECT_GT(sk["end_s"].get<double>(), sk["start_s"].get<double>());
      last_end = sk["end_s"].get<double>();
    }
    EXPECT_EQ(j["skills"][arm][1]["const_type"], "222331");
    EXPECT_EQ(j["skills"][arm][1]["rel_type"], "333333");
  }
}

// GIVEN the empty cell (the tray task, nobody there)
// WHEN it runs in lockstep
// THEN the task completes, no danger is ever measured, nothing is relaxed or suspended, no
//      fault is raised, and the trace has one row per tick
TEST(Scenario, EmptyCellCompletesAndNeverRelaxes) {
  const nlohmann::json j = run("empty", "empty");
  EXPECT_TRUE(j["completed"].get<bool>());
  expect_all_skills_ran(j);
  EXPECT_GT(j["completion_time_s"].get<double>(), 5.0);
  EXPECT_TRUE(j["min_distance_m"].is_null());
  for (const char* arm : {"left", "right"}) {
    EXPECT_EQ(j["max_danger"][arm].get<double>(), 0.0) << arm;
    EXPECT_EQ(j["relaxed_ticks"][arm], 0) << arm;
    EXPECT_EQ(j["forced_danger_ticks"][arm], 0) << arm;
  }
  EXPECT_EQ(j["suspensions"], 0);
  EXPECT_EQ(j["resumptions"], 0);
  EXPECT_EQ(j["faults"]["firmware_fault_bits"], 0);
  std::ifstream trace(out_dir("empty") + "/trace.csv");
  std::string line;
  int rows = -1;  // the header
  while (std::getline(trace, line))
    ++rows;
  EXPECT_EQ(rows, j["ticks"].get<int>());
  EXPECT_GT(j["frames_logged"].get<int>(), 1000);
}

// GIVEN the default scenario (an operator at the left arm during the dual-arm skill, a
//       visitor at the right later)
// WHEN it runs in lockstep with the QP law
// THEN danger rises above CDF_high, constraints are relaxed, the skill is suspended and
//      resumed as often, nobody is touched, no fault is raised, and the task still completes
TEST(Scenario, DefaultRelaxesSuspendsAndCompletes) {
  const nlohmann::json j = run("default", "default");
  EXPECT_TRUE(j["completed"].get<bool>());
  expect_all_skills_ran(j);
  EXPECT_GT(j["max_danger"]["left"].get<double>(), 3.0);
  EXPECT_GT(j["relaxed_ticks"]["left"].get<int>(), 0);
  EXPECT_GT(j["relaxed_ticks"]["right"].get<int>(), 0);
  EXPECT_GE(j["suspensions"].get<int>(), 1);
  EXPECT_EQ(j["resumptions"], j["suspensions"]);
  EXPECT_GT(j["min_distance_m"].get<double>(), 0.0);
  EXPECT_EQ(j["faults"]["firmware_fault_bits"], 0);
  // the left arm's constraints are first relaxed during the dual-arm skill (skill 2)
  std::ifstream trace(out_dir("default") + "/trace.csv");
  std::string line;
  std::getline(trace, line);
  double first_relaxed = -1.0;
  while (first_relaxed < 0 && std::getline(trace, line)) {
    std::stringstream row(line);
    std::string t;
    std::string cell;
    std::getline(row, t, ',');
    for (int col = 1; col <= 5; ++col)
      std::getline(row, cell, ',');  // cell ends as cs_l
    if (cell.find('0') != std::string::npos) first_relaxed = std::stod(t);
  }
  EXPECT_GT(first_relaxed, j["skills"]["left"][1]["start_s"].get<double>());
  EXPECT_LT(first_relaxed, j["skills"]["left"][1]["end_s"].get<double>());
  // the people cost time: later than the empty cell
  const nlohmann::json e = run("empty", "empty-ref");
  EXPECT_GT(j["completion_time_s"].get<double>(), e["completion_time_s"].get<double>());
}

// GIVEN a person standing beside the left arm during its first skill, then leaving
// WHEN it runs in lockstep
// THEN the skill is suspended at least once, resumed after the person left, and the task
//      completes
TEST(Scenario, StandingPersonSuspendsThenTheTaskResumes) {
  const nlohmann::json j = run("standing", "standing");
  EXPECT_TRUE(j["completed"].get<bool>());
  expect_all_skills_ran(j);
  EXPECT_GE(j["suspensions"].get<int>(), 1);
  EXPECT_EQ(j["resumptions"], j["suspensions"]);
  EXPECT_GT(j["max_danger"]["left"].get<double>(), 3.0);
}

// GIVEN the default scenario
// WHEN it runs twice
// THEN trace.csv, summary.json and frames.log are byte-identical
TEST(Scenario, TwoRunsGiveTheSameBytes) {
  (void)run("default", "twice-a");
  (void)run("default", "twice-b");
  for (const char* f : {"trace.csv", "summary.json", "frames.log"}) {
    const std::string a = slurp(out_dir("twice-a") + "/" + f);
    const std::string b = slurp(out_dir("twice-b") + "/" + f);
    EXPECT_FALSE(a.empty()) << f;
    EXPECT_TRUE(a == b) << f << " differs between two runs";
  }
}

// GIVEN the baselines: law "off" on the default scenario, law "stop_only" on the standing one
// WHEN they run
// THEN "off" measures the danger but never suspends and never modifies a set point;
//      "stop_only" suspends but never modifies a set point; both complete
TEST(Scenario, BaselinesForwardTheSetPoints) {
  Scenario off = load("default");
  off.law = ScenarioLaw::kOff;
  const RunSummary a = run_lockstep(off, out_dir("baseline-off"));
  EXPECT_TRUE(a.completed);
  EXPECT_EQ(a.modified_ticks[0] + a.modified_ticks[1], 0);
  EXPECT_EQ(a.suspensions, 0);
  EXPECT_GT(a.max_danger[0], 3.0);
  Scenario stop = load("standing");
  stop.law = ScenarioLaw::kStopOnly;
  const RunSummary b = run_lockstep(stop, out_dir("baseline-stop-only"));
  EXPECT_TRUE(b.completed);
  EXPECT_EQ(b.modified_ticks[0] + b.modified_ticks[1], 0);
  EXPECT_GE(b.suspensions, 1);
  EXPECT_EQ(b.resumptions, b.suspensions);
}

struct BadCase {
  const char* text;
  int line;
  const char* words;  ///< part of the sentence
};

const char* const kHead = R"([scenario]
name = "x"
duration_s = 10
robot = "r.toml"
cell = "c.toml"
tasks = ["a.mod"]
)";

class BadScenario : public ::testing::TestWithParam<BadCase> {};

// GIVEN a scenario file with one mistake
// WHEN it is loaded
// THEN it is refused with "file:line:col: sentence" pointing at the mistake
TEST_P(BadScenario, IsRefusedWithFileLineAndASentence) {
  const BadCase& c = GetParam();
  Scenario s;
  s.name = "untouched";
  const auto r = load_scenario_string(c.text, "bad.toml", "/base", s);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.line, static_cast<std::uint32_t>(c.line)) << r.message();
  EXPECT_NE(r.message().find("bad.toml:" + std::to_string(c.line) + ":"), std::string::npos)
      << r.message();
  EXPECT_NE(r.message().find(c.words), std::string::npos) << r.message();
  EXPECT_EQ(s.name, "untouched");
}

std::string with_head(const char* tail) {
  return std::string(kHead) + tail;
}

const std::string kBadLaw = with_head("law = \"fast\"\n");
const std::string kUnknownKey = with_head("speed = 2\n");
const std::string kThreeTasks =
    R"([scenario]
name = "x"
duration_s = 10
robot = "r.toml"
cell = "c.toml"
tasks = ["a.mod", "b.mod", "c.mod"]
)";
const std::string kFault = with_head("[[fault]]\nboard = 3\nfrom_s = 5\nto_s = 2\n");
const std::string kFaultBoard = with_head("[[fault]]\nboard = 40\nfrom_s = 1\nto_s = 2\n");
const std::string kPerson = with_head(
    "[[person]]\nheight_m = 4.0\nstart_xy_m = [0, 0]\n"
    "velocity_mps = [0, 0]\n");
const std::string kPeopleAndPersons =
    with_head("people = \"p.toml\"\n[[person]]\nstart_xy_m = [0, 0]\nvelocity_mps = [0, 0]\n");
const std::string kSyntax = with_head("law = \n");
const std::string kNoDuration = "[scenario]\nname = \"x\"\nrobot = \"r\"\n";

INSTANTIATE_TEST_SUITE_P(
    Files, BadScenario,
    ::testing::Values(BadCase{kBadLaw.c_str(), 7, "law must be"},
                      BadCase{kUnknownKey.c_str(), 7, "unknown key 'speed'"},
                      BadCase{kThreeTasks.c_str(), 6, "one or two task programs"},
                      BadCase{kFault.c_str(), 10, "from_s < to_s"},
                      BadCase{kFaultBoard.c_str(), 8, "sensor board number"},
                      BadCase{kPerson.c_str(), 8, "height_m"},
                      BadCase{kPeopleAndPersons.c_str(), 7, "one or the other"},
                      BadCase{kSyntax.c_str(), 7, "not valid TOML"},
                      BadCase{kNoDuration.c_str(), 1, "needs 'duration_s'"},
                      BadCase{"name = 1\n", 1, "unknown key 'name'"}));

// GIVEN a scenario file naming a people file
// WHEN the people file has a mistake
// THEN the error names the people file and its line
TEST(ScenarioFile, PeopleFileErrorsNameThePeopleFile) {
  const std::filesystem::path dir = out_dir("people-file");
  std::filesystem::create_directories(dir);
  {
    std::ofstream p(dir / "people.toml");
    p << "[[person]]\nwaypoints = []\n";
    std::ofstream s(dir / "s.toml");
    s << kHead << "people = \"people.toml\"\n";
  }
  Scenario s;
  const auto r = load_scenario_file((dir / "s.toml").string(), s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("people.toml:2:"), std::string::npos) << r.message();
}

// GIVEN the shipped scenario files
// WHEN they are loaded
// THEN paths resolve against the file's directory and the people are read inline
TEST(ScenarioFile, ShippedFilesLoad) {
  const Scenario d = load("default");
  EXPECT_EQ(d.name, "default");
  EXPECT_EQ(d.law, ScenarioLaw::kQp);
  ASSERT_EQ(d.task_paths.size(), 2u);
  EXPECT_TRUE(std::filesystem::exists(d.task_paths[0])) << d.task_paths[0];
  EXPECT_TRUE(std::filesystem::exists(d.robot_path)) << d.robot_path;
  EXPECT_TRUE(std::filesystem::exists(d.cell_path)) << d.cell_path;
  EXPECT_EQ(d.people.people.size(), 2u);
  EXPECT_EQ(d.people.people[0].name, "operator");
  EXPECT_TRUE(load("empty").people.people.empty());
}

}  // namespace
}  // namespace tcss::scenario

namespace tcss::scenario {
namespace {

// GIVEN the empty cell with sensor board 1 (left arm) silent for 0.5 s from 8 s on: past its
//       stale timeout (120 ms), short of its lost timeout (1 s)
// WHEN it runs in lockstep
// THEN the summary lists the injected fault; while the board is stale the left arm's danger is
//      forced to maximum (and only then), which suspends the skill; the board comes back, the
//      skill resumes, no fault is latched and the task completes
TEST(Scenario, BriefBoardSilenceSuspendsThenRecovers) {
  Scenario s = load("empty");
  s.faults.push_back(BoardFault{1, 8.0, 8.5});
  const RunSummary sum = run_lockstep(s, out_dir("silent-board"));
  const nlohmann::json j = nlohmann::json::parse(slurp(out_dir("silent-board") + "/summary.json"));
  ASSERT_EQ(j["faults"]["injected"].size(), 1u);
  EXPECT_EQ(j["faults"]["injected"][0]["board"], 1);
  EXPECT_GT(sum.forced_danger_ticks[0], 0);
  EXPECT_LE(sum.forced_danger_ticks[0], 125);  // at most the 0.5 s of silence
  EXPECT_EQ(sum.forced_danger_ticks[1], 0);
  EXPECT_GE(sum.suspensions, 1);
  EXPECT_EQ(sum.resumptions, sum.suspensions);
  EXPECT_EQ(sum.firmware_faults, 0u);
  EXPECT_TRUE(sum.completed);
}

// GIVEN the same with 1.5 s of silence, past the lost timeout
// WHEN it runs in lockstep
// THEN the firmware latches sensor_lost (fault bit 4) and holds the arm: the task does not
//      complete within the scenario's duration (docs/safety.md)
TEST(Scenario, LongBoardSilenceLatchesSensorLost) {
  Scenario s = load("empty");
  s.duration_s = 15.0;
  s.faults.push_back(BoardFault{1, 8.0, 9.5});
  const RunSummary sum = run_lockstep(s, out_dir("lost-board"));
  EXPECT_NE(sum.firmware_faults & (1u << 4), 0u) << "faults " << sum.firmware_faults;
  EXPECT_FALSE(sum.completed);
  EXPECT_EQ(sum.ticks, 15 * 250);
}

// GIVEN a fault on a board that carries no spot of the robot model
// WHEN the scenario is run
// THEN it is refused before the first tick, naming the board
TEST(Scenario, FaultOnAnUnfittedBoardIsRefused) {
  Scenario s = load("empty");
  s.faults.push_back(BoardFault{30, 1.0, 2.0});
  try {
    (void)run_lockstep(s, out_dir("unfitted-board"));
    FAIL() << "accepted a fault on board 30";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("board 30"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace tcss::scenario
