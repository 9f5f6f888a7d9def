// Bench replay in lockstep (firmware/replay.hpp): a log recorded by tcss in lockstep replays
// to identical outputs; the golden master under tests/golden/ replays identically; a changed
// output, a missing and an extra frame show up as differences with tick, ID and field; bad
// logs stop with file:line or, lenient, are skipped and counted; interface mapping.
#include <gtest/gtest.h>

#include <unistd.h>
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "firmware/replay.hpp"
#include "lockstep_recording.hpp"

namespace {

using tcss::firmware::kReplayBadInput;
using tcss::firmware::kReplayDiffers;
using tcss::firmware::kReplayIdentical;
using tcss::firmware::ReplayDiff;
using tcss::firmware::ReplayOptions;
using tcss::firmware::ReplayReport;

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> v;
  std::stringstream ss(text);
  std::string l;
  while (std::getline(ss, l))
    v.push_back(l);
  return v;
}

std::string join(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines)
    s += l + "\n";
  return s;
}

/// A lockstep recording as text: 100 ticks, with a controller gap (hold, then lost).
const std::string& recorded_text() {
  static const std::string text = [] {
    const std::string path = "/tmp/tcss_replay_test_" + std::to_string(::getpid()) + ".log";
    tcss::test::RecordingPlan plan;
    plan.ticks = 100;
    plan.gap_from = 60;
    plan.gap_ticks = 10;
    std::string err;
    EXPECT_TRUE(tcss::test::record_lockstep_log(path, plan, err)) << err;
    std::string t = read_file(path);
    std::remove(path.c_str());
    return t;
  }();
  return text;
}

int replay(const std::string& text, ReplayReport& rep, std::string& err,
           const ReplayOptions& opt = {}) {
  return tcss::firmware::replay_lockstep_text(text, "bench.log", opt, rep, err);
}

// Index of the n-th line whose text contains `what`.
std::size_t nth_line_with(const std::vector<std::string>& lines, const std::string& what, int n) {
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].find(what) != std::string::npos && n-- == 0) return i;
  }
  ADD_FAILURE() << "no line with " << what;
  return 0;
}

TEST(Replay, LockstepRecordingReplaysToIdenticalOutputs) {
  // GIVEN a log recorded by tcss in lockstep WHEN replayed with the ticks starting at the
  // first frame THEN every recorded output is produced byte for byte, nothing is missing or
  // extra, and every line is accounted for.
  ReplayOptions opt;
  opt.phase = tcss::firmware::ReplayPhase::kFirstFrame;
  ReplayReport rep;
  std::string err;
  ASSERT_EQ(replay(recorded_text(), rep, err, opt), kReplayIdentical) << err;
  EXPECT_EQ(rep.tick_grid, "first-frame");
  EXPECT_GT(rep.recorded_outputs, 150u);
  EXPECT_EQ(rep.total.identical, rep.recorded_outputs);
  EXPECT_EQ(rep.produced_outputs, rep.recorded_outputs);
  EXPECT_TRUE(rep.total.clean());
  EXPECT_TRUE(rep.diffs.empty());
  EXPECT_EQ(rep.read.lines_read,
            rep.lines_used() + rep.lines_skipped() + rep.read.blank_lines + rep.read.comment_lines);
  EXPECT_EQ(rep.lines_skipped(), 0u);
  EXPECT_EQ(rep.ticks, 100u);
  // The gap made the firmware hold and latch controller_lost; the hold frames were replayed too.
  EXPECT_NE(rep.firmware_faults & tcss::firmware::kFaultControllerLost, 0u);
}

