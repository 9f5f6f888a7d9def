#include "drivers/controller/protocol_frames.hpp"

#include "drivers/e2e/e2e.hpp"

namespace tcss::drivers::controller {
namespace {

static_assert(6 + 4 * kProtocolValues == kString1Offset, "values end where string1 starts");
static_assert(kString1Offset + kProtocolStringBytes == kString2Offset);
static_assert(kString2Offset + kProtocolStringBytes == kProtocolFrameLen,
              "protocol frame layout fills 64 bytes");

void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
  p[2] = static_cast<std::uint8_t>(v >> 16);
  p[3] = static_cast<std::uint8_t>(v >> 24);
}

std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

/// A field is well formed when it holds a NUL and only NULs after the first one.
bool well_formed(const char* s) noexcept {
  int i = 0;
  while (i < kProtocolStringBytes && s[i] != '\0')
    ++i;
  if (i == kProtocolStringBytes) return false;
  for (; i < kProtocolStringBytes; ++i) {
    if (s[i] != '\0') return false;
  }
  return true;
}

std::uint32_t id_of(bool request, std::uint8_t arm) noexcept {
  if (request) return arm == 0 ? kRequestLeftId : kRequestRightId;
  return arm == 0 ? kAnswerLeftId : kAnswerRightId;
}

std::uint16_t data_id_of(std::uint32_t id) noexcept {
  switch (id) {
    case kRequestLeftId:
      return kRequestLeftDataId;
    case kRequestRightId:
      return kRequestRightDataId;
    case kAnswerLeftId:
      return kAnswerLeftDataId;
    default:
      return kAnswerRightDataId;
  }
}

ProtocolCodecStatus encode(bool request, const ProtocolMessage& m, hal::CanFrame& out) noexcept {
  if (m.arm >= kProtocolArms) return ProtocolCodecStatus::kArmMismatch;
  if (static_cast<std::uint8_t>(m.instruction) > kProtocolInstructionMax) {
    return ProtocolCodecStatus::kUnknownInstruction;
  }
  if (!well_formed(m.string1.data()) || !well_formed(m.string2.data())) {
    return ProtocolCodecStatus::kUnterminatedString;
  }
  hal::CanFrame f;
  f.id = id_of(request, m.arm);
  f.len = kProtocolFrameLen;
  f.flags = hal::kFlagFd | hal::kFlagBrs;
  std::uint8_t* d = f.data.data();
  d[2] = m.counter;
  d[3] = static_cast<std::uint8_t>(m.instruction);
  d[4] = m.arm;
  d[5] = request ? 0 : m.request_counter;
  for (int i = 0; i < kProtocolValues; ++i)
    put_u32(d + 6 + 4 * i, static_cast<std::uint32_t>(m.value[i]));
  for (int i = 0; i < kProtocolStringBytes; ++i) {
    d[kString1Offset + i] = static_cast<std::uint8_t>(m.string1[i]);
    d[kString2Offset + i] = static_cast<std::uint8_t>(m.string2[i]);
  }
  const std::uint16_t crc = e2e_fd_crc(data_id_of(f.id), d, kProtocolFrameLen);
  d[0] = static_cast<std::uint8_t>(crc & 0xFF);
  d[1] = static_cast<std::uint8_t>(crc >> 8);
  out = f;
  return ProtocolCodecStatus::kOk;
}

ProtocolCodecStatus decode(bool request, const hal::CanFrame& f, ProtocolMessage& m) noexcept {
  if (request ? !is_request_id(f.id) : !is_answer_id(f.id)) return ProtocolCodecStatus::kUnknownId;
  if (!f.is_fd() || f.len != kProtocolFrameLen) return ProtocolCodecStatus::kBadLength;
  const std::uint8_t* d = f.data.data();
  const std::uint16_t crc = static_cast<std::uint16_t>(d[0] | (d[1] << 8));
  if (crc != e2e_fd_crc(data_id_of(f.id), d, kProtocolFrameLen)) {
    return ProtocolCodecStatus::kBadCrc;
  }
  const std::uint8_t arm = (f.id == kRequestLeftId || f.id == kAnswerLeftId) ? 0 : 1;
  if (d[4] != arm) return ProtocolCodecStatus::kArmMismatch;
  if (d[3] > kProtocolInstructionMax) return ProtocolCodecStatus::kUnknownInstruction;
  if (request && d[5] != 0) return ProtocolCodecStatus::kReserved;
  ProtocolMessage r;
  for (int i = 0; i < kProtocolStringBytes; ++i) {
    r.string1[i] = static_cast<char>(d[kString1Offset + i]);
    r.string2[i] = static_cast<char>(d[kString2Offset + i]);
  }
  if (!well_formed(r.string1.data()) || !well_formed(r.string2.data())) {
    return ProtocolCodecStatus::kUnterminatedString;
  }
  r.arm = arm;
  r.counter = d[2];
  r.instruction = static_cast<ProtocolInstruction>(d[3]);
  r.request_counter = d[5];
  for (int i = 0; i < kProtocolValues; ++i)
    r.value[i] = static_cast<std::int32_t>(get_u32(d + 6 + 4 * i));
  r.t_rx_ns = f.t_rx_ns;
  m = r;
  return ProtocolCodecStatus::kOk;
}

}  // namespace

bool set_protocol_string(std::array<char, kProtocolStringBytes>& field, const char* text) noexcept {
  field.fill('\0');
  if (text == nullptr) return true;
  int i = 0;
  for (; i < kProtocolStringChars && text[i] != '\0'; ++i)
    field[i] = text[i];
  return text[i] == '\0';
}

ProtocolCodecStatus encode_request(const ProtocolMessage& m, hal::CanFrame& out) noexcept {
  return encode(true, m, out);
}

ProtocolCodecStatus encode_answer(const ProtocolMessage& m, hal::CanFrame& out) noexcept {
  return encode(false, m, out);
}

ProtocolCodecStatus decode_request(const hal::CanFrame& f, ProtocolMessage& m) noexcept {
  return decode(true, f, m);
}

ProtocolCodecStatus decode_answer(const hal::CanFrame& f, ProtocolMessage& m) noexcept {
  return decode(false, f, m);
}

const char* describe(ProtocolCodecStatus s) noexcept {
  switch (s) {
    case ProtocolCodecStatus::kOk:
      return "ok";
    case ProtocolCodecStatus::kUnknownId:
      return "the CAN ID is not a protocol frame of this direction";
    case ProtocolCodecStatus::kBadLength:
      return "a protocol frame must be a 64-byte CAN FD frame";
    case ProtocolCodecStatus::kBadCrc:
      return "the E2E CRC does not match the frame";
    case ProtocolCodecStatus::kArmMismatch:
      return "the arm byte does not match the CAN ID";
    case ProtocolCodecStatus::kUnknownInstruction:
      return "the Instruction code is not one tcss knows";
    case ProtocolCodecStatus::kUnterminatedString:
      return "a string field is not NUL-terminated and NUL-padded within 17 bytes";
    case ProtocolCodecStatus::kReserved:
      return "reserved byte 5 of a request is not 0";
  }
  return "unknown codec status";
}

}  // namespace tcss::drivers::controller
