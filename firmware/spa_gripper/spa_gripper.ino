// Copyright 2026 spa_gripper contributors
// SPDX-License-Identifier: Apache-2.0
//
// spa_gripper firmware for the Arduino Mega 2560: docs/protocol.md, version 2.
//
// Streams SENSOR frames (both fingers' flex and pressure ADC, device time, status flags) at
// 100 Hz from power-up and STATUS once a second; answers HELLO with VERSION and STATUS;
// drives each finger's motor driver (PWM magnitude, direction pin) from PUMP frames; stops
// every pump when no valid PUMP or HEARTBEAT frame came for 200 ms; and runs the pressure
// interlock at 1 kHz: while a finger's pressure is at or above the safe pressure its pump may
// only retract, whatever the host says.  Built without the Arduino IDE by
// scripts/build_firmware.sh (no prototype generation: everything is declared before use).
#include <Arduino.h>

#include "../src/config.h"
#include "../src/device.h"
#include "../src/pins.h"

Device device;

void setup() {
  device.begin();
}

void loop() {
  device.poll();
}