TEST(Replay, OutputGridGivesTheRecordingsOwnTickTimes) {
  // WHEN the grid is taken from the recorded outputs (the default for logs that have them)
  // THEN the produced outputs, written as a candump log, are the recorded output lines byte
  // for byte, timestamps included.
  const std::string out = "/tmp/tcss_replay_out_" + std::to_string(::getpid()) + ".log";
  ReplayOptions opt;
  opt.outputs_path = out;
  ReplayReport rep;
  std::string err;
  ASSERT_EQ(replay(recorded_text(), rep, err, opt), kReplayIdentical) << err;
  EXPECT_EQ(rep.tick_grid, "outputs");
  std::string expected;
  for (const auto& l : split_lines(recorded_text())) {
    if (l.find(" vcan2 080##") != std::string::npos || l.find(" vcan2 081##") != std::string::npos)
      expected += l + "\n";
  }
  EXPECT_EQ(read_file(out), expected);
  std::remove(out.c_str());
}

TEST(Replay, GoldenMasterReplaysIdentically) {
  // The checked-in golden log (tests/golden/README.md) replays to its recorded outputs, and
  // the produced outputs equal the checked-in expected outputs byte for byte.
  const std::string dir = std::string(TCSS_SOURCE_DIR) + "/tests/golden/";
  const std::string out = "/tmp/tcss_replay_golden_" + std::to_string(::getpid()) + ".log";
  ReplayOptions opt;
  opt.outputs_path = out;
  ReplayReport rep;
  std::string err;
  const int rc = tcss::firmware::replay_lockstep(dir + "passthrough_hold.log", opt, rep, err);
  ASSERT_EQ(rc, kReplayIdentical) << err << tcss::firmware::replay_text(rep);
  EXPECT_EQ(rep.ticks, 250u);
  EXPECT_GT(rep.total.identical, 400u);
  EXPECT_EQ(read_file(out), read_file(dir + "passthrough_hold.outputs.log"));
  std::remove(out.c_str());
}

// Adds `us` microseconds to a line's "(seconds.micro)" timestamp.
std::string shifted(const std::string& line, long us) {
  const long long sec = std::stoll(line.substr(1, 10));
  const long long micro = std::stoll(line.substr(12, 6)) + us;
  char ts[32];
  std::snprintf(ts, sizeof ts, "(%010lld.%06lld)", sec + micro / 1'000'000, micro % 1'000'000);
  return ts + line.substr(19);
}

