// docs/tcss.dbc and the drivers' wire tables must say the same thing: every frame's ID, name,
// length, sender, FD format, period and E2E data ID, and every signal's position and scaling.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <regex>
#include <string>
#include <vector>

#include "drivers/axes/axes_link.hpp"
#include "drivers/controller/controller_link.hpp"
#include "drivers/ir_board/ir_board.hpp"
#include "drivers/joint_stream/joint_frame.hpp"

namespace {

using namespace tcss::drivers;

struct DbcSignal {
  int start, bits;
  bool is_signed;
  double factor;
};
struct DbcFrame {
  std::string name, sender;
  int len = 0;
  std::map<std::string, DbcSignal> signals;
  std::map<std::string, long> attrs;
};

std::map<std::uint32_t, DbcFrame> load_dbc(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::map<std::uint32_t, DbcFrame> frames;
  const std::regex bo(R"(^BO_ (\d+) (\w+): (\d+) (\w+)\s*$)");
  const std::regex sg(R"(^ SG_ (\w+) : (\d+)\|(\d+)@1([+-]) \(([-0-9.Ee+]+),0\) .*$)");
  const std::regex ba(R"(^BA_ \"(\w+)\" BO_ (\d+) (\d+);$)");
  std::string line;
  std::uint32_t current = 0;
  std::smatch m;
  while (std::getline(in, line)) {
    if (std::regex_match(line, m, bo)) {
      current = static_cast<std::uint32_t>(std::stoul(m[1]));
      frames[current] = DbcFrame{m[2], m[4], std::stoi(m[3]), {}, {}};
    } else if (std::regex_match(line, m, sg)) {
      frames[current].signals[m[1]] =
          DbcSignal{std::stoi(m[2]), std::stoi(m[3]), m[4] == "-", std::stod(m[5])};
    } else if (std::regex_match(line, m, ba)) {
      frames[static_cast<std::uint32_t>(std::stoul(m[2]))].attrs[m[1]] = std::stol(m[3]);
    }
  }
  return frames;
}

struct CodeFrame {
  FrameSpec spec;
  const SignalSpec* signals;
  std::size_t signal_count;
};

std::vector<CodeFrame> code_frames() {
  std::vector<CodeFrame> v;
  for (const auto& f : controller::kFrames) {
    v.push_back({f, kJointFrameSignals, std::size(kJointFrameSignals)});
  }
  for (const auto& f : controller::kProtocolFrames) {
    v.push_back({f, controller::kProtocolSignals, std::size(controller::kProtocolSignals)});
  }
  for (const auto& f : axes::kFrames) {
    v.push_back({f, kJointFrameSignals, std::size(kJointFrameSignals)});
  }
  for (const auto& f : ir_board::kFrames) {
    const bool status = f.id >= ir_board::kStatusBaseId;
    v.push_back(
        {f, status ? ir_board::kStatusSignals : ir_board::kReadingSignals,
         status ? std::size(ir_board::kStatusSignals) : std::size(ir_board::kReadingSignals)});
  }
  return v;
}

TEST(Dbc, EveryFrameOfTheCodeIsInTheDbcWithTheSameLayout) {
  const auto dbc = load_dbc(std::string(TCSS_SOURCE_DIR) + "/docs/tcss.dbc");
  const auto frames = code_frames();
  EXPECT_EQ(dbc.size(), frames.size()) << "the .dbc and the code list different frame counts";
  for (const CodeFrame& cf : frames) {
    const FrameSpec& f = cf.spec;
    auto it = dbc.find(f.id);
    ASSERT_NE(it, dbc.end()) << f.name << " missing from docs/tcss.dbc";
    const DbcFrame& d = it->second;
    EXPECT_EQ(d.name, f.name);
    EXPECT_EQ(d.len, f.len) << f.name;
    EXPECT_EQ(d.sender, f.sender) << f.name;
    EXPECT_EQ(d.attrs.at("VFrameFormat"), f.fd ? 2 : 0) << f.name;
    EXPECT_EQ(d.attrs.at("GenMsgCycleTime") * 1000, static_cast<long>(f.period_us)) << f.name;
    EXPECT_EQ(d.attrs.at("TcssDataId"), f.data_id) << f.name;
    EXPECT_EQ(d.signals.size(), cf.signal_count) << f.name;
    for (std::size_t k = 0; k < cf.signal_count; ++k) {
      const SignalSpec& s = cf.signals[k];
      auto sit = d.signals.find(s.name);
      ASSERT_NE(sit, d.signals.end()) << f.name << "." << s.name;
      EXPECT_EQ(sit->second.start, s.start_bit) << f.name << "." << s.name;
      EXPECT_EQ(sit->second.bits, s.bits) << f.name << "." << s.name;
      EXPECT_EQ(sit->second.is_signed, s.is_signed) << f.name << "." << s.name;
      EXPECT_DOUBLE_EQ(sit->second.factor, s.factor) << f.name << "." << s.name;
    }
  }
}

TEST(Dbc, SignalTableMatchesTheEncoder) {
  // Decode an encoded frame by the signal table alone: it must give back the sample.
  double q[7] = {0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7};
  double qd[7] = {1, -1, 2, -2, 3, -3, 0};
  JointSample s;
  ASSERT_EQ(make_joint_sample(q, qd, 0xABCDEF01u, kJointModified, s), CodecStatus::kOk);
  s.counter = 77;
  tcss::hal::CanFrame f;
  ASSERT_EQ(encode_joint_frame(0x100, 0x1100, s, f), CodecStatus::kOk);
  auto field = [&](const SignalSpec& sp) {
    std::uint64_t v = 0;
    for (int b = 0; b < sp.bits; ++b) {
      const int bit = sp.start_bit + b;
      v |= static_cast<std::uint64_t>((f.data[bit / 8] >> (bit % 8)) & 1u) << b;
    }
    if (sp.is_signed && sp.bits < 64 && ((v >> (sp.bits - 1)) & 1u)) v |= ~0ULL << sp.bits;
    return static_cast<double>(static_cast<std::int64_t>(v)) * sp.factor;
  };
  std::map<std::string, double> by_name;
  for (const auto& sp : kJointFrameSignals)
    by_name[sp.name] = field(sp);
  EXPECT_EQ(by_name["Counter"], 77);
  EXPECT_EQ(by_name["Flags"], kJointModified);
  EXPECT_EQ(by_name["Seq"], 0xABCDEF01u);
  for (int i = 0; i < 7; ++i) {
    EXPECT_NEAR(by_name["Q" + std::to_string(i)], q[i], 1e-6);
    EXPECT_NEAR(by_name["Qd" + std::to_string(i)], qd[i], 1e-6);
  }
}

}  // namespace
