// A lockstep scenario run replays to identical outputs (docs/replay.md): the replay attaches the
// sensing phase and the control stage as the scenario runner does, and then every output of
// the firmware — the set points on the axes bus and the protocol answers on the controller bus
// — comes out again; without them it does not. (tests/scripts/replay_scenario_test.sh does the
// same for the default scenario through tcss-replay.)
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "firmware/replay.hpp"
#include "scenario/lockstep.hpp"
#include "scenario/scenario_file.hpp"
#include "scenario_replay.hpp"

namespace tcss::firmware {
namespace {

// One directory per process: ctest runs the cases of this file as parallel processes.
std::string out_dir(const std::string& tag) {
  return std::string(TCSS_BINARY_DIR) + "/test-out/replay_scenario/" + tag + "-" +
         std::to_string(::getpid());
}

ReplayOptions scenario_options(const scenario::Scenario& s, bool sensing, bool control_on) {
  ReplayOptions o;
  o.map = {{"sensor", 0}, {"controller", 1}, {"axes", 2}};
  if (!sensing) return o;
  std::string err;
  EXPECT_TRUE(test::scenario_replay_options(s, o, err)) << err;
  o.control_enabled = control_on;
  return o;
}

class ReplayScenario : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto r =
        scenario::load_scenario_file(std::string(TCSS_SOURCE_DIR) + "/scenarios/empty.toml", scen_);
    ASSERT_TRUE(r.ok()) << r.message();
    summary_ = scenario::run_lockstep(scen_, out_dir("empty"));
    ASSERT_TRUE(summary_.completed);
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    std::filesystem::remove_all(out_dir("empty"), ec);
  }
  static std::string log() { return out_dir("empty") + "/frames.log"; }
  static scenario::Scenario scen_;
  static scenario::RunSummary summary_;
};
scenario::Scenario ReplayScenario::scen_;
scenario::RunSummary ReplayScenario::summary_;

TEST_F(ReplayScenario, WithSensingAndControlEveryOutputComesOutAgain) {
  ReplayReport rep;
  std::string err;
  ASSERT_EQ(replay_lockstep(log(), scenario_options(scen_, true, true), rep, err), kReplayIdentical)
      << err << replay_text(rep);
  EXPECT_EQ(rep.firmware, "sensing, control qp (evade)");
  EXPECT_EQ(rep.total.differing, 0u);
  EXPECT_EQ(rep.total.missing, 0u);
  EXPECT_EQ(rep.total.extra, 0u);
  EXPECT_EQ(rep.total.identical, rep.recorded_outputs);
  EXPECT_GT(rep.recorded_per_bus[2], 0u);  // set points
  EXPECT_GT(rep.recorded_per_bus[1], 0u);  // protocol answers
  EXPECT_GT(rep.inputs_per_bus[0], 0u);    // IR board frames
  EXPECT_EQ(rep.lines_used(), summary_.frames_logged);
  EXPECT_EQ(rep.ignored, 0u);
  EXPECT_EQ(rep.firmware_faults, 0u);
}

TEST_F(ReplayScenario, WithoutTheControlStageTheAnswersAreMissing) {
  ReplayReport rep;
  std::string err;
  ASSERT_EQ(replay_lockstep(log(), scenario_options(scen_, true, false), rep, err), kReplayDiffers)
      << err;
  EXPECT_EQ(rep.firmware, "sensing");
  EXPECT_EQ(rep.per_bus[1].missing, rep.recorded_per_bus[1]);
  EXPECT_EQ(rep.produced_per_bus[1], 0u);
}

TEST_F(ReplayScenario, ThePassThroughFirmwareDiffers) {
  ReplayReport rep;
  std::string err;
  ASSERT_EQ(replay_lockstep(log(), scenario_options(scen_, false, false), rep, err), kReplayDiffers)
      << err;
  EXPECT_EQ(rep.firmware, "pass-through");
  EXPECT_GT(rep.total.missing + rep.total.differing, 0u);
}

// GIVEN the checked-in golden master of the QP law (tests/golden/README.md): the first 8.5 s
//       of the default scenario, up to the operator's approach while both arms carry the tray
// WHEN it is replayed with the scenario's sensing and QP control stage
// THEN every recorded output comes out again, and the produced outputs equal the checked-in
//      expected outputs byte for byte (a change of the law's numbers shows up here)
TEST(ReplayGolden, QpTrayEvasionReplaysIdentically) {
  scenario::Scenario s;
  const auto r =
      scenario::load_scenario_file(std::string(TCSS_SOURCE_DIR) + "/scenarios/default.toml", s);
  ASSERT_TRUE(r.ok()) << r.message();
  ReplayOptions opt = scenario_options(s, true, true);
  const std::string dir = std::string(TCSS_SOURCE_DIR) + "/tests/golden/";
  std::filesystem::create_directories(out_dir("golden"));
  opt.outputs_path = out_dir("golden") + "/outputs.log";
  ReplayReport rep;
  std::string err;
  const int rc = replay_lockstep(dir + "qp_tray_evasion.log", opt, rep, err);
  ASSERT_EQ(rc, kReplayIdentical) << err << replay_text(rep);
  EXPECT_EQ(rep.firmware, "sensing, control qp (evade)");
  EXPECT_EQ(rep.ticks, 2125u);
  EXPECT_EQ(rep.total.identical, 4424u);
  EXPECT_GT(rep.recorded_per_bus[1], 100u);  // protocol answers: the skills ran
  EXPECT_EQ(rep.firmware_faults, 0u);
  const auto slurp = [](const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  const std::string produced = slurp(opt.outputs_path);
  EXPECT_FALSE(produced.empty());
  EXPECT_TRUE(produced == slurp(dir + "qp_tray_evasion.outputs.log"))
      << "the produced outputs differ from tests/golden/qp_tray_evasion.outputs.log";
  std::error_code ec;
  std::filesystem::remove_all(out_dir("golden"), ec);
}

}  // namespace
}  // namespace tcss::firmware
