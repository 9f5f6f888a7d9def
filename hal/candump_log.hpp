// CAN logs in the candump format (can-utils `candump -L` / `-l`, read by `canplayer` and by
// python-can's CanutilsLogReader). One line per frame:
//
//   (1700000000.000123) vcan0 123#DEADBEEF          classical, 11-bit id (3 hex digits)
//   (1700000000.000124) vcan0 12345678#0102         classical, 29-bit id (8 hex digits)
//   (1700000000.000125) vcan0 123#R  123#R3         remote request, optional length digit
//   (1700000000.000126) vcan0 123##1AABBCC          CAN FD, flags nibble (BRS 1, ESI 2)
//   (1700000000.000127) vcan0 20000080#00000000...  error frame (CAN_ERR_FLAG in the id)
//   (1700000000.000128) vcan0 123#1122334455667788_9  8 bytes with raw DLC 9..F
//
// This header gives the pure per-line functions (parse one line, format one frame) and a
// streaming reader over a file with file:line:col diagnostics, a strict and a lenient mode,
// timestamp-order checks and statistics. docs/logs.md describes the accepted dialect.
//
// Timestamps: a line's "(seconds.fraction)" is kept as `t_log_ns`, nanoseconds in the log's
// own epoch (whatever clock the recorder used). It is deliberately NOT stored in
// CanFrame::t_rx_ns, whose meaning is CLOCK_MONOTONIC of this machine; the reader leaves
// t_rx_ns at 0 and a replayer maps t_log_ns onto its own clock.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "hal/can_frame.hpp"

