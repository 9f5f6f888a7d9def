// candump-format parser, formatter and reader: round trips, every malformed-line kind with its
// line number, lenient counting, timestamp order, truncated files.
#include "hal/candump_log.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <vector>

namespace tcss::hal {
namespace {

CanFrame make_frame(std::uint32_t id, std::uint8_t flags, std::vector<std::uint8_t> bytes) {
  CanFrame f;
  f.id = id;
  f.flags = flags;
  f.len = static_cast<std::uint8_t>(bytes.size());
  for (std::size_t k = 0; k < bytes.size(); ++k)
    f.data[k] = bytes[k];
  return f;
}

std::string fmt(std::int64_t t, std::string_view iface, const CanFrame& f,
                std::uint8_t len8_dlc = 0, LogDirection dir = LogDirection::kNone) {
  char buf[kCandumpMaxLineLen + 1];
  const std::size_t n = format_candump_line(t, iface, f, buf, sizeof buf, len8_dlc, dir);
  return std::string(buf, n);
}

// A random frame of any kind the format can carry.
CanFrame random_frame(std::mt19937_64& rng, std::uint8_t& len8_dlc) {
  static constexpr std::uint8_t kFdLens[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  CanFrame f;
  len8_dlc = 0;
  const auto kind = rng() % 6;
  const bool ext = (rng() & 1) != 0;
  f.id = ext ? static_cast<std::uint32_t>(rng() & 0x1FFFFFFF)
             : static_cast<std::uint32_t>(rng() & 0x7FF);
  f.flags = ext ? kFlagExtended : 0;
  switch (kind) {
    case 0:  // classical data
      f.len = static_cast<std::uint8_t>(rng() % 9);
      break;
    case 1:  // remote request
      f.flags |= kFlagRtr;
      f.len = static_cast<std::uint8_t>(rng() % 9);
      break;
    case 2:  // FD
    case 3:
      f.flags |= kFlagFd;
      if ((rng() & 1) != 0) f.flags |= kFlagBrs;
      if ((rng() & 1) != 0) f.flags |= kFlagEsi;
      f.len = kFdLens[rng() % 16];
      break;
    case 4:  // error frame
      f.flags = kFlagError;
      f.id = static_cast<std::uint32_t>(rng() & 0x1FF);
      f.len = 8;
      break;
    default:  // 8 bytes with a raw DLC 9..15
      f.len = 8;
      len8_dlc = static_cast<std::uint8_t>(9 + rng() % 7);
      break;
  }
  if ((f.flags & kFlagRtr) == 0) {
    for (std::size_t k = 0; k < f.len; ++k)
      f.data[k] = static_cast<std::uint8_t>(rng());
  }
  return f;
}

std::string temp_path(const std::string& name) {
  return std::string(TCSS_BINARY_DIR) + "/candump_log_test_" + name;
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

TEST(CandumpFormat, GivenKnownFramesWhenFormattedThenLinesMatchCandumpL) {
  EXPECT_EQ(fmt(1'700'000'000'000'123'000, "vcan0", make_frame(0x123, 0, {0xDE, 0xAD, 0xBE, 0xEF})),
            "(1700000000.000123) vcan0 123#DEADBEEF\n");
  EXPECT_EQ(fmt(5'000'000, "can1", make_frame(0x1234567, kFlagExtended, {1, 2})),
            "(0000000000.005000) can1 01234567#0102\n");
  EXPECT_EQ(fmt(0, "vcan0", make_frame(0x7FF, kFlagRtr, {})), "(0000000000.000000) vcan0 7FF#R\n");
  CanFrame rtr3 = make_frame(0x10, kFlagRtr, {});
  rtr3.len = 3;
  EXPECT_EQ(fmt(0, "vcan0", rtr3), "(0000000000.000000) vcan0 010#R3\n");
  EXPECT_EQ(fmt(0, "vcan0", make_frame(0x123, kFlagFd | kFlagBrs, {0xAA, 0xBB})),
            "(0000000000.000000) vcan0 123##1AABB\n");
  EXPECT_EQ(fmt(0, "vcan0", make_frame(0x123, kFlagFd | kFlagBrs | kFlagEsi, {})),
            "(0000000000.000000) vcan0 123##3\n");
  EXPECT_EQ(fmt(0, "vcan0", make_frame(0x80, kFlagError, {0, 0, 0, 0, 0, 0, 0, 0})),
            "(0000000000.000000) vcan0 20000080#0000000000000000\n");
  EXPECT_EQ(fmt(0, "vcan0", make_frame(0x1, 0, {1, 2, 3, 4, 5, 6, 7, 8}), 9),
            "(0000000000.000000) vcan0 001#0102030405060708_9\n");
  EXPECT_EQ(fmt(1'999'999'999, "vcan0", make_frame(0x1, kFlagEcho, {}), 0, LogDirection::kTx),
            "(0000000001.999999) vcan0 001# T\n");
}

TEST(CandumpFormat, GivenUnwritableFramesWhenFormattedThenZeroIsReturned) {
  EXPECT_EQ(fmt(0, "vcan0", make_frame(0x800, 0, {})), "");  // 11-bit id too big
  EXPECT_EQ(fmt(0, "vcan0", make_frame(0x123, kFlagFd, std::vector<std::uint8_t>(13))), "");
  CanFrame too_long = make_frame(0x123, 0, {});
  too_long.len = 9;
  EXPECT_EQ(fmt(0, "vcan0", too_long), "");
  EXPECT_EQ(fmt(0, "vcan 0", make_frame(0x123, 0, {})), "");  // blank in name
  EXPECT_EQ(fmt(0, "", make_frame(0x123, 0, {})), "");
  EXPECT_EQ(fmt(0, "a_very_long_interface", make_frame(0x123, 0, {})), "");
  EXPECT_EQ(fmt(0, "vcan0", make_frame(0x123, kFlagFd | kFlagRtr, {})), "");
  EXPECT_EQ(fmt(0, "vcan0", make_frame(0x1, 0, {1, 2, 3}), 9), "");  // raw DLC needs 8
  char small[16];
  EXPECT_EQ(format_candump_line(0, "vcan0", make_frame(1, 0, {}), small, sizeof small), 0u);
}

TEST(CandumpParse, GivenRandomFramesOfEveryKindWhenFormattedAndParsedThenTheyAreIdentical) {
  const std::uint64_t seed = std::random_device{}();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937_64 rng(seed);
  for (int i = 0; i < 20000; ++i) {
    std::uint8_t len8 = 0;
    const CanFrame f = random_frame(rng, len8);
    const std::int64_t t_us = static_cast<std::int64_t>(rng() % 9'000'000'000'000'000ull);
    const auto dir = static_cast<LogDirection>(rng() % 3);
    const std::string line = fmt(t_us * 1000, "vcan" + std::to_string(i % 3), f, len8, dir);
    ASSERT_FALSE(line.empty()) << "iteration " << i;
    CandumpLine out;
    CandumpIssue issue;
    ASSERT_EQ(parse_candump_line(std::string_view(line).substr(0, line.size() - 1), out, issue),
              CandumpLineKind::kFrame)
        << line << issue.message.data();
    EXPECT_TRUE(out.frame.same_content(f)) << line;
    EXPECT_EQ(out.t_log_ns, t_us * 1000) << line;
    EXPECT_EQ(out.iface, "vcan" + std::to_string(i % 3));
    EXPECT_EQ(out.len8_dlc, len8);
    EXPECT_EQ(out.direction, dir);
    EXPECT_EQ(out.frame.t_rx_ns, 0);
  }
}

TEST(CandumpParse, GivenOtherWritersDialectsWhenParsedThenTheyAreAccepted) {
  struct Case {
    const char* line;
    std::uint32_t id;
    std::uint8_t flags;
    std::uint8_t len;
    std::int64_t t_ns;
    LogDirection dir;
  };
  const Case cases[] = {
      // python-can CanutilsLogWriter: "%f" timestamp, direction suffix, RTR without length
      {"(0.000000) can0 123#R R", 0x123, kFlagRtr, 0, 0, LogDirection::kRx},
      {"(1700000000.250000) vcan0 00000ABC##3AABB T", 0xABC,
       kFlagExtended | kFlagFd | kFlagBrs | kFlagEsi, 2, 1'700'000'000'250'000'000,
       LogDirection::kTx},
      {"(12.5) vcan0 20000080#", 0x80, kFlagError, 0, 12'500'000'000, LogDirection::kNone},
      // lib.c accepts '.' separators, lowercase hex, 'r', an RTR length; CRLF files
      {"(1.000001) vcan0 1ab#de.ad.be.ef", 0x1AB, 0, 4, 1'000'001'000, LogDirection::kNone},
      {"(1.000001) vcan0 123#r8", 0x123, kFlagRtr, 8, 1'000'001'000, LogDirection::kNone},
      {"(1.000001) vcan0 123#11\r", 0x123, 0, 1, 1'000'001'000, LogDirection::kNone},
      {"  (1.123456789)\tvcan0\t123##0", 0x123, kFlagFd, 0, 1'123'456'789, LogDirection::kNone},
      // candump -L on several interfaces right-aligns the names to the longest one
      {"(1700000000.000123)  vcan0 123#00", 0x123, 0, 1, 1'700'000'000'000'123'000,
       LogDirection::kNone},
      // a newer candump writes the FDF bit (4) in the flags nibble
      {"(1.0) vcan0 123##5112233", 0x123, kFlagFd | kFlagBrs, 3, 1'000'000'000,
       LogDirection::kNone},
  };
  for (const Case& c : cases) {
    CandumpLine out;
    CandumpIssue issue;
    ASSERT_EQ(parse_candump_line(c.line, out, issue), CandumpLineKind::kFrame)
        << c.line << ": " << issue.message.data();
    EXPECT_EQ(out.frame.id, c.id) << c.line;
    EXPECT_EQ(out.frame.flags, c.flags) << c.line;
    EXPECT_EQ(out.frame.len, c.len) << c.line;
    EXPECT_EQ(out.t_log_ns, c.t_ns) << c.line;
    EXPECT_EQ(out.direction, c.dir) << c.line;
  }
  CandumpLine out;
  CandumpIssue issue;
  EXPECT_EQ(parse_candump_line("   \t", out, issue), CandumpLineKind::kBlank);
  EXPECT_EQ(parse_candump_line("", out, issue), CandumpLineKind::kBlank);
  EXPECT_EQ(parse_candump_line("# recorded on bench 2", out, issue), CandumpLineKind::kComment);
  ASSERT_EQ(parse_candump_line("(1.0) vcan0 123#1122334455667788_F", out, issue),
            CandumpLineKind::kFrame);
  EXPECT_EQ(out.len8_dlc, 15);
}

struct BadLine {
  const char* line;
  CandumpError error;
  std::uint32_t column;
  const char* words;  // part of the expected sentence
};

const BadLine kBadLines[] = {
    {"1700000000.000123 vcan0 123#00", CandumpError::kMalformedTimestamp, 1, "must start with"},
    {"(1700000000) vcan0 123#00", CandumpError::kMalformedTimestamp, 12, "'.'"},
    {"(.5) vcan0 123#00", CandumpError::kMalformedTimestamp, 2, "no seconds"},
    {"(1.) vcan0 123#00", CandumpError::kMalformedTimestamp, 4, "no digits after"},
    {"(1.5 vcan0 123#00", CandumpError::kMalformedTimestamp, 5, "')'"},
    {"(1.5)vcan0 123#00", CandumpError::kMalformedTimestamp, 6, "space after"},
    {"(1.0123456789) vcan0 123#00", CandumpError::kMalformedTimestamp, 13, "more than 9"},
    {"(12345678901.0) vcan0 123#00", CandumpError::kTimestampOutOfRange, 12, "more than 10"},
    {"(9999999999.0) vcan0 123#00", CandumpError::kTimestampOutOfRange, 2, "2262"},
    {"(1.5) 123#00", CandumpError::kMissingInterface, 7, "no interface name"},
    {"(1.5)", CandumpError::kMissingInterface, 6, "ends after the timestamp"},
    {"(1.5) vcan0", CandumpError::kMissingFrame, 12, "no frame after"},
    {"(1.5) vcan0 12#00", CandumpError::kBadId, 13, "3 hex digits"},
    {"(1.5) vcan0 1234#00", CandumpError::kBadId, 13, "3 hex digits"},
    {"(1.5) vcan0 12G#00", CandumpError::kBadId, 15, "not hexadecimal"},
    {"(1.5) vcan0 800#00", CandumpError::kBadId, 13, "above 0x7FF"},
    {"(1.5) vcan0 80000001#00", CandumpError::kBadId, 13, "reserved bits"},
    {"(1.5) vcan0 123", CandumpError::kBadId, 13, "no '#'"},
    {"(1.5) vcan0 123#DEADBEE", CandumpError::kOddHexDigits, 17, "odd number"},
    {"(1.5) vcan0 123#DE.A", CandumpError::kOddHexDigits, 17, "odd number"},
    {"(1.5) vcan0 123#DEXX", CandumpError::kBadHexDigit, 19, "not a hex digit"},
    {"(1.5) vcan0 123#001122334455667", CandumpError::kOddHexDigits, 17, "odd number"},
    {"(1.5) vcan0 123#001122334455667788", CandumpError::kPayloadTooLong, 17, "9 bytes"},
    {"(1.5) vcan0 123##0"
     "00112233445566778899AABBCCDDEEFF00112233445566778899AABBCCDDEEFF"
     "00112233445566778899AABBCCDDEEFF00112233445566778899AABBCCDDEEFF00",
     CandumpError::kPayloadTooLong, 19, "65 bytes"},
    {"(1.5) vcan0 123##0112233445566778899", CandumpError::kInvalidFdLength, 19, "9 bytes"},
    {"(1.5) vcan0 123##", CandumpError::kBadFdFlags, 18, "flags digit"},
    {"(1.5) vcan0 123##G00", CandumpError::kBadFdFlags, 18, "not a CAN FD flags"},
    {"(1.5) vcan0 123##800", CandumpError::kBadFdFlags, 18, "unknown bit"},
    {"(1.5) vcan0 20000080##000", CandumpError::kBadId, 13, "cannot be CAN FD"},
    {"(1.5) vcan0 123#R9", CandumpError::kBadRtr, 17, "R0..R8"},
    {"(1.5) vcan0 123#R12", CandumpError::kBadRtr, 17, "R0..R8"},
    {"(1.5) vcan0 123#00_9", CandumpError::kBadRawDlc, 19, "exactly 8"},
    {"(1.5) vcan0 123#0011223344556677_8", CandumpError::kBadRawDlc, 33, "exactly 8"},
    {"(1.5) vcan0 123#R3_9", CandumpError::kBadRawDlc, 19, "R8"},
    {"(1.5) vcan0 242#80:00:00000000#11", CandumpError::kUnsupportedCanXl, 19, "CAN XL"},
    {"(1.5) vcan0 123#00 extra", CandumpError::kTrailingGarbage, 20, "after the frame"},
    {"(1.5) vcan0 123#00 R junk", CandumpError::kTrailingGarbage, 22, "after the frame"},
    {"(1.5) vcan\x01 123#00", CandumpError::kBadInterface, 11, "non-printable"},
    {"(1.5) an_interface_name_that_is_much_longer_than_any_real_one_could_be 123#00",
     CandumpError::kBadInterface, 7, "at most 63"},
};

TEST(CandumpParse, GivenEachMalformedLineWhenParsedThenTheKindColumnAndSentenceAreReported) {
  for (const BadLine& b : kBadLines) {
    CandumpLine out;
    CandumpIssue issue;
    ASSERT_EQ(parse_candump_line(b.line, out, issue), CandumpLineKind::kError) << b.line;
    EXPECT_EQ(issue.error, b.error) << b.line << " -> " << issue.message.data();
    EXPECT_EQ(issue.column, b.column) << b.line << " -> " << issue.message.data();
    EXPECT_NE(std::string(issue.message.data()).find(b.words), std::string::npos)
        << b.line << " -> " << issue.message.data();
  }
}

TEST(CandumpReader, GivenAMalformedLineInTheMiddleWhenReadStrictlyThenItStopsWithFileLineCol) {
  for (const BadLine& b : kBadLines) {
    const std::string text = "(1.000000) vcan0 123#00\n# comment\n\n" + std::string(b.line) +
                             "\n(2.000000) vcan0 123#00\n";
    CandumpReader reader;
    ASSERT_TRUE(reader.open_text(text, "bench.log"));
    CandumpRecord rec;
    ASSERT_EQ(reader.next(rec), ReadResult::kFrame);
    EXPECT_EQ(rec.line, 1u);
    ASSERT_EQ(reader.next(rec), ReadResult::kError) << b.line;
    const std::string want = "bench.log:4:" + std::to_string(b.column) + ": ";
    EXPECT_EQ(reader.error().rfind(want, 0), 0u) << reader.error();
    EXPECT_NE(reader.error().find(b.words), std::string::npos) << reader.error();
    EXPECT_EQ(reader.next(rec), ReadResult::kError);  // stays stopped
    EXPECT_EQ(reader.stats().lines_read, 4u);
    EXPECT_EQ(reader.stats().comment_lines, 1u);
    EXPECT_EQ(reader.stats().blank_lines, 1u);
  }
}

TEST(CandumpReader, GivenBadLinesWhenReadLenientlyThenTheyAreSkippedAndCountedPerReason) {
  std::string text;
  std::uint64_t good = 0;
  for (const BadLine& b : kBadLines) {
    text += b.line;
    text += "\n(" + std::to_string(good + 1) + ".000000) vcan0 123#00\n";
    ++good;
  }
  text += "\n# end\n";
  CandumpReaderOptions opt;
  opt.lenient = true;
  opt.max_kept_messages = 5;
  CandumpLog log;
  std::string error;
  ASSERT_TRUE(load_candump_text(text, "lenient.log", log, error, opt)) << error;
  const auto n_bad = static_cast<std::uint64_t>(std::size(kBadLines));
  EXPECT_EQ(log.frames.size(), good);
  EXPECT_EQ(log.stats.frames, good);
  EXPECT_EQ(log.stats.skipped_lines, n_bad);
  EXPECT_EQ(log.stats.lines_read, 2 * n_bad + 2);
  EXPECT_EQ(log.stats.lines_read, log.stats.frames + log.stats.blank_lines +
                                      log.stats.comment_lines + log.stats.skipped_lines);
  std::array<std::uint64_t, kCandumpErrorCount> want{};
  for (const BadLine& b : kBadLines)
    ++want[static_cast<std::size_t>(b.error)];
  for (std::size_t k = 0; k < kCandumpErrorCount; ++k) {
    EXPECT_EQ(log.stats.skipped_by_error[k], want[k])
        << candump_error_name(static_cast<CandumpError>(k));
  }
  ASSERT_EQ(log.skipped_messages.size(), 5u);
  EXPECT_EQ(log.skipped_messages[0].rfind("lenient.log:1:1: ", 0), 0u) << log.skipped_messages[0];
  EXPECT_EQ(log.skipped_messages[1].rfind("lenient.log:3:", 0), 0u) << log.skipped_messages[1];
  EXPECT_EQ(log.frames[1].line, 4u);
}

TEST(CandumpReader, GivenTimestampsGoingBackwardsWhenReadThenTheOrderPolicyApplies) {
  const std::string text =
      "(10.000000) can0 100#01\n"
      "(10.000000) can1 200#02\n"  // equal is fine
      "(9.999999) can0 100#03\n"   // backwards globally and on can0
      "(10.500000) can1 200#04\n"
      "(10.200000) can0 100#05\n";  // backwards globally, not on can0
  {
    CandumpLog log;
    std::string error;
    EXPECT_FALSE(load_candump_text(text, "t.log", log, error));
    EXPECT_EQ(error.rfind("t.log:3:2: ", 0), 0u) << error;
    EXPECT_NE(error.find("9.999999 goes backwards"), std::string::npos) << error;
    EXPECT_NE(error.find("10.000000"), std::string::npos) << error;
    EXPECT_EQ(log.frames.size(), 2u);
  }
  {
    CandumpReaderOptions opt;
    opt.time_order = TimeOrder::kPerInterface;
    CandumpLog log;
    std::string error;
    EXPECT_FALSE(load_candump_text(text, "t.log", log, error, opt));
    EXPECT_EQ(error.rfind("t.log:3:2: ", 0), 0u) << error;
    EXPECT_NE(error.find("on can0"), std::string::npos) << error;
  }
  {
    CandumpReaderOptions opt;
    opt.time_order = TimeOrder::kNone;
    CandumpLog log;
    std::string error;
    EXPECT_TRUE(load_candump_text(text, "t.log", log, error, opt)) << error;
    EXPECT_EQ(log.frames.size(), 5u);
  }
  {
    CandumpReaderOptions opt;
    opt.lenient = true;
    CandumpLog log;
    std::string error;
    ASSERT_TRUE(load_candump_text(text, "t.log", log, error, opt)) << error;
    EXPECT_EQ(log.frames.size(), 3u);  // lines 3 and 5 are earlier than the frame before them
    EXPECT_EQ(
        log.stats.skipped_by_error[static_cast<std::size_t>(CandumpError::kTimestampBackwards)],
        2u);
    EXPECT_EQ(log.frames[2].frame.data[0], 4);
  }
  {
    CandumpReaderOptions opt;
    opt.lenient = true;
    opt.time_order = TimeOrder::kPerInterface;
    CandumpLog log;
    std::string error;
    ASSERT_TRUE(load_candump_text(text, "t.log", log, error, opt)) << error;
    EXPECT_EQ(log.frames.size(), 4u);
    EXPECT_EQ(log.interfaces, (std::vector<std::string>{"can0", "can1"}));
  }
}

TEST(CandumpReader, GivenAFileWithoutFinalNewlineWhenReadThenTheLastLineIsReportedTruncated) {
  const std::string path = temp_path("truncated.log");
  write_file(path, "(1.000000) vcan0 123#0011\n(1.000001) vcan0 123#00112233\n(1.000002) vcan0 12");
  CandumpLog log;
  std::string error;
  EXPECT_FALSE(load_candump_log(path, log, error));
  EXPECT_EQ(error.rfind(path + ":3:", 0), 0u) << error;
  EXPECT_NE(error.find("truncated"), std::string::npos) << error;
  EXPECT_EQ(log.frames.size(), 2u);

  // Even a last line that parses is not used: it may be a cut-off longer frame.
  write_file(path, "(1.000000) vcan0 123#0011\n(1.000001) vcan0 123#DEAD");
  CandumpReaderOptions opt;
  opt.lenient = true;
  ASSERT_TRUE(load_candump_log(path, log, error, opt)) << error;
  EXPECT_EQ(log.frames.size(), 1u);
  EXPECT_EQ(log.stats.lines_read, 2u);
  EXPECT_EQ(log.stats.skipped_by_error[static_cast<std::size_t>(CandumpError::kTruncatedLine)], 1u);
  std::remove(path.c_str());
}

TEST(CandumpReader, GivenOverlongLinesWhenReadThenTheyAreRejectedWithoutDesync) {
  std::string text = "(1.000000) vcan0 123#00\n";
  text += std::string(3000, 'A') + "\n";
  text += "(2.000000) vcan0 123#01\n";
  text += "(3.000000) vcan0 123#02 " + std::string(2'000'000, 'x') + "\n";  // beyond the buffer
  text += "(4.000000) vcan0 123#03\n";
  const std::string path = temp_path("long.log");
  write_file(path, text);
  CandumpReaderOptions opt;
  opt.lenient = true;
  CandumpLog log;
  std::string error;
  ASSERT_TRUE(load_candump_log(path, log, error, opt)) << error;
  ASSERT_EQ(log.frames.size(), 3u);
  EXPECT_EQ(log.frames[2].frame.data[0], 3);
  EXPECT_EQ(log.frames[2].line, 5u);
  EXPECT_EQ(log.stats.skipped_by_error[static_cast<std::size_t>(CandumpError::kLineTooLong)], 2u);
  EXPECT_FALSE(load_candump_log(path, log, error));
  EXPECT_EQ(error.rfind(path + ":2:1: ", 0), 0u) << error;
  std::remove(path.c_str());
}

TEST(CandumpReader, GivenALargeFileWhenReadInChunksThenEveryFrameAndLineNumberSurvives) {
  const std::uint64_t seed = std::random_device{}();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937_64 rng(seed);
  std::vector<CanFrame> frames;
  std::vector<std::uint8_t> len8s;
  std::string text;
  std::int64_t t = 1'700'000'000'000'000'000;
  while (text.size() < 3'500'000) {  // several 1 MiB read chunks
    std::uint8_t len8 = 0;
    frames.push_back(random_frame(rng, len8));
    len8s.push_back(len8);
    t += static_cast<std::int64_t>(rng() % 1000) * 1000;
    text += fmt(t, (frames.size() % 2) != 0 ? "ctrl0" : "axes1", frames.back(), len8);
  }
  const std::string path = temp_path("large.log");
  write_file(path, text);
  CandumpReader reader;
  ASSERT_TRUE(reader.open(path));
  CandumpRecord rec;
  std::size_t k = 0;
  while (reader.next(rec) == ReadResult::kFrame) {
    ASSERT_LT(k, frames.size());
    ASSERT_TRUE(rec.frame.same_content(frames[k])) << "line " << rec.line;
    ASSERT_EQ(rec.len8_dlc, len8s[k]);
    ASSERT_EQ(rec.line, k + 1);
    ASSERT_EQ(rec.iface_index, (k % 2 == 0) ? 0 : 1);
    ++k;
  }
  EXPECT_EQ(reader.error(), "");
  EXPECT_EQ(k, frames.size());
  EXPECT_EQ(reader.stats().frames, frames.size());
  EXPECT_EQ(reader.interfaces(), (std::vector<std::string>{"ctrl0", "axes1"}));
  std::remove(path.c_str());
}

TEST(CandumpReader, GivenAMissingFileWhenOpenedThenTheErrorNamesIt) {
  CandumpLog log;
  std::string error;
  EXPECT_FALSE(load_candump_log("/nonexistent/dir/x.log", log, error));
  EXPECT_NE(error.find("/nonexistent/dir/x.log: cannot open the log"), std::string::npos) << error;
}

TEST(CandumpReader, GivenAnEmptyInputWhenReadThenItEndsWithZeroCounts) {
  CandumpLog log;
  std::string error;
  ASSERT_TRUE(load_candump_text("", "empty.log", log, error)) << error;
  EXPECT_EQ(log.stats.lines_read, 0u);
  EXPECT_TRUE(log.frames.empty());
}

}  // namespace
}  // namespace tcss::hal
