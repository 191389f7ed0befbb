// Copyright 2026 spa_gripper contributors
// SPDX-License-Identifier: Apache-2.0
//
// Framing of docs/protocol.md (version 2), without Arduino dependencies: the encoder and the
// incremental decoder with its counters.  The decoder checks version, then length, then CRC,
// and on the first failure drops one byte and rescans (a valid frame behind garbage is kept).
#pragma once

#include <stddef.h>
#include <stdint.h>

namespace protocol {

constexpr uint8_t kStart0 = 0xA5;
constexpr uint8_t kStart1 = 0x5A;
constexpr uint8_t kVersion = 2;
constexpr uint8_t kHeaderSize = 7;      // marker 2, version, type, sequence 2, length
constexpr uint8_t kMaxPayload = 64;
constexpr uint8_t kMaxFrame = kHeaderSize + kMaxPayload + 2;

enum FrameType : uint8_t {
  kHello = 0x01,
  kVersionFrame = 0x02,
  kSensor = 0x10,
  kPump = 0x20,
  kHeartbeat = 0x21,
  kStatus = 0x30,
  kError = 0x31,
};

enum StatusFlag : uint8_t {
  kFlagWatchdog = 0x01,
  kFlagStrokeEnd = 0x02,
  kFlagPressureRange = 0x04,
  kFlagCommandRejected = 0x08,
  kFlagInterlock = 0x10,
};

enum ErrorCode : uint8_t {
  kErrBadPayload = 1,
  kErrUnknownType = 2,
  kErrRxOverrun = 3,
  kErrPressureSensor = 4,
  kErrInterlock = 5,
  kErrWatchdog = 6,
};

// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, xorout 0.
uint16_t crc16(const uint8_t* data, size_t length, uint16_t crc = 0xFFFF);

// Writes one frame into out (at least kHeaderSize + length + 2 bytes); returns its size.
size_t encode(uint8_t* out, uint8_t type, uint16_t sequence, const uint8_t* payload,
              uint8_t length);

struct DecoderCounters {
  uint16_t frames;
  uint16_t bad_crc;
  uint16_t bad_length;
  uint16_t bad_version;
  uint16_t discarded_bytes;
};

struct Frame {
  uint8_t type;
  uint16_t sequence;
  uint8_t length;
  const uint8_t* payload;   // valid until the next feed()
};

class Decoder {
 public:
  Decoder();
  // Feeds one byte; returns true when it completed a valid frame (then frame() holds it).
  bool feed(uint8_t byte);
  // After a frame: returns true if another complete frame was already buffered behind it
  // (possible only behind a false start marker); frame() then holds that one.
  bool more();
  const Frame& frame() const { return frame_; }
  const DecoderCounters& counters() const { return counters_; }

 private:
  bool scan();
  void drop(uint8_t count);
  static void saturating_increment(uint16_t& counter);

  uint8_t buffer_[kMaxFrame];
  uint8_t size_;
  uint8_t pending_;          // bytes of the last returned frame, removed at the next feed
  Frame frame_;
  DecoderCounters counters_;
};

}  // namespace protocol
