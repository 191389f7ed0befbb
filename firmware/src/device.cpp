// Copyright 2026 spa_gripper contributors
// SPDX-License-Identifier: Apache-2.0
#include "device.h"

#include <Arduino.h>
#include <avr/interrupt.h>
#include <avr/sleep.h>

volatile uint16_t Device::worst_loop_us = 0;
volatile uint16_t Device::free_ram_bytes = 0;

namespace {

void put_u16(uint8_t* out, uint16_t value) {
  out[0] = static_cast<uint8_t>(value & 0xFF);
  out[1] = static_cast<uint8_t>(value >> 8);
}

// Wakes the CPU when a conversion ends or the loop's next deadline comes (idle sleep keeps
// the timers, the UART and the ADC running; any interrupt ends it).
EMPTY_INTERRUPT(ADC_vect);
EMPTY_INTERRUPT(TIMER5_COMPA_vect);

// Timer5 (no pin of ours uses it) counts freely at 16 MHz / 64 and wakes the loop by compare
// A; normal mode, so OCR5A takes effect at once (PWM modes would buffer it until TOP).
constexpr uint8_t kTimer5TickUs = 4;
constexpr uint16_t kMaxSleepTicks = 2500;   // 10 ms: the longest the loop waits for a deadline

// Sleeps (idle) until `done()` holds, each interrupt giving it another look.  Interrupts
// are off between the test and SLEEP; `sei` then runs one more instruction (SLEEP) before
// any interrupt, so a wake-up cannot fall between them and be missed.
template <typename Done>
void idle_until(Done done) {
  set_sleep_mode(SLEEP_MODE_IDLE);
  for (;;) {
    cli();
    if (done()) {
      sei();
      return;
    }
    sleep_enable();
    sei();
    sleep_cpu();
    sleep_disable();
  }
}

// analogRead with the CPU asleep during the 104 us conversion instead of polling ADSC
// (the same reference, clock and result; quieter, and the simulator skips the wait).
uint16_t read_adc(uint8_t channel) {
  ADCSRB = (ADCSRB & ~(1 << MUX5)) | (((channel >> 3) & 0x01) << MUX5);
  ADMUX = (DEFAULT << 6) | (channel & 0x07);
  ADCSRA |= (1 << ADIF);                  // a stale completion flag must not fire now
  ADCSRA |= (1 << ADIE) | (1 << ADSC);
  idle_until([] { return !(ADCSRA & (1 << ADSC)); });
  ADCSRA &= ~(1 << ADIE);
  const uint8_t low = ADCL;               // ADCL first: it locks ADCH until read
  const uint8_t high = ADCH;
  return static_cast<uint16_t>(high) << 8 | low;
}

uint8_t expected_length(uint8_t type) {
  switch (type) {
    case protocol::kHello:
    case protocol::kHeartbeat:
      return 0;
    case protocol::kPump:
      return 2 * pins::kFingers;
    default:
      return 0xFF;   // not a host-to-device type
  }
}

}  // namespace

void Device::bump(uint16_t& counter) {
  if (counter != 0xFFFF) ++counter;
}

uint16_t Device::measure_free_ram() {
  // The gap between the heap's end (or the end of .bss) and the stack pointer.
  extern int __heap_start;
  extern int* __brkval;
  int here;
  const int* heap_end = __brkval ? __brkval : &__heap_start;
  return static_cast<uint16_t>(reinterpret_cast<int>(&here) - reinterpret_cast<int>(heap_end));
}

void Device::begin() {
  for (uint8_t i = 0; i < pins::kFingers; ++i) {
    pinMode(pins::kMotorDir[i], OUTPUT);
    digitalWrite(pins::kMotorDir[i], LOW);
    pinMode(pins::kMotorPwm[i], OUTPUT);
    analogWrite(pins::kMotorPwm[i], 0);
#if SPA_END_SWITCHES
    pinMode(pins::kEndFront[i], INPUT_PULLUP);
    pinMode(pins::kEndBack[i], INPUT_PULLUP);
#endif
  }
  pinMode(pins::kLed, OUTPUT);
  Serial.begin(115200);
  TCCR5A = 0;                                 // normal mode (the core set 8-bit PWM)
  TCCR5B = (1 << CS51) | (1 << CS50);         // 16 MHz / 64: 4 us per tick
  TIMSK5 = 0;
  const uint32_t now = micros();
  next_sample_us_ = now + config::kSamplePeriodUs;
  next_interlock_us_ = now;
  last_status_ms_ = millis();
  free_ram_bytes = measure_free_ram();
}

