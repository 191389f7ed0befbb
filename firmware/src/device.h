// Copyright 2026 spa_gripper contributors
// SPDX-License-Identifier: Apache-2.0
//
// The device side of the protocol on the Mega: sampling, framing, pumps, watchdog, interlock.
#pragma once

#include <stdint.h>

#include "config.h"
#include "pins.h"
#include "protocol.h"

struct DeviceCounters {
  uint16_t watchdog_trips;
  uint16_t bad_payload;
  uint16_t unknown_type;
  uint16_t rx_overruns;
  uint16_t interlock_trips;
};

class Device {
 public:
  void begin();
  void poll();   // one pass of the main loop; never blocks longer than a frame write

  // Read by the firmware-in-the-loop bench from the simulator's memory (see
  // sim/firmware_bench.c): the longest pass of poll() and the free RAM, both measured here.
  static volatile uint16_t worst_loop_us;
  static volatile uint16_t free_ram_bytes;

 private:
  void read_host();
  void handle(const protocol::Frame& frame);
  void take_pump(const protocol::Frame& frame);
  void sample_pressures();
  void apply_outputs();
  void idle_until_due();
  void check_watchdog(uint32_t now_ms);
  void send_sensor(uint32_t now_us);
  void send_status();
  void send_version();
  void send_error(uint8_t code, uint8_t detail);
  void send(uint8_t type, const uint8_t* payload, uint8_t length);
  uint8_t flags() const;
  static void bump(uint16_t& counter);
  static uint16_t measure_free_ram();

  protocol::Decoder decoder_;
  DeviceCounters counters_ = {};
  uint16_t sequence_ = 0;
  int16_t speed_centi_[pins::kFingers] = {};   // commanded, 0.01 rad/s
  int16_t applied_centi_[pins::kFingers] = {};   // what the outputs are set to
  bool outputs_set_ = false;
  uint16_t pressure_counts_[pins::kFingers] = {};
  bool interlocking_[pins::kFingers] = {};
  bool pressure_fault_[pins::kFingers] = {};
  bool tripped_ = true;                        // no PUMP yet: pumps held at zero
  bool command_rejected_ = false;
  uint32_t last_valid_ms_ = 0;
  uint32_t next_sample_us_ = 0;
  uint32_t next_interlock_us_ = 0;
  uint32_t last_status_ms_ = 0;
  uint32_t last_error_ms_[7] = {};
  bool error_sent_[7] = {};
};
