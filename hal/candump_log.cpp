// candump-format line parser, formatter and file reader; see candump_log.hpp and docs/logs.md.
#include "hal/candump_log.hpp"

#include <cerrno>
#include <cstdarg>
#include <cstring>
#include <limits>
#include <utility>

namespace tcss::hal {
namespace {

constexpr std::uint32_t kCanErrFlag = 0x20000000u;  // CAN_ERR_FLAG in a logged id
constexpr std::uint32_t kEffMask = 0x1FFFFFFFu;
constexpr std::uint32_t kSffMask = 0x7FFu;
constexpr std::int64_t kNsPerS = 1'000'000'000;
// Largest whole second whose nanosecond count still fits an int64.
constexpr std::uint64_t kMaxSeconds =
    static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max() / kNsPerS) - 1;
constexpr std::size_t kReadChunk = 1u << 20;
constexpr std::size_t kMaxInterfaces = 1024;
constexpr char kHexUpper[] = "0123456789ABCDEF";

constexpr std::array<std::int8_t, 256> make_hex_table() {
  std::array<std::int8_t, 256> t{};
  for (auto& v : t)
    v = -1;
  for (int c = '0'; c <= '9'; ++c)
    t[static_cast<std::size_t>(c)] = static_cast<std::int8_t>(c - '0');
  for (int c = 'A'; c <= 'F'; ++c)
    t[static_cast<std::size_t>(c)] = static_cast<std::int8_t>(c - 'A' + 10);
  for (int c = 'a'; c <= 'f'; ++c)
    t[static_cast<std::size_t>(c)] = static_cast<std::int8_t>(c - 'a' + 10);
  return t;
}
constexpr std::array<std::int8_t, 256> kHexTable = make_hex_table();

int hex_value(char c) noexcept {
  return kHexTable[static_cast<unsigned char>(c)];
}

bool is_blank(char c) noexcept {
  return c == ' ' || c == '\t';
}

// Index of the first blank at or after `from` (<= s.size()), or s.size(): memchr instead of
// a loop over the characters (a CAN FD frame token is some 130 characters long).
std::size_t next_blank(std::string_view s, std::size_t from) noexcept {
  const char* const base = s.data();
  std::size_t end = s.size();
  if (const void* sp = std::memchr(base + from, ' ', end - from); sp != nullptr)
    end = static_cast<std::size_t>(static_cast<const char*>(sp) - base);
  if (const void* tab = std::memchr(base + from, '\t', end - from); tab != nullptr)
    end = static_cast<std::size_t>(static_cast<const char*>(tab) - base);
  return end;
}

// Fills `issue` and returns kError; `column0` is the 0-based index of the offending character.
[[gnu::format(printf, 4, 5)]] CandumpLineKind fail(CandumpIssue& issue, CandumpError e,
                                                   std::size_t column0, const char* fmt,
                                                   ...) noexcept {
  issue.error = e;
  issue.column = static_cast<std::uint32_t>(column0 + 1);
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(issue.message.data(), issue.message.size(), fmt, ap);
  va_end(ap);
  return CandumpLineKind::kError;
}

// A token for messages: at most 40 characters.
int shown_len(std::string_view s) noexcept {
  return static_cast<int>(s.size() > 40 ? 40 : s.size());
}

char* put_hex(char* p, std::uint32_t v, int digits) noexcept {
  for (int d = digits - 1; d >= 0; --d)
    *p++ = kHexUpper[(v >> (4 * d)) & 0xFu];
  return p;
}

char* put_decimal(char* p, std::uint64_t v, int min_digits) noexcept {
  char tmp[24];
  int n = 0;
  do {
    tmp[n++] = static_cast<char>('0' + v % 10);
    v /= 10;
  } while (v != 0);
  while (n < min_digits)
    tmp[n++] = '0';
  while (n > 0)
    *p++ = tmp[--n];
  return p;
}

}  // namespace

