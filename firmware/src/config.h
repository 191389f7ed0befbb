// Copyright 2026 spa_gripper contributors
// SPDX-License-Identifier: Apache-2.0
//
// Build-time configuration (scripts/build_firmware.sh passes -D values from the design preset).
#pragma once

#include <stdint.h>

#ifndef SPA_SAFE_PRESSURE_PA
#define SPA_SAFE_PRESSURE_PA 90000.0  // design1's safe pressure, Pa gauge
#endif

#ifndef SPA_MAX_MOTOR_SPEED_CENTI
#define SPA_MAX_MOTOR_SPEED_CENTI 10000  // pump.max_motor_speed, 0.01 rad/s (100 rad/s)
#endif

#ifndef SPA_END_SWITCHES
#define SPA_END_SWITCHES 0  // 1: plunger end switches wired on pins::kEndFront/kEndBack
#endif

namespace config {

constexpr uint8_t kProtocolVersion = 2;
constexpr uint8_t kFirmwareMajor = 2;
constexpr uint8_t kFirmwareMinor = 0;
constexpr uint8_t kFirmwarePatch = 0;

constexpr uint16_t kSampleRateHz = 100;          // SENSOR frames
constexpr uint32_t kSamplePeriodUs = 1000000UL / kSampleRateHz;
constexpr uint32_t kInterlockPeriodUs = 1000;    // pressure interlock loop, 1 kHz
constexpr uint32_t kStatusPeriodMs = 1000;       // STATUS frames
constexpr uint32_t kWatchdogMs = 200;            // no valid PUMP/HEARTBEAT: pumps stop
constexpr uint32_t kErrorHoldoffMs = 100;        // at most one ERROR per code this often

// The pressure sensor: 0.5-4.5 V for 0-80 psi; counts / 1023 is the fraction of 5 V.
constexpr float kFullScalePa = 80.0f * 6894.757f;
constexpr float kLowFraction = 0.1f;
constexpr float kHighFraction = 0.9f;
constexpr float kRangeTolerance = 0.02f;         // fraction of the supply
constexpr uint16_t counts_of_pressure(float gauge_pa) {
  return static_cast<uint16_t>(
      1023.0f * (kLowFraction + (kHighFraction - kLowFraction) * gauge_pa / kFullScalePa));
}
// At or above this reading a pump may only retract (rounded down: the reading that trips it
// is at or below the safe pressure, never above).
constexpr uint16_t kInterlockCounts = counts_of_pressure(SPA_SAFE_PRESSURE_PA);
// The motor keeps turning for its lag (~10 ms) after the interlock cuts it, so at speed the
// trip point is lowered ahead of it: by kLagMargin of the safe pressure at full speed,
// proportionally less below (measured in simavr against the core plant: without it, full
// speed overshot the safe pressure by 4.6 %).
constexpr float kLagMargin = 0.05f;
constexpr uint16_t kZeroCounts = counts_of_pressure(0.0f);
// Outside [kSensorLowCounts, kSensorHighCounts] a reading is a sensor fault.
constexpr uint16_t kSensorLowCounts =
    static_cast<uint16_t>(1023.0f * (kLowFraction - kRangeTolerance) + 0.999f);
constexpr uint16_t kSensorHighCounts =
    static_cast<uint16_t>(1023.0f * (kHighFraction + kRangeTolerance));

constexpr int16_t kMaxSpeedCenti = SPA_MAX_MOTOR_SPEED_CENTI;

}  // namespace config