void Device::poll() {
  const uint32_t start = micros();
  read_host();
  check_watchdog(millis());
  if (static_cast<int32_t>(micros() - next_interlock_us_) >= 0) {
    next_interlock_us_ += config::kInterlockPeriodUs;
    sample_pressures();
  }
  apply_outputs();
  const uint32_t now = micros();
  if (static_cast<int32_t>(now - next_sample_us_) >= 0) {
    next_sample_us_ += config::kSamplePeriodUs;
    if (static_cast<int32_t>(now - next_sample_us_) > 0) {
      next_sample_us_ = now + config::kSamplePeriodUs;   // a stall must not burst
    }
    send_sensor(now);
  }
  if (millis() - last_status_ms_ >= config::kStatusPeriodMs) {
    last_status_ms_ = millis();
    send_status();
    const uint16_t free_now = measure_free_ram();
    if (free_now < free_ram_bytes) free_ram_bytes = free_now;
  }
  const uint32_t took = micros() - start;
  if (took > worst_loop_us) worst_loop_us = took > 0xFFFF ? 0xFFFF : took;
  idle_until_due();
}

void Device::idle_until_due() {
  // Sleep until the interlock or the sample is due (Timer5's compare A) or any interrupt:
  // a byte in, a byte out, Timer0's millis tick.
  const uint32_t now = micros();
  const int32_t to_interlock = static_cast<int32_t>(next_interlock_us_ - now);
  const int32_t to_sample = static_cast<int32_t>(next_sample_us_ - now);
  const int32_t wait_us = to_interlock < to_sample ? to_interlock : to_sample;
  if (wait_us < 3 * kTimer5TickUs) return;
  const uint32_t ticks = static_cast<uint32_t>(wait_us) / kTimer5TickUs;
  OCR5A = static_cast<uint16_t>(TCNT5 + (ticks > kMaxSleepTicks ? kMaxSleepTicks : ticks));
  TIFR5 = (1 << OCF5A);
  TIMSK5 |= (1 << OCIE5A);
  set_sleep_mode(SLEEP_MODE_IDLE);
  cli();
  if (Serial.available() == 0) {
    sleep_enable();
    sei();
    sleep_cpu();
    sleep_disable();
  }
  sei();
  TIMSK5 &= ~(1 << OCIE5A);
}

void Device::read_host() {
  // The core's receive buffer holds 64 bytes; found full, bytes may have been lost.
  int available = Serial.available();
  if (available >= SERIAL_RX_BUFFER_SIZE - 1) {
    bump(counters_.rx_overruns);
    send_error(protocol::kErrRxOverrun, static_cast<uint8_t>(available > 255 ? 255 : available));
  }
  while (available-- > 0) {
    const int byte = Serial.read();
    if (byte < 0) break;
    if (decoder_.feed(static_cast<uint8_t>(byte))) {
      handle(decoder_.frame());
      while (decoder_.more()) handle(decoder_.frame());
    }
  }
}

void Device::handle(const protocol::Frame& frame) {
  const uint8_t wanted = expected_length(frame.type);
  if (wanted == 0xFF) {
    bump(counters_.unknown_type);
    send_error(protocol::kErrUnknownType, frame.type);
    return;
  }
  if (frame.length != wanted) {
    bump(counters_.bad_payload);
    command_rejected_ = true;
    send_error(protocol::kErrBadPayload, frame.type);
    return;
  }
  switch (frame.type) {
    case protocol::kHello:
      send_version();
      send_status();
      break;
    case protocol::kPump:
      take_pump(frame);
      break;
    case protocol::kHeartbeat:
      last_valid_ms_ = millis();
      break;
  }
}

void Device::take_pump(const protocol::Frame& frame) {
  for (uint8_t i = 0; i < pins::kFingers; ++i) {
    int16_t value = static_cast<int16_t>(static_cast<uint16_t>(frame.payload[2 * i]) |
                                         static_cast<uint16_t>(frame.payload[2 * i + 1]) << 8);
    if (value > config::kMaxSpeedCenti) value = config::kMaxSpeedCenti;
    if (value < -config::kMaxSpeedCenti) value = -config::kMaxSpeedCenti;
    speed_centi_[i] = value;
  }
  last_valid_ms_ = millis();
  tripped_ = false;
  digitalWrite(pins::kLed, LOW);
}

void Device::check_watchdog(uint32_t now_ms) {
  if (tripped_ || now_ms - last_valid_ms_ <= config::kWatchdogMs) return;
  bool running = false;
  for (uint8_t i = 0; i < pins::kFingers; ++i) {
    running = running || speed_centi_[i] != 0;
    speed_centi_[i] = 0;
  }
  tripped_ = true;
  digitalWrite(pins::kLed, HIGH);
  if (running) {
    bump(counters_.watchdog_trips);
    send_error(protocol::kErrWatchdog, 0);
  }
}

void Device::sample_pressures() {
  for (uint8_t i = 0; i < pins::kFingers; ++i) {
    const uint16_t counts = read_adc(pins::kPressure[i]);
    pressure_counts_[i] = counts;
    const bool fault = counts < config::kSensorLowCounts || counts > config::kSensorHighCounts;
    if (fault && !pressure_fault_[i]) send_error(protocol::kErrPressureSensor, i);
    pressure_fault_[i] = fault;
    // A dead sensor cannot show the pressure: treat it as at the limit (retract only).
    const int16_t speed = speed_centi_[i] > 0 ? speed_centi_[i] : 0;
    // (Soft float on an AVR: computed only while the pump pushes.)
    const uint16_t lead = speed == 0 ? 0 : static_cast<uint16_t>(
        config::kLagMargin * (config::kInterlockCounts - config::kZeroCounts) * speed /
        config::kMaxSpeedCenti);
    const bool over = counts >= config::kInterlockCounts - lead || fault;
    if (over && !interlocking_[i] && speed_centi_[i] > 0) {
      bump(counters_.interlock_trips);
      send_error(protocol::kErrInterlock, i);
    }
    interlocking_[i] = over;
  }
}