const char* candump_error_name(CandumpError e) noexcept {
  switch (e) {
    case CandumpError::kNone:
      return "none";
    case CandumpError::kMalformedTimestamp:
      return "malformed_timestamp";
    case CandumpError::kTimestampOutOfRange:
      return "timestamp_out_of_range";
    case CandumpError::kMissingInterface:
      return "missing_interface";
    case CandumpError::kBadInterface:
      return "bad_interface";
    case CandumpError::kMissingFrame:
      return "missing_frame";
    case CandumpError::kBadId:
      return "bad_id";
    case CandumpError::kBadHexDigit:
      return "bad_hex_digit";
    case CandumpError::kOddHexDigits:
      return "odd_hex_digits";
    case CandumpError::kPayloadTooLong:
      return "payload_too_long";
    case CandumpError::kInvalidFdLength:
      return "invalid_fd_length";
    case CandumpError::kBadFdFlags:
      return "bad_fd_flags";
    case CandumpError::kBadRtr:
      return "bad_rtr";
    case CandumpError::kBadRawDlc:
      return "bad_raw_dlc";
    case CandumpError::kUnsupportedCanXl:
      return "unsupported_can_xl";
    case CandumpError::kTrailingGarbage:
      return "trailing_garbage";
    case CandumpError::kLineTooLong:
      return "line_too_long";
    case CandumpError::kTimestampBackwards:
      return "timestamp_backwards";
    case CandumpError::kTruncatedLine:
      return "truncated_line";
    case CandumpError::kTooManyInterfaces:
      return "too_many_interfaces";
  }
  return "unknown";
}

bool candump_iface_name_ok(std::string_view name) noexcept {
  if (name.empty() || name.size() > kCandumpMaxWriterIfaceLen) return false;
  for (char c : name) {
    if (c <= ' ' || c >= 0x7f || c == '#' || c == '(' || c == ')') return false;
  }
  return true;
}