namespace tcss::hal {

/// Longest line format_candump_line() can produce, newline included (64-byte FD payload, a
/// 15-character interface name, 10-digit seconds, direction suffix).
inline constexpr std::size_t kCandumpMaxLineLen = 192;
/// Longest interface name the reader accepts (python-can may write long channel names).
inline constexpr std::size_t kCandumpMaxIfaceLen = 63;
/// Longest interface name the writer accepts (Linux IFNAMSIZ - 1, what canplayer maps).
inline constexpr std::size_t kCandumpMaxWriterIfaceLen = 15;
/// Lines longer than this are rejected without parsing (no valid line comes close).
inline constexpr std::size_t kCandumpMaxInputLineLen = 1024;

/// Direction suffix some writers add after the frame (python-can, `candump -x`).
enum class LogDirection : std::uint8_t {
  kNone,  ///< no suffix
  kRx,    ///< " R": received
  kTx,    ///< " T": sent by the logging node
};

/// Why a line was rejected. Every value has a sentence (see describe()).
enum class CandumpError : std::uint8_t {
  kNone = 0,
  kMalformedTimestamp,   ///< not "(digits.digits)"
  kTimestampOutOfRange,  ///< seconds beyond what int64 nanoseconds hold
  kMissingInterface,     ///< no interface name between timestamp and frame
  kBadInterface,         ///< interface name too long
  kMissingFrame,         ///< nothing after the interface name
  kBadId,                ///< id not 3 or 8 hex digits, 11-bit id > 0x7FF, reserved bits set
  kBadHexDigit,          ///< a payload character is not a hex digit
  kOddHexDigits,         ///< payload has an odd number of hex digits
  kPayloadTooLong,       ///< more than 8 (classical) or 64 (FD) bytes
  kInvalidFdLength,      ///< FD payload length not one of 0..8,12,16,20,24,32,48,64
  kBadFdFlags,           ///< FD flags nibble missing or with unknown bits
  kBadRtr,               ///< malformed remote request ("R", "R0".."R8", "R8_9".."R8_F")
  kBadRawDlc,            ///< "_X" raw DLC not 9..F or not after exactly 8 bytes
  kUnsupportedCanXl,     ///< CAN XL notation (not supported by tcss)
  kTrailingGarbage,      ///< text after the frame other than a direction suffix
  kLineTooLong,          ///< longer than kCandumpMaxInputLineLen
  kTimestampBackwards,   ///< earlier than the previous frame (reader order check)
  kTruncatedLine,        ///< last line of the file has no newline
  kTooManyInterfaces,    ///< more distinct interface names than the reader keeps
};
inline constexpr std::size_t kCandumpErrorCount = 20;

/// Short stable name of an error kind ("bad_id", ...), for statistics and JSON.
[[nodiscard]] const char* candump_error_name(CandumpError e) noexcept;

/// One frame line, parsed. `iface` points into the text that was parsed.
struct CandumpLine {
  std::int64_t t_log_ns = 0;  ///< the log's timestamp in ns (see the file comment)
  std::string_view iface;
  CanFrame frame{};           ///< frame.t_rx_ns is left 0
  std::uint8_t len8_dlc = 0;  ///< 0, or the raw DLC 9..15 of an 8-byte classical frame
  LogDirection direction = LogDirection::kNone;
};

enum class CandumpLineKind : std::uint8_t { kFrame, kBlank, kComment, kError };

/// Where and why a line failed; `message` is one sentence without the file:line prefix.
struct CandumpIssue {
  CandumpError error = CandumpError::kNone;
  std::uint32_t column = 0;  ///< 1-based column of the offending character
  std::array<char, 160> message{};
};

/// Parses one line (without its newline; a trailing '\r' is ignored). Blank lines (only
/// spaces/tabs) and comments (first non-blank character '#') are classified, not errors.
/// No allocation; on kError fills `issue`.
[[nodiscard]] CandumpLineKind parse_candump_line(std::string_view line, CandumpLine& out,
                                                 CandumpIssue& issue) noexcept;

/// Formats one frame as a candump -L line ending in '\n' into `buf` (NUL-terminated); `cap`
/// must be at least kCandumpMaxLineLen + 1. `t_log_ns` is truncated to whole microseconds;
/// < 0 is written as 0. Returns the line length without the NUL, or 0 when the
/// frame cannot be written (len beyond 8/64, invalid FD length, RTR on an FD frame, interface
/// name empty/too long/with blanks or '#', buffer too small). No allocation.
/// @rt_safe
[[nodiscard]] std::size_t format_candump_line(
    std::int64_t t_log_ns, std::string_view iface, const CanFrame& frame, char* buf,
    std::size_t cap, std::uint8_t len8_dlc = 0,
    LogDirection direction = LogDirection::kNone) noexcept;

/// True when `name` can be written as an interface name (1..15 characters, no blank, no '#',
/// no '(' or ')', printable ASCII).
[[nodiscard]] bool candump_iface_name_ok(std::string_view name) noexcept;

/// Which timestamps the reader requires to be non-decreasing.
enum class TimeOrder : std::uint8_t {
  kGlobal,        ///< every frame >= the previous frame (default; what replay needs)
  kPerInterface,  ///< per interface name only (multi-socket captures may interleave)
  kNone,          ///< no check
};

struct CandumpReaderOptions {
  /// false: the first bad line stops reading with its message (next() returns kError).
  /// true: bad lines are skipped and counted per reason; reading goes on.
  bool lenient = false;
  TimeOrder time_order = TimeOrder::kGlobal;
  /// Lenient mode keeps the messages of the first this-many skipped lines.
  std::size_t max_kept_messages = 20;
};

/// Counts over the lines read so far. When reading ends (kEnd) without error:
/// lines_read == frames + blank_lines + comment_lines + skipped_lines.
struct CandumpReadStats {
  std::uint64_t lines_read = 0;
  std::uint64_t frames = 0;  ///< frame lines returned by next()
  std::uint64_t blank_lines = 0;
  std::uint64_t comment_lines = 0;
  std::uint64_t skipped_lines = 0;  ///< lenient mode only
  std::array<std::uint64_t, kCandumpErrorCount> skipped_by_error{};
};

/// One frame as the reader hands it out.
struct CandumpRecord {
  std::int64_t t_log_ns = 0;
  std::uint16_t iface_index = 0;  ///< index into CandumpReader::interfaces(), first-seen order
  std::string_view iface;         ///< valid until the next call of next()
  std::uint8_t len8_dlc = 0;
  LogDirection direction = LogDirection::kNone;
  std::uint64_t line = 0;  ///< 1-based line number in the file
  CanFrame frame{};
};

enum class ReadResult : std::uint8_t { kFrame, kEnd, kError };

/// Streaming reader over a candump log. Init-time / tool code (allocates, does file I/O); not
/// for the cycle path. Reads in 1 MiB chunks, one line at a time.
class CandumpReader {
 public:
  CandumpReader();
  ~CandumpReader();
  CandumpReader(const CandumpReader&) = delete;
  CandumpReader& operator=(const CandumpReader&) = delete;