void Device::apply_outputs() {
  for (uint8_t i = 0; i < pins::kFingers; ++i) {
    int16_t speed = tripped_ ? 0 : speed_centi_[i];
    if (speed > 0 && interlocking_[i]) speed = 0;   // forward cut at the safe pressure
#if SPA_END_SWITCHES
    if (speed > 0 && digitalRead(pins::kEndFront[i]) == LOW) speed = 0;
    if (speed < 0 && digitalRead(pins::kEndBack[i]) == LOW) speed = 0;
#endif
    // Unchanged outputs are not rewritten: the division and analogWrite cost more than a
    // loop pass otherwise does.
    if (outputs_set_ && speed == applied_centi_[i]) continue;
    applied_centi_[i] = speed;
    const uint16_t magnitude = static_cast<uint16_t>(speed < 0 ? -speed : speed);
    const uint8_t duty = static_cast<uint8_t>(
        (static_cast<uint32_t>(magnitude) * 255U + config::kMaxSpeedCenti / 2) /
        config::kMaxSpeedCenti);
    digitalWrite(pins::kMotorDir[i], speed > 0 ? HIGH : LOW);
    analogWrite(pins::kMotorPwm[i], duty);
  }
  outputs_set_ = true;
}

uint8_t Device::flags() const {
  uint8_t out = tripped_ ? protocol::kFlagWatchdog : 0;
  for (uint8_t i = 0; i < pins::kFingers; ++i) {
    if (pressure_fault_[i]) out |= protocol::kFlagPressureRange;
    if (interlocking_[i] && speed_centi_[i] > 0) out |= protocol::kFlagInterlock;
#if SPA_END_SWITCHES
    if (digitalRead(pins::kEndFront[i]) == LOW || digitalRead(pins::kEndBack[i]) == LOW) {
      out |= protocol::kFlagStrokeEnd;
    }
#endif
  }
  if (command_rejected_) out |= protocol::kFlagCommandRejected;
  return out;
}

void Device::send_sensor(uint32_t now_us) {
  uint8_t payload[5 + 4 * pins::kFingers];
  payload[0] = static_cast<uint8_t>(now_us & 0xFF);
  payload[1] = static_cast<uint8_t>((now_us >> 8) & 0xFF);
  payload[2] = static_cast<uint8_t>((now_us >> 16) & 0xFF);
  payload[3] = static_cast<uint8_t>((now_us >> 24) & 0xFF);
  payload[4] = flags();
  command_rejected_ = false;
  for (uint8_t i = 0; i < pins::kFingers; ++i) {
    put_u16(payload + 5 + 4 * i, read_adc(pins::kFlex[i]));
    put_u16(payload + 7 + 4 * i, pressure_counts_[i]);
  }
  send(protocol::kSensor, payload, sizeof(payload));
}

void Device::send_status() {
  const protocol::DecoderCounters& d = decoder_.counters();
  uint8_t payload[17];
  payload[0] = flags();
  const uint16_t values[8] = {counters_.watchdog_trips, d.bad_crc, d.bad_length, d.bad_version,
                              counters_.bad_payload, counters_.unknown_type,
                              counters_.rx_overruns, counters_.interlock_trips};
  for (uint8_t i = 0; i < 8; ++i) put_u16(payload + 1 + 2 * i, values[i]);
  send(protocol::kStatus, payload, sizeof(payload));
}

void Device::send_version() {
  uint8_t payload[7] = {config::kProtocolVersion, config::kFirmwareMajor, config::kFirmwareMinor,
                        config::kFirmwarePatch, pins::kFingers, 0, 0};
  put_u16(payload + 5, config::kSampleRateHz);
  send(protocol::kVersionFrame, payload, sizeof(payload));
}

void Device::send_error(uint8_t code, uint8_t detail) {
  const uint32_t now = millis();
  if (code < sizeof(last_error_ms_) / sizeof(last_error_ms_[0])) {
    if (error_sent_[code] && now - last_error_ms_[code] < config::kErrorHoldoffMs) return;
    error_sent_[code] = true;
    last_error_ms_[code] = now;
  }
  const uint8_t payload[2] = {code, detail};
  send(protocol::kError, payload, sizeof(payload));
}

void Device::send(uint8_t type, const uint8_t* payload, uint8_t length) {
  uint8_t frame[protocol::kMaxFrame];
  sequence_ = static_cast<uint16_t>(sequence_ + 1);
  const size_t size = protocol::encode(frame, type, sequence_, payload, length);
  Serial.write(frame, size);
}