CandumpLineKind parse_candump_line(std::string_view line, CandumpLine& out,
                                   CandumpIssue& issue) noexcept {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  const std::size_t n = line.size();
  std::size_t i = 0;
  while (i < n && is_blank(line[i]))
    ++i;
  if (i == n) return CandumpLineKind::kBlank;
  if (line[i] == '#') return CandumpLineKind::kComment;
  out = CandumpLine{};
  using E = CandumpError;

  // --- "(seconds.fraction)"
  if (line[i] != '(') {
    return fail(issue, E::kMalformedTimestamp, i,
                "the line must start with a timestamp like (1700000000.000123)");
  }
  ++i;
  const std::size_t sec_begin = i;
  std::uint64_t sec = 0;
  while (i < n && line[i] >= '0' && line[i] <= '9') {
    if (i - sec_begin >= 10) {
      return fail(issue, E::kTimestampOutOfRange, i,
                  "the timestamp's seconds have more than 10 digits");
    }
    sec = sec * 10 + static_cast<std::uint64_t>(line[i] - '0');
    ++i;
  }
  if (i == sec_begin) {
    return fail(issue, E::kMalformedTimestamp, i,
                "the timestamp has no seconds digits; expected (seconds.microseconds)");
  }
  if (sec > kMaxSeconds) {
    return fail(issue, E::kTimestampOutOfRange, sec_begin,
                "the timestamp %llu s is beyond the year 2262 and cannot be represented",
                static_cast<unsigned long long>(sec));
  }
  if (i >= n || line[i] != '.') {
    return fail(issue, E::kMalformedTimestamp, i,
                "expected '.' between the timestamp's seconds and its fraction");
  }
  ++i;
  const std::size_t frac_begin = i;
  std::int64_t frac_ns = 0;
  while (i < n && line[i] >= '0' && line[i] <= '9') {
    if (i - frac_begin >= 9) {
      return fail(issue, E::kMalformedTimestamp, i,
                  "the timestamp's fraction has more than 9 digits");
    }
    frac_ns = frac_ns * 10 + (line[i] - '0');
    ++i;
  }
  if (i == frac_begin) {
    return fail(issue, E::kMalformedTimestamp, i,
                "the timestamp has no digits after '.'; expected (seconds.microseconds)");
  }
  for (std::size_t d = i - frac_begin; d < 9; ++d)
    frac_ns *= 10;
  if (i >= n || line[i] != ')') {
    return fail(issue, E::kMalformedTimestamp, i, "the timestamp must end with ')'");
  }
  ++i;
  out.t_log_ns = static_cast<std::int64_t>(sec) * kNsPerS + frac_ns;

  // --- interface name
  if (i == n) {
    return fail(issue, E::kMissingInterface, i,
                "the line ends after the timestamp; expected an interface name and a frame");
  }
  if (!is_blank(line[i])) {
    return fail(issue, E::kMalformedTimestamp, i, "expected a space after the timestamp");
  }
  while (i < n && is_blank(line[i]))
    ++i;
  const std::size_t if_begin = i;
  i = next_blank(line, i);
  const std::string_view iface = line.substr(if_begin, i - if_begin);
  if (iface.find('#') != std::string_view::npos) {
    return fail(issue, E::kMissingInterface, if_begin,
                "no interface name between the timestamp and the frame '%.*s'", shown_len(iface),
                iface.data());
  }
  if (iface.size() > kCandumpMaxIfaceLen) {
    return fail(issue, E::kBadInterface, if_begin,
                "the interface name has %zu characters; at most %zu are accepted", iface.size(),
                kCandumpMaxIfaceLen);
  }
  for (std::size_t k = 0; k < iface.size(); ++k) {
    const auto c = static_cast<unsigned char>(iface[k]);
    if (c < 0x21 || c > 0x7e) {
      return fail(issue, E::kBadInterface, if_begin + k,
                  "the interface name contains a non-printable character (byte 0x%02X)", c);
    }
  }
  out.iface = iface;

  // --- frame
  while (i < n && is_blank(line[i]))
    ++i;
  if (i == n) {
    return fail(issue, E::kMissingFrame, i, "no frame after the interface name '%.*s'",
                shown_len(iface), iface.data());
  }
  const std::size_t fs = i;
  i = next_blank(line, i);
  const std::size_t fe = i;
  const std::string_view tok = line.substr(fs, fe - fs);
  if (tok.find(':') != std::string_view::npos) {
    return fail(issue, E::kUnsupportedCanXl, fs + tok.find(':'),
                "CAN XL frames ('%.*s') are not supported; tcss logs CAN and CAN FD only",
                shown_len(tok), tok.data());
  }
  const std::size_t hash = tok.find('#');
  if (hash == std::string_view::npos) {
    return fail(issue, E::kBadId, fs, "the frame '%.*s' has no '#' after the CAN id",
                shown_len(tok), tok.data());
  }
  if (hash != 3 && hash != 8) {
    return fail(issue, E::kBadId, fs,
                "the CAN id '%.*s' must have 3 hex digits (11-bit) or 8 (29-bit), not %zu",
                shown_len(tok.substr(0, hash)), tok.data(), hash);
  }
  std::uint32_t raw_id = 0;
  for (std::size_t k = 0; k < hash; ++k) {
    const int v = hex_value(tok[k]);
    if (v < 0) {
      return fail(issue, E::kBadId, fs + k, "the CAN id '%.*s' is not hexadecimal",
                  static_cast<int>(hash), tok.data());
    }
    raw_id = (raw_id << 4) | static_cast<std::uint32_t>(v);
  }
  CanFrame& f = out.frame;
  bool is_error = false;
  if (hash == 3) {
    if (raw_id > kSffMask) {
      return fail(issue, E::kBadId, fs,
                  "the 11-bit CAN id 0x%03X is above 0x7FF; write 29-bit ids with 8 digits",
                  raw_id);
    }
    f.id = raw_id;
  } else {
    if ((raw_id & ~(kEffMask | kCanErrFlag)) != 0) {
      return fail(issue, E::kBadId, fs,
                  "the 29-bit CAN id 0x%08X has reserved bits set (above 0x3FFFFFFF)", raw_id);
    }
    if ((raw_id & kCanErrFlag) != 0) {
      is_error = true;
      f.id = raw_id & kEffMask;
      f.flags = kFlagError;
    } else {
      f.id = raw_id;
      f.flags = kFlagExtended;
    }
  }

  std::size_t p = fs + hash + 1;
  bool fd = false;
  if (p < fe && line[p] == '#') {
    if (is_error) {
      return fail(issue, E::kBadId, fs, "an error frame (id with 0x20000000) cannot be CAN FD");
    }
    ++p;
    if (p >= fe) {
      return fail(issue, E::kBadFdFlags, p,
                  "'##' must be followed by a CAN FD flags digit (BRS 1, ESI 2)");
    }
    const int v = hex_value(line[p]);
    if (v < 0) {
      return fail(issue, E::kBadFdFlags, p,
                  "'%c' is not a CAN FD flags digit; expected 0..7 (BRS 1, ESI 2, FDF 4)", line[p]);
    }
    if ((v & 0x8) != 0) {
      return fail(issue, E::kBadFdFlags, p,
                  "the CAN FD flags digit %X has an unknown bit (only BRS 1, ESI 2, FDF 4)", v);
    }
    fd = true;
    f.flags |= kFlagFd;
    if ((v & 0x1) != 0) f.flags |= kFlagBrs;
    if ((v & 0x2) != 0) f.flags |= kFlagEsi;
    ++p;
  } else if (p < fe && (line[p] == 'R' || line[p] == 'r')) {
    if (is_error) {
      return fail(issue, E::kBadRtr, p, "an error frame cannot be a remote request");
    }
    f.flags |= kFlagRtr;
    const std::size_t r = p;
    ++p;
    if (p < fe && line[p] >= '0' && line[p] <= '8') {
      f.len = static_cast<std::uint8_t>(line[p] - '0');
      ++p;
    }
    if (p < fe && line[p] == '_') {
      const int v = p + 1 < fe ? hex_value(line[p + 1]) : -1;
      if (f.len != 8 || v < 9 || p + 2 != fe) {
        return fail(issue, E::kBadRawDlc, p,
                    "a raw DLC '_9'..'_F' may follow only a remote request of length 8 (R8)");
      }
      out.len8_dlc = static_cast<std::uint8_t>(v);
      p += 2;
    }
    if (p != fe) {
      return fail(issue, E::kBadRtr, r,
                  "a remote request must be written R, R0..R8 or R8_9..R8_F, not '%.*s'",
                  shown_len(line.substr(r, fe - r)), line.data() + r);
    }
  }

  if ((f.flags & kFlagRtr) == 0) {
    const std::size_t max_len = fd ? kCanFdMaxDlen : kCanMaxDlen;
    std::size_t len = 0;
    const std::size_t data_begin = p;
    // Fast path: plain hex pairs. Anything else (separators, errors, '_') goes to the careful
    // loop below, which also produces the messages.
    while (p + 1 < fe && len < max_len) {
      const int hi = hex_value(line[p]);
      const int lo = hex_value(line[p + 1]);
      if ((hi | lo) < 0) break;
      f.data[len++] = static_cast<std::uint8_t>((hi << 4) | lo);
      p += 2;
    }
    while (p < fe) {
      const char c = line[p];
      if (c == '.') {  // optional byte separator (candump -L never writes it; lib.c accepts it)
        ++p;
        continue;
      }
      if (c == '_' && !fd) break;
      const int hi = hex_value(c);
      if (hi < 0) {
        return fail(issue, E::kBadHexDigit, p, "'%c' in the payload is not a hex digit", c);
      }
      if (p + 1 >= fe || line[p + 1] == '.' || line[p + 1] == '_') {
        return fail(issue, E::kOddHexDigits, data_begin,
                    "the payload '%.*s' has an odd number of hex digits",
                    shown_len(line.substr(data_begin, fe - data_begin)), line.data() + data_begin);
      }
      const int lo = hex_value(line[p + 1]);
      if (lo < 0) {
        return fail(issue, E::kBadHexDigit, p + 1, "'%c' in the payload is not a hex digit",
                    line[p + 1]);
      }
      if (len == max_len) {
        std::size_t digits = 0;
        for (std::size_t k = data_begin; k < fe; ++k)
          digits += hex_value(line[k]) >= 0 ? 1 : 0;
        if (fd) {
          return fail(issue, E::kPayloadTooLong, data_begin,
                      "the payload of %zu bytes is too long for a CAN FD frame (at most 64)",
                      digits / 2);
        }
        return fail(issue, E::kPayloadTooLong, data_begin,
                    "the payload of %zu bytes is too long for a classical CAN frame (at most 8; "
                    "CAN FD frames are written with '##')",
                    digits / 2);
      }
      f.data[len++] = static_cast<std::uint8_t>((hi << 4) | lo);
      p += 2;
    }
    if (p < fe && line[p] == '_') {
      const int v = p + 1 < fe ? hex_value(line[p + 1]) : -1;
      if (is_error || len != 8 || v < 9 || p + 2 != fe) {
        return fail(issue, E::kBadRawDlc, p,
                    "a raw DLC '_9'..'_F' may follow only exactly 8 data bytes of a classical "
                    "data frame");
      }
      out.len8_dlc = static_cast<std::uint8_t>(v);
      p += 2;
    }
    f.len = static_cast<std::uint8_t>(len);
    if (fd && !valid_fd_len(f.len)) {
      return fail(issue, E::kInvalidFdLength, data_begin,
                  "a CAN FD payload of %zu bytes is not a valid FD length (0..8, 12, 16, 20, 24, "
                  "32, 48 or 64)",
                  len);
    }
  }

  // --- optional direction suffix, then nothing
  while (i < n && is_blank(line[i]))
    ++i;
  if (i < n) {
    const std::size_t ds = i;
    while (i < n && !is_blank(line[i]))
      ++i;
    const std::string_view d = line.substr(ds, i - ds);
    if (d == "R" || d == "r") {
      out.direction = LogDirection::kRx;
    } else if (d == "T" || d == "t") {
      out.direction = LogDirection::kTx;
    } else {
      return fail(issue, E::kTrailingGarbage, ds,
                  "unexpected text '%.*s' after the frame (only a direction R or T may follow)",
                  shown_len(line.substr(ds)), line.data() + ds);
    }
    while (i < n && is_blank(line[i]))
      ++i;
    if (i < n) {
      return fail(issue, E::kTrailingGarbage, i, "unexpected text '%.*s' after the frame",
                  shown_len(line.substr(i)), line.data() + i);
    }
  }
  return CandumpLineKind::kFrame;
}