  /// Opens a file ("-" reads stdin). False with error() set when it cannot be opened.
  [[nodiscard]] bool open(const std::string& path, const CandumpReaderOptions& options = {});
  /// Reads from an in-memory text; `display_name` stands for the file name in messages.
  [[nodiscard]] bool open_text(std::string text, std::string display_name,
                               const CandumpReaderOptions& options = {});

  /// Next frame. kEnd at the end of the file; kError (strict mode, or an I/O error) with
  /// error() = "file:line:col: sentence"; after kError or kEnd further calls return the same.
  [[nodiscard]] ReadResult next(CandumpRecord& out);

  [[nodiscard]] const std::string& error() const noexcept { return error_; }
  [[nodiscard]] const CandumpReadStats& stats() const noexcept { return stats_; }
  /// Interface names in the order they first appeared.
  [[nodiscard]] const std::vector<std::string>& interfaces() const noexcept { return ifaces_; }
  /// Lenient mode: "file:line:col: sentence" of the first skipped lines (see options).
  [[nodiscard]] const std::vector<std::string>& skipped_messages() const noexcept {
    return skipped_messages_;
  }
  [[nodiscard]] const std::string& name() const noexcept { return name_; }

 private:
  bool next_line(std::string_view& line, bool& had_newline, bool& too_long);
  bool fill();
  void reset(const CandumpReaderOptions& options);
  std::string where(std::uint64_t line, std::uint32_t column) const;
  /// Strict: sets error_ and returns true (stop). Lenient: counts and returns false.
  bool reject(CandumpError e, std::uint32_t column, const char* sentence);
  int find_or_add_iface(std::string_view name);

  CandumpReaderOptions options_{};
  std::string name_;
  std::FILE* file_ = nullptr;
  bool owns_file_ = false;
  std::vector<char> buf_;
  std::size_t begin_ = 0;
  std::size_t end_ = 0;
  bool eof_ = false;
  bool done_ = false;
  bool failed_ = false;
  std::uint64_t line_no_ = 0;
  std::string error_;
  CandumpReadStats stats_{};
  std::vector<std::string> ifaces_;
  std::vector<std::int64_t> last_t_per_iface_;
  std::int64_t last_t_ns_ = 0;
  bool have_last_t_ = false;
  std::vector<std::string> skipped_messages_;
};

/// One frame of a loaded log.
struct CandumpLoggedFrame {
  std::int64_t t_log_ns = 0;
  std::uint16_t iface_index = 0;
  std::uint8_t len8_dlc = 0;
  LogDirection direction = LogDirection::kNone;
  std::uint64_t line = 0;
  CanFrame frame{};
};

/// A whole log in memory, for tools and tests.
struct CandumpLog {
  std::vector<std::string> interfaces;
  std::vector<CandumpLoggedFrame> frames;
  CandumpReadStats stats{};
  std::vector<std::string> skipped_messages;
};

/// Reads a whole file. False with `error` = "file:line:col: sentence" on the first bad line
/// (strict) or when the file cannot be read; `out` then holds the frames before it.
[[nodiscard]] bool load_candump_log(const std::string& path, CandumpLog& out, std::string& error,
                                    const CandumpReaderOptions& options = {});
/// Same over an in-memory text.
[[nodiscard]] bool load_candump_text(std::string text, std::string display_name, CandumpLog& out,
                                     std::string& error, const CandumpReaderOptions& options = {});

}  // namespace tcss::hal
