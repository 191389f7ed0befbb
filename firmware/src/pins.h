// Copyright 2026 spa_gripper contributors
// SPDX-License-Identifier: Apache-2.0
//
// The pin map of the spa_gripper Arduino Mega 2560 (the README's wiring table says the same).
// Fingers in wire order: 0 = left, 1 = right.
#pragma once

#include <stdint.h>

namespace pins {

constexpr uint8_t kFingers = 2;

// Analog inputs (0-5 V, 10-bit ADC, AVcc reference).
constexpr uint8_t kFlex[kFingers] = {0, 2};       // A0, A2: flex sensor dividers
constexpr uint8_t kPressure[kFingers] = {1, 3};   // A1, A3: 0.5-4.5 V ratiometric sensors

// Motor drivers: PWM (speed magnitude) and direction (high = forward, pressurizing).
// D5 is Timer 3 channel A, D6 Timer 4 channel A: both phase-correct PWM at 490 Hz.
constexpr uint8_t kMotorPwm[kFingers] = {5, 6};
constexpr uint8_t kMotorDir[kFingers] = {22, 23};

// Optional plunger end switches (active low, internal pull-ups), read only when the
// firmware is built with SPA_END_SWITCHES=1: front (fully pushed) and back (fully drawn).
constexpr uint8_t kEndFront[kFingers] = {24, 26};
constexpr uint8_t kEndBack[kFingers] = {25, 27};

// The on-board LED: lit while the watchdog holds the pumps.
constexpr uint8_t kLed = 13;

}  // namespace pins