std::size_t format_candump_line(std::int64_t t_log_ns, std::string_view iface,
                                const CanFrame& frame, char* buf, std::size_t cap,
                                std::uint8_t len8_dlc, LogDirection direction) noexcept {
  if (buf == nullptr || cap < kCandumpMaxLineLen + 1) return 0;
  if (!candump_iface_name_ok(iface)) return 0;
  const bool err = (frame.flags & kFlagError) != 0;
  const bool fd = (frame.flags & kFlagFd) != 0;
  const bool rtr = (frame.flags & kFlagRtr) != 0;
  const bool ext = (frame.flags & kFlagExtended) != 0;
  if (err && (fd || rtr)) return 0;
  if (fd && rtr) return 0;
  if (fd ? !valid_fd_len(frame.len) : frame.len > kCanMaxDlen) return 0;
  if (!err && !ext && frame.id > kSffMask) return 0;
  if (frame.id > kEffMask) return 0;
  if (len8_dlc != 0 && (len8_dlc < 9 || len8_dlc > 15 || frame.len != 8 || fd || err)) return 0;

  const std::int64_t t = t_log_ns < 0 ? 0 : t_log_ns;
  char* p = buf;
  *p++ = '(';
  p = put_decimal(p, static_cast<std::uint64_t>(t / kNsPerS), 10);
  *p++ = '.';
  p = put_decimal(p, static_cast<std::uint64_t>((t % kNsPerS) / 1000), 6);
  *p++ = ')';
  *p++ = ' ';
  std::memcpy(p, iface.data(), iface.size());
  p += iface.size();
  *p++ = ' ';
  if (err) {
    p = put_hex(p, kCanErrFlag | frame.id, 8);
  } else if (ext) {
    p = put_hex(p, frame.id, 8);
  } else {
    p = put_hex(p, frame.id, 3);
  }
  *p++ = '#';
  if (rtr) {
    *p++ = 'R';
    if (frame.len != 0) *p++ = static_cast<char>('0' + frame.len);
  } else {
    if (fd) {
      *p++ = '#';
      unsigned nibble = 0;
      if ((frame.flags & kFlagBrs) != 0) nibble |= 0x1u;
      if ((frame.flags & kFlagEsi) != 0) nibble |= 0x2u;
      *p++ = kHexUpper[nibble];
    }
    for (std::size_t k = 0; k < frame.len; ++k) {
      *p++ = kHexUpper[frame.data[k] >> 4];
      *p++ = kHexUpper[frame.data[k] & 0xFu];
    }
  }
  if (len8_dlc != 0) {
    *p++ = '_';
    *p++ = kHexUpper[len8_dlc];
  }
  if (direction != LogDirection::kNone) {
    *p++ = ' ';
    *p++ = direction == LogDirection::kTx ? 'T' : 'R';
  }
  *p++ = '\n';
  *p = '\0';
  return static_cast<std::size_t>(p - buf);
}