TEST(Replay, OutputGridIsFoundUnderWakeUpJitter) {
  // GIVEN the recording with every output stamped late by a random 0..300 µs, as a real-time
  // recording's wake-up latency does (the first one by 290 µs, so the estimate must look past
  // it) WHEN replayed THEN the grid is the recording's within the jitter and the outputs are
  // identical.
  std::mt19937 rng(7);
  std::uniform_int_distribution<long> jitter(0, 300);
  auto lines = split_lines(recorded_text());
  bool first = true;
  long late = 0;
  for (auto& l : lines) {
    // Both set points of a tick carry its one wake-up time: 0x080 draws it, 0x081 follows.
    if (l.find(" vcan2 080##") != std::string::npos) {
      late = first ? 290 : jitter(rng);
      first = false;
    } else if (l.find(" vcan2 081##") == std::string::npos) {
      continue;
    }
    l = shifted(l, late);
  }
  ReplayReport rep;
  std::string err;
  ASSERT_EQ(replay(join(lines), rep, err), kReplayIdentical) << err;
  EXPECT_EQ(rep.tick_grid, "outputs");
  const std::int64_t due0 = 1'004'000'000;  // the rig's first tick
  EXPECT_GE(rep.t_tick0_ns, due0);
  EXPECT_LE(rep.t_tick0_ns, due0 + 300'000);
  EXPECT_EQ(rep.total.identical, rep.recorded_outputs);
}

TEST(Replay, AChangedOutputIsReportedWithTickIdAndField) {
  // GIVEN the recording with one joint position of one forwarded set point changed (as a
  // changed control law would) THEN the first divergence names its tick, ID, field and both
  // values, and the rest stays identical.
  auto lines = split_lines(recorded_text());
  const std::size_t i = nth_line_with(lines, " vcan2 081##", 20);
  // Q2 = bytes 16..19 of the payload; the payload starts after "##" and the flags digit.
  std::string& l = lines[i];
  const std::size_t payload = l.find("##") + 3;
  const std::size_t q2_low = payload + 2 * 16;
  const std::string before = l.substr(q2_low, 2);
  l[q2_low] = before[0] == '0' ? '1' : '0';
  ReplayReport rep;
  std::string err;
  ASSERT_EQ(replay(join(lines), rep, err), kReplayDiffers) << err;
  EXPECT_EQ(rep.total.differing, 1u);
  EXPECT_EQ(rep.total.differing_e2e_only, 0u);
  EXPECT_EQ(rep.total.missing, 0u);
  EXPECT_EQ(rep.total.extra, 0u);
  EXPECT_EQ(rep.total.identical, rep.recorded_outputs - 1);
  ASSERT_FALSE(rep.diffs.empty());
  const ReplayDiff& d = rep.diffs[0];
  EXPECT_EQ(d.kind, ReplayDiff::Kind::kDiffers);
  EXPECT_EQ(d.tick, 20);
  EXPECT_EQ(d.id, 0x081u);
  EXPECT_EQ(d.bus, 2);
  EXPECT_EQ(d.field, "Q2");
  EXPECT_EQ(d.byte, 16);
  EXPECT_EQ(d.line, i + 1);
  EXPECT_NE(d.recorded, d.produced);
  EXPECT_EQ((d.recorded ^ d.produced) & ~std::int64_t{0xFF}, 0) << "only the low byte changed";
  const std::string text = tcss::firmware::replay_text(rep);
  EXPECT_NE(text.find("tick 20"), std::string::npos) << text;
  EXPECT_NE(text.find("field Q2"), std::string::npos) << text;
}

TEST(Replay, ACounterOnlyDifferenceIsNamedAndCountedAsE2eOnly) {
  // A recorded output whose E2E counter differs (as after a lost frame in the recording) is
  // differing, field Counter, and counted among those differing only in counter/CRC.
  auto lines = split_lines(recorded_text());
  const std::size_t i = nth_line_with(lines, " vcan2 080##", 5);
  std::string& l = lines[i];
  const std::size_t counter_hi = l.find("##") + 3 + 2 * 2;  // byte 2, high nibble
  l[counter_hi] = l[counter_hi] == 'F' ? 'E' : 'F';
  ReplayReport rep;
  std::string err;
  ASSERT_EQ(replay(join(lines), rep, err), kReplayDiffers) << err;
  EXPECT_EQ(rep.total.differing, 1u);
  EXPECT_EQ(rep.total.differing_e2e_only, 1u);
  ASSERT_FALSE(rep.diffs.empty());
  EXPECT_EQ(rep.diffs[0].field, "Counter");
  EXPECT_EQ(rep.diffs[0].tick, 5);
}

TEST(Replay, MissingAndExtraOutputsAreCounted) {
  auto lines = split_lines(recorded_text());
  // Drop the 10th left set point: missing. Duplicate the 30th right one: extra in the log is
  // "recorded" twice, so the firmware's single frame leaves one recorded frame missing.
  const std::size_t drop = nth_line_with(lines, " vcan2 080##", 10);
  const std::size_t dup = nth_line_with(lines, " vcan2 081##", 30);
  const std::string dup_line = lines[dup];
  lines.insert(lines.begin() + static_cast<long>(dup) + 1, dup_line);
  lines.erase(lines.begin() + static_cast<long>(drop));
  ReplayReport rep;
  std::string err;
  ASSERT_EQ(replay(join(lines), rep, err), kReplayDiffers) << err;
  EXPECT_EQ(rep.total.extra, 1u);    // tick 10: produced, not in the log
  EXPECT_EQ(rep.total.missing, 1u);  // tick 30: in the log twice, produced once
  EXPECT_EQ(rep.total.differing, 0u);
  ASSERT_EQ(rep.diffs.size(), 2u);
  EXPECT_EQ(rep.diffs[0].kind, ReplayDiff::Kind::kExtra);
  EXPECT_EQ(rep.diffs[0].tick, 10);
  EXPECT_EQ(rep.diffs[0].id, 0x080u);
  EXPECT_EQ(rep.diffs[1].kind, ReplayDiff::Kind::kMissing);
  EXPECT_EQ(rep.diffs[1].tick, 30);
  EXPECT_EQ(rep.diffs[1].index, 1u);
}

struct BadCase {
  const char* name;
  std::string (*mutate)(std::vector<std::string>&);  // returns the expected message part
  const char* reason;                                // lenient skip reason in the JSON
};

std::string prefix(const std::string& l) {
  return l.substr(0, l.find(") ") + 2);
}
std::string malformed(std::vector<std::string>& l) {
  l[4] = prefix(l[4]) + "vcan1 100##0ZZ";
  return "bench.log:5:";
}
std::string backwards(std::vector<std::string>& l) {
  l[7] = "(0000000000.000001)" + l[7].substr(l[7].find(") ") + 1);
  return "bench.log:8:2: the timestamp 0.000001 goes backwards";
}
std::string unknown_id(std::vector<std::string>& l) {
  l[9] = prefix(l[9]) + "vcan1 123#0102";
  return "bench.log:10: the ID 123 is not a frame of the controller bus";
}
std::string unmapped(std::vector<std::string>& l) {
  l[11] = prefix(l[11]) + "can7 100#01";
  return "bench.log:12: the interface 'can7' is not mapped";
}

TEST(Replay, BadLogsStopWithFileAndLineOrAreSkippedAndCounted) {
  const BadCase cases[] = {
      {"malformed", malformed, "bad_hex_digit"},
      {"backwards", backwards, "timestamp_backwards"},
      {"unknown id", unknown_id, "unknown_id"},
      {"unmapped interface", unmapped, "unmapped_interface"},
  };
  for (const BadCase& c : cases) {
    SCOPED_TRACE(c.name);
    auto lines = split_lines(recorded_text());
    const std::string expected = c.mutate(lines);
    const std::string text = join(lines);
    ReplayReport rep;
    std::string err;
    EXPECT_EQ(replay(text, rep, err), kReplayBadInput);
    EXPECT_NE(err.find(expected), std::string::npos) << err;

    ReplayOptions lenient;
    lenient.lenient = true;
    err.clear();
    const int rc = replay(text, rep, err, lenient);
    EXPECT_NE(rc, kReplayBadInput) << err;
    EXPECT_EQ(rep.lines_skipped(), 1u);
    EXPECT_EQ(rep.read.lines_read, lines.size());
    EXPECT_EQ(rep.read.lines_read, rep.lines_used() + rep.lines_skipped());
    ASSERT_FALSE(rep.skipped_messages.empty());
    EXPECT_NE(rep.skipped_messages[0].find(expected), std::string::npos) << rep.skipped_messages[0];
    EXPECT_NE(tcss::firmware::replay_json(rep).find(std::string("\"") + c.reason + "\": 1"),
              std::string::npos)
        << tcss::firmware::replay_json(rep);
  }
}

TEST(Replay, TruncatedLogStopsAtItsLastLine) {
  std::string text = recorded_text();
  text.resize(text.size() - 40);  // cut inside the last line
  const auto n = static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')) + 1;
  ReplayReport rep;
  std::string err;
  EXPECT_EQ(replay(text, rep, err), kReplayBadInput);
  EXPECT_NE(err.find("bench.log:" + std::to_string(n) + ":"), std::string::npos) << err;
  EXPECT_NE(err.find("truncated"), std::string::npos) << err;
  ReplayOptions lenient;
  lenient.lenient = true;
  EXPECT_NE(replay(text, rep, err, lenient), kReplayBadInput);
  EXPECT_EQ(
      rep.read.skipped_by_error[static_cast<std::size_t>(tcss::hal::CandumpError::kTruncatedLine)],
      1u);
}

TEST(Replay, EmptyLogIsBadInput) {
  ReplayReport rep;
  std::string err;
  EXPECT_EQ(replay("# nothing here\n\n", rep, err), kReplayBadInput);
  EXPECT_NE(err.find("no usable frames"), std::string::npos) << err;
  EXPECT_EQ(rep.read.lines_read, 2u);
}

TEST(Replay, InterfacesAreMappedToBuses) {
  // GIVEN the recording with its interfaces renamed can0/can1/can2 (as a bench candump has
  // them) WHEN replayed with the default map THEN it is bad input; with --map it is identical.
  std::string text = recorded_text();
  for (const char* from : {" vcan0 ", " vcan1 ", " vcan2 "}) {
    const std::string to = std::string(" can") + from[5] + " ";
    for (std::size_t p = text.find(from); p != std::string::npos; p = text.find(from, p))
      text.replace(p, 7, to);
  }
  ReplayReport rep;
  std::string err;
  EXPECT_EQ(replay(text, rep, err), kReplayBadInput);
  EXPECT_NE(err.find("'can1' is not mapped"), std::string::npos) << err;
  ReplayOptions opt;
  opt.map = {{"can0", 0}, {"can1", 1}, {"can2", 2}};
  ASSERT_EQ(replay(text, rep, err, opt), kReplayIdentical) << err;
  EXPECT_EQ(rep.interfaces, (std::vector<std::string>{"can1", "can2"}));
  // Swapped buses: the controller's set points are then unknown IDs on the axes bus.
  opt.map = {{"can1", 2}, {"can2", 1}};
  EXPECT_EQ(replay(text, rep, err, opt), kReplayBadInput);
  EXPECT_NE(err.find("is not a frame of the axes bus"), std::string::npos) << err;

  std::string iface;
  int bus = -1;
  EXPECT_TRUE(tcss::firmware::parse_replay_map("slcan0=controller", iface, bus, err));
  EXPECT_EQ(iface, "slcan0");
  EXPECT_EQ(bus, 1);
  EXPECT_FALSE(tcss::firmware::parse_replay_map("can0=motors", iface, bus, err));
  EXPECT_FALSE(tcss::firmware::parse_replay_map("=axes", iface, bus, err));
}

TEST(Replay, FramesAreClassifiedByTheDriversTables) {
  using tcss::firmware::classify_replay_frame;
  using tcss::firmware::FrameRole;
  tcss::hal::CanFrame f;
  f.flags = tcss::hal::kFlagFd;
  f.len = 64;
  f.id = 0x100;
  EXPECT_EQ(classify_replay_frame(1, f), FrameRole::kInput);
  f.id = 0x080;
  EXPECT_EQ(classify_replay_frame(2, f), FrameRole::kOutput);
  f.id = 0x091;
  EXPECT_EQ(classify_replay_frame(2, f), FrameRole::kInput);
  f.id = 0x080;
  EXPECT_EQ(classify_replay_frame(1, f), FrameRole::kUnknown);
  // The protocol channels: requests in, answers out, on the controller bus only.
  f.id = 0x111;
  EXPECT_EQ(classify_replay_frame(1, f), FrameRole::kInput);
  f.id = 0x118;
  EXPECT_EQ(classify_replay_frame(1, f), FrameRole::kOutput);
  EXPECT_EQ(classify_replay_frame(2, f), FrameRole::kUnknown);
  f.id = 0x31F;
  f.flags = 0;
  f.len = 8;
  EXPECT_EQ(classify_replay_frame(0, f), FrameRole::kInput);
  f.flags = tcss::hal::kFlagError;
  EXPECT_EQ(classify_replay_frame(1, f), FrameRole::kInput);
}

}  // namespace
