// Copyright 2026 spa_gripper contributors
// SPDX-License-Identifier: Apache-2.0
#include "protocol.h"

#include <string.h>

namespace protocol {

uint16_t crc16(const uint8_t* data, size_t length, uint16_t crc) {
  for (size_t i = 0; i < length; ++i) {
    crc ^= static_cast<uint16_t>(data[i]) << 8;
    for (uint8_t bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x8000) ? static_cast<uint16_t>((crc << 1) ^ 0x1021)
                           : static_cast<uint16_t>(crc << 1);
    }
  }
  return crc;
}

size_t encode(uint8_t* out, uint8_t type, uint16_t sequence, const uint8_t* payload,
              uint8_t length) {
  out[0] = kStart0;
  out[1] = kStart1;
  out[2] = kVersion;
  out[3] = type;
  out[4] = static_cast<uint8_t>(sequence & 0xFF);
  out[5] = static_cast<uint8_t>(sequence >> 8);
  out[6] = length;
  if (length) memcpy(out + kHeaderSize, payload, length);
  const uint16_t crc = crc16(out + 2, 5 + length);
  out[kHeaderSize + length] = static_cast<uint8_t>(crc & 0xFF);
  out[kHeaderSize + length + 1] = static_cast<uint8_t>(crc >> 8);
  return kHeaderSize + length + 2;
}

Decoder::Decoder() : size_(0), pending_(0), frame_(), counters_() {}

void Decoder::saturating_increment(uint16_t& counter) {
  if (counter != 0xFFFF) ++counter;
}

void Decoder::drop(uint8_t count) {
  memmove(buffer_, buffer_ + count, size_ - count);
  size_ -= count;
}

bool Decoder::feed(uint8_t byte) {
  if (pending_) {
    drop(pending_);
    pending_ = 0;
  }
  if (size_ == kMaxFrame) {
    // Cannot happen (scan() keeps at most one incomplete frame), but never overflow.
    drop(1);
    saturating_increment(counters_.discarded_bytes);
  }
  buffer_[size_++] = byte;
  return scan();
}

bool Decoder::more() {
  if (pending_) {
    drop(pending_);
    pending_ = 0;
  }
  return scan();
}

bool Decoder::scan() {
  for (;;) {
    // 1. The start marker; a trailing 0xA5 may be its first half.
    uint8_t start = 0;
    while (start < size_ && !(buffer_[start] == kStart0 &&
                              (start + 1 == size_ || buffer_[start + 1] == kStart1))) {
      ++start;
    }
    if (start) {
      for (uint8_t i = 0; i < start; ++i) saturating_increment(counters_.discarded_bytes);
      drop(start);
    }
    if (size_ < kHeaderSize) return false;
    // 3. Version, 4. length, 5. the whole frame, 6. CRC: the first failure drops one byte.
    if (buffer_[2] != kVersion) {
      saturating_increment(counters_.bad_version);
      saturating_increment(counters_.discarded_bytes);
      drop(1);
      continue;
    }
    const uint8_t length = buffer_[6];
    if (length > kMaxPayload) {
      saturating_increment(counters_.bad_length);
      saturating_increment(counters_.discarded_bytes);
      drop(1);
      continue;
    }
    const uint8_t end = kHeaderSize + length + 2;
    if (size_ < end) return false;
    const uint16_t crc = static_cast<uint16_t>(buffer_[kHeaderSize + length]) |
                         static_cast<uint16_t>(buffer_[kHeaderSize + length + 1]) << 8;
    if (crc != crc16(buffer_ + 2, 5 + length)) {
      saturating_increment(counters_.bad_crc);
      saturating_increment(counters_.discarded_bytes);
      drop(1);
      continue;
    }
    frame_.type = buffer_[3];
    frame_.sequence = static_cast<uint16_t>(buffer_[4]) | static_cast<uint16_t>(buffer_[5]) << 8;
    frame_.length = length;
    frame_.payload = buffer_ + kHeaderSize;
    saturating_increment(counters_.frames);
    pending_ = end;
    return true;
  }
}

}  // namespace protocol