// ---------------------------------------------------------------------------------------------
// CandumpReader

CandumpReader::CandumpReader() = default;

CandumpReader::~CandumpReader() {
  if (file_ != nullptr && owns_file_) std::fclose(file_);
}

void CandumpReader::reset(const CandumpReaderOptions& options) {
  if (file_ != nullptr && owns_file_) std::fclose(file_);
  file_ = nullptr;
  owns_file_ = false;
  options_ = options;
  buf_.clear();
  begin_ = end_ = 0;
  eof_ = done_ = failed_ = false;
  line_no_ = 0;
  error_.clear();
  stats_ = CandumpReadStats{};
  ifaces_.clear();
  last_t_per_iface_.clear();
  last_t_ns_ = 0;
  have_last_t_ = false;
  skipped_messages_.clear();
}

bool CandumpReader::open(const std::string& path, const CandumpReaderOptions& options) {
  reset(options);
  name_ = path == "-" ? std::string("<stdin>") : path;
  if (path == "-") {
    file_ = stdin;
  } else {
    file_ = std::fopen(path.c_str(), "rb");
    if (file_ == nullptr) {
      error_ = path + ": cannot open the log: " + std::strerror(errno);
      done_ = failed_ = true;
      return false;
    }
    owns_file_ = true;
  }
  buf_.resize(kReadChunk);
  return true;
}

