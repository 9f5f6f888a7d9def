#include "drivers/ir_board/ir_board.hpp"

#include "drivers/e2e/e2e.hpp"

namespace tcss::drivers::ir_board {
namespace {

constexpr std::uint8_t kNoSpot = 0xFF;

bool valid_distance(std::uint16_t d) noexcept {
  return (d >= kRangeMinMm && d <= kRangeMaxMm) || d == kNothingInRange || d == kTooClose ||
         d == kSpotFault;
}

void seal(hal::CanFrame& f, std::uint16_t data_id) noexcept {
  f.data[0] = e2e_classic_crc(data_id, f.data.data(), 8);
}

bool crc_ok(const hal::CanFrame& f, std::uint16_t data_id) noexcept {
  return f.data[0] == e2e_classic_crc(data_id, f.data.data(), 8);
}

CodecStatus check_shape(const hal::CanFrame& f) noexcept {
  if (f.is_fd() || f.len != 8 || f.is_extended() || (f.flags & hal::kFlagRtr) != 0) {
    return CodecStatus::kBadLength;
  }
  return CodecStatus::kOk;
}

}  // namespace

IrFrameKind classify(std::uint32_t can_id, std::uint8_t& board) noexcept {
  if (can_id >= kReadingBaseId && can_id < kReadingBaseId + kMaxBoards) {
    board = static_cast<std::uint8_t>(can_id - kReadingBaseId);
    return IrFrameKind::kReading;
  }
  if (can_id >= kStatusBaseId && can_id < kStatusBaseId + kMaxBoards) {
    board = static_cast<std::uint8_t>(can_id - kStatusBaseId);
    return IrFrameKind::kStatus;
  }
  return IrFrameKind::kNone;
}

CodecStatus encode_reading(const ReadingFrame& r, hal::CanFrame& out) noexcept {
  if (r.board >= kMaxBoards || r.counter > 15 || r.status > 15 || r.count < 1 || r.count > 2) {
    return CodecStatus::kOutOfRange;
  }
  for (int i = 0; i < r.count; ++i) {
    if (r.reading[i].spot >= kMaxSpotsPerBoard || !valid_distance(r.reading[i].distance)) {
      return CodecStatus::kOutOfRange;
    }
  }
  hal::CanFrame f;
  f.id = kReadingBaseId + r.board;
  f.len = 8;
  f.data[1] = static_cast<std::uint8_t>(r.counter | (r.status << 4));
  f.data[2] = r.reading[0].spot;
  f.data[3] = static_cast<std::uint8_t>(r.reading[0].distance);
  f.data[4] = static_cast<std::uint8_t>(r.reading[0].distance >> 8);
  const bool two = r.count == 2;
  const std::uint16_t db = two ? r.reading[1].distance : std::uint16_t{kNothingInRange};
  f.data[5] = two ? r.reading[1].spot : kNoSpot;
  f.data[6] = static_cast<std::uint8_t>(db);
  f.data[7] = static_cast<std::uint8_t>(db >> 8);
  seal(f, static_cast<std::uint16_t>(kReadingDataIdBase + r.board));
  out = f;
  return CodecStatus::kOk;
}

CodecStatus decode_reading(const hal::CanFrame& f, ReadingFrame& out) noexcept {
  std::uint8_t board = 0;
  if (classify(f.id, board) != IrFrameKind::kReading) return CodecStatus::kUnknownId;
  if (const CodecStatus s = check_shape(f); s != CodecStatus::kOk) return s;
  if (!crc_ok(f, static_cast<std::uint16_t>(kReadingDataIdBase + board)))
    return CodecStatus::kBadCrc;
  ReadingFrame r;
  r.board = board;
  r.counter = f.data[1] & 0x0F;
  r.status = static_cast<std::uint8_t>(f.data[1] >> 4);
  r.reading[0].spot = f.data[2];
  r.reading[0].distance = static_cast<std::uint16_t>(f.data[3] | (f.data[4] << 8));
  r.count = f.data[5] == kNoSpot ? 1 : 2;
  r.reading[1].spot = f.data[5];
  r.reading[1].distance = static_cast<std::uint16_t>(f.data[6] | (f.data[7] << 8));
  for (int i = 0; i < r.count; ++i) {
    if (r.reading[i].spot >= kMaxSpotsPerBoard || !valid_distance(r.reading[i].distance)) {
      return CodecStatus::kOutOfRange;
    }
  }
  if (r.count == 1 && r.reading[1].distance != kNothingInRange) return CodecStatus::kReserved;
  out = r;
  return CodecStatus::kOk;
}

CodecStatus encode_status(const StatusFrame& s, hal::CanFrame& out) noexcept {
  if (s.board >= kMaxBoards || s.counter > 15 || s.status > 15 || s.spots < 1 ||
      s.spots > kMaxSpotsPerBoard) {
    return CodecStatus::kOutOfRange;
  }
  hal::CanFrame f;
  f.id = kStatusBaseId + s.board;
  f.len = 8;
  f.data[1] = static_cast<std::uint8_t>(s.counter | (s.status << 4));
  f.data[2] = s.spots;
  f.data[3] = s.firmware;
  f.data[4] = static_cast<std::uint8_t>(s.supply_mv);
  f.data[5] = static_cast<std::uint8_t>(s.supply_mv >> 8);
  f.data[6] = static_cast<std::uint8_t>(s.temperature_c);
  f.data[7] = 0;
  seal(f, static_cast<std::uint16_t>(kStatusDataIdBase + s.board));
  out = f;
  return CodecStatus::kOk;
}

CodecStatus decode_status(const hal::CanFrame& f, StatusFrame& out) noexcept {
  std::uint8_t board = 0;
  if (classify(f.id, board) != IrFrameKind::kStatus) return CodecStatus::kUnknownId;
  if (const CodecStatus st = check_shape(f); st != CodecStatus::kOk) return st;
  if (!crc_ok(f, static_cast<std::uint16_t>(kStatusDataIdBase + board)))
    return CodecStatus::kBadCrc;
  StatusFrame s;
  s.board = board;
  s.counter = f.data[1] & 0x0F;
  s.status = static_cast<std::uint8_t>(f.data[1] >> 4);
  s.spots = f.data[2];
  s.firmware = f.data[3];
  s.supply_mv = static_cast<std::uint16_t>(f.data[4] | (f.data[5] << 8));
  s.temperature_c = static_cast<std::int8_t>(f.data[6]);
  if (s.spots < 1 || s.spots > kMaxSpotsPerBoard) return CodecStatus::kOutOfRange;
  if (f.data[7] != 0) return CodecStatus::kReserved;
  out = s;
  return CodecStatus::kOk;
}

}  // namespace tcss::drivers::ir_board