bool CandumpReader::open_text(std::string text, std::string display_name,
                              const CandumpReaderOptions& options) {
  reset(options);
  name_ = std::move(display_name);
  buf_.assign(text.begin(), text.end());
  end_ = buf_.size();
  eof_ = true;
  return true;
}

bool CandumpReader::fill() {
  if (eof_ || file_ == nullptr) return false;
  if (begin_ > 0) {
    std::memmove(buf_.data(), buf_.data() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
  }
  if (end_ == buf_.size()) return false;
  const std::size_t got = std::fread(buf_.data() + end_, 1, buf_.size() - end_, file_);
  end_ += got;
  if (got == 0) {
    if (std::ferror(file_) != 0) {
      error_ = name_ + ": read error after line " + std::to_string(line_no_) + ": " +
               std::strerror(errno);
      failed_ = true;
    }
    eof_ = true;
    return false;
  }
  return true;
}

bool CandumpReader::next_line(std::string_view& line, bool& had_newline, bool& too_long) {
  too_long = false;
  for (;;) {
    const char* base = buf_.data();
    const void* nl = begin_ < end_ ? std::memchr(base + begin_, '\n', end_ - begin_) : nullptr;
    if (nl != nullptr) {
      const auto pos = static_cast<std::size_t>(static_cast<const char*>(nl) - base);
      line = std::string_view(base + begin_, pos - begin_);
      begin_ = pos + 1;
      had_newline = true;
      if (line.size() > kCandumpMaxInputLineLen) too_long = true;
      return true;
    }
    if (!eof_ && begin_ == 0 && end_ == buf_.size()) {
      // A line longer than the whole buffer: drop it up to its newline.
      too_long = true;
      for (;;) {
        begin_ = end_ = 0;
        if (!fill()) break;
        const void* nl2 = std::memchr(buf_.data(), '\n', end_);
        if (nl2 != nullptr) {
          begin_ = static_cast<std::size_t>(static_cast<const char*>(nl2) - buf_.data()) + 1;
          line = std::string_view();
          had_newline = true;
          return true;
        }
      }
      if (failed_) return false;
      line = std::string_view();
      had_newline = false;
      return true;
    }
    if (!eof_) {
      fill();
      if (failed_) return false;
      continue;
    }
    if (begin_ < end_) {
      line = std::string_view(base + begin_, end_ - begin_);
      begin_ = end_;
      had_newline = false;
      if (line.size() > kCandumpMaxInputLineLen) too_long = true;
      return true;
    }
    return false;
  }
}

std::string CandumpReader::where(std::uint64_t line, std::uint32_t column) const {
  return name_ + ":" + std::to_string(line) + ":" + std::to_string(column) + ": ";
}

bool CandumpReader::reject(CandumpError e, std::uint32_t column, const char* sentence) {
  std::string msg = where(line_no_, column) + sentence;
  if (!options_.lenient) {
    error_ = std::move(msg);
    done_ = failed_ = true;
    return true;
  }
  ++stats_.skipped_lines;
  ++stats_.skipped_by_error[static_cast<std::size_t>(e)];
  if (skipped_messages_.size() < options_.max_kept_messages) {
    skipped_messages_.push_back(std::move(msg));
  }
  return false;
}

int CandumpReader::find_or_add_iface(std::string_view name) {
  for (std::size_t k = 0; k < ifaces_.size(); ++k) {
    if (ifaces_[k] == name) return static_cast<int>(k);
  }
  if (ifaces_.size() >= kMaxInterfaces) return -1;
  ifaces_.emplace_back(name);
  last_t_per_iface_.push_back(std::numeric_limits<std::int64_t>::min());
  return static_cast<int>(ifaces_.size() - 1);
}

ReadResult CandumpReader::next(CandumpRecord& out) {
  for (;;) {
    if (done_) return failed_ ? ReadResult::kError : ReadResult::kEnd;
    std::string_view line;
    bool had_newline = false;
    bool too_long = false;
    if (!next_line(line, had_newline, too_long)) {
      done_ = true;
      continue;
    }
    ++line_no_;
    ++stats_.lines_read;
    if (too_long) {
      char msg[128];
      std::snprintf(msg, sizeof msg, "the line is longer than %zu characters; not a candump line",
                    kCandumpMaxInputLineLen);
      if (reject(CandumpError::kLineTooLong, 1, msg)) return ReadResult::kError;
      continue;
    }
    CandumpLine parsed;
    CandumpIssue issue;
    const CandumpLineKind kind = parse_candump_line(line, parsed, issue);
    if (kind == CandumpLineKind::kBlank) {
      ++stats_.blank_lines;
      continue;
    }
    if (kind == CandumpLineKind::kComment) {
      ++stats_.comment_lines;
      continue;
    }
    if (!had_newline) {
      if (reject(CandumpError::kTruncatedLine, static_cast<std::uint32_t>(line.size() + 1),
                 "the last line has no newline; the file looks truncated, so the line is not "
                 "used")) {
        return ReadResult::kError;
      }
      continue;
    }
    if (kind == CandumpLineKind::kError) {
      if (reject(issue.error, issue.column, issue.message.data())) return ReadResult::kError;
      continue;
    }
    const int idx = find_or_add_iface(parsed.iface);
    if (idx < 0) {
      char msg[128];
      std::snprintf(msg, sizeof msg, "more than %zu different interface names in one log",
                    kMaxInterfaces);
      if (reject(CandumpError::kTooManyInterfaces, 1, msg)) return ReadResult::kError;
      continue;
    }
    const auto uidx = static_cast<std::size_t>(idx);
    if (options_.time_order != TimeOrder::kNone) {
      const bool global = options_.time_order == TimeOrder::kGlobal;
      const bool have = global
                            ? have_last_t_
                            : last_t_per_iface_[uidx] != std::numeric_limits<std::int64_t>::min();
      const std::int64_t prev = global ? last_t_ns_ : last_t_per_iface_[uidx];
      if (have && parsed.t_log_ns < prev) {
        char msg[200];
        std::snprintf(msg, sizeof msg,
                      "the timestamp %lld.%06lld goes backwards: the previous frame%s%s was at "
                      "%lld.%06lld",
                      static_cast<long long>(parsed.t_log_ns / kNsPerS),
                      static_cast<long long>((parsed.t_log_ns % kNsPerS) / 1000),
                      global ? "" : " on ", global ? "" : ifaces_[uidx].c_str(),
                      static_cast<long long>(prev / kNsPerS),
                      static_cast<long long>((prev % kNsPerS) / 1000));
        if (reject(CandumpError::kTimestampBackwards, 2, msg)) return ReadResult::kError;
        continue;
      }
      last_t_ns_ = parsed.t_log_ns;
      have_last_t_ = true;
      last_t_per_iface_[uidx] = parsed.t_log_ns;
    }
    out.t_log_ns = parsed.t_log_ns;
    out.iface_index = static_cast<std::uint16_t>(idx);
    out.iface = ifaces_[uidx];
    out.len8_dlc = parsed.len8_dlc;
    out.direction = parsed.direction;
    out.line = line_no_;
    out.frame = parsed.frame;
    ++stats_.frames;
    return ReadResult::kFrame;
  }
}

namespace {

bool load_from(CandumpReader& reader, CandumpLog& out, std::string& error) {
  out = CandumpLog{};
  CandumpRecord rec;
  ReadResult r;
  while ((r = reader.next(rec)) == ReadResult::kFrame) {
    CandumpLoggedFrame lf;
    lf.t_log_ns = rec.t_log_ns;
    lf.iface_index = rec.iface_index;
    lf.len8_dlc = rec.len8_dlc;
    lf.direction = rec.direction;
    lf.line = rec.line;
    lf.frame = rec.frame;
    out.frames.push_back(lf);
  }
  out.interfaces = reader.interfaces();
  out.stats = reader.stats();
  out.skipped_messages = reader.skipped_messages();
  if (r == ReadResult::kError) {
    error = reader.error();
    return false;
  }
  return true;
}

}  // namespace

bool load_candump_log(const std::string& path, CandumpLog& out, std::string& error,
                      const CandumpReaderOptions& options) {
  CandumpReader reader;
  if (!reader.open(path, options)) {
    out = CandumpLog{};
    error = reader.error();
    return false;
  }
  return load_from(reader, out, error);
}

bool load_candump_text(std::string text, std::string display_name, CandumpLog& out,
                       std::string& error, const CandumpReaderOptions& options) {
  CandumpReader reader;
  if (!reader.open_text(std::move(text), std::move(display_name), options)) {
    error = reader.error();
    return false;
  }
  return load_from(reader, out, error);
}

}  // namespace tcss::hal
