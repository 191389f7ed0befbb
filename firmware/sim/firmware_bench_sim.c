// Copyright 2026 spa_gripper contributors
// SPDX-License-Identifier: Apache-2.0
//
// The firmware-in-the-loop bench's simulator half: runs the spa_gripper ELF on libsimavr as
// an ATmega2560 at 16 MHz, with UART0 on a pseudo-terminal behind a stable path (the host
// stack's serial port) and the analog inputs and motor outputs exchanged, every millisecond
// of simulated time, with the plant over stdin/stdout (spa_gripper.tools.firmware_bench runs
// the project's core plant on the other end; the two step in lockstep on simulated time).
//
// Usage: firmware_bench_sim ELF LINK WORST_LOOP_ADDR FREE_RAM_ADDR REALTIME
//   every simulated ms it writes one report (little endian):
//     u32 simulated time (us), u8 duty[2] (0-255), u8 forward[2] (0/1),
//     u16 worst loop (us), u16 free RAM (bytes), u32 bytes to the host, u32 bytes from it,
//     u32 output changes, u16 latency (us) of the last change after the last host byte
//   and then reads u16 millivolts[4] (A0, A1, A2, A3) for the next ms, and u16 op, u16 arg:
//   a line fault on the device-to-host side (0 none; 1 garbage: arg random bytes now;
//   2 silent: the line drops everything for arg ms; 3 close: the port vanishes and comes
//   back on a new pty behind the same link after arg ms, a pulled cable).
// The firmware sleeps (idle) whenever it waits; simavr then jumps to the next cycle timer
// instead of stepping each cycle.  Two timers bound those jumps: one at every millisecond
// (the plant exchange) and one at every byte time of the host's line (the next byte arrives
// on time, not at the firmware's next wake-up).
// simavr 1.6 does not drive the PWM output IRQs of these timers (phase-correct mode), so the
// duty is read from OCRnA and the COMnA1 bit, the direction and full-on levels from the ports.
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <simavr/avr_adc.h>
#include <simavr/avr_uart.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_cycle_timers.h>
#include <simavr/sim_elf.h>

enum {
  kTCCR3A = 0x90, kOCR3AL = 0x98, kTCCR4A = 0xA0, kOCR4AL = 0xA8,
  kPORTA = 0x22, kPORTE = 0x2E, kPORTH = 0x102, kUCSR0B = 0xC1,
};

static uint8_t to_host[4096];
static size_t to_host_size;
static uint32_t bytes_to_host, bytes_from_host;
static int uart_xon = 1;
static volatile sig_atomic_t stop_requested;

// The host's bytes, queued for the firmware's UART at 115200 baud.
static uint8_t from_host[8192];
static size_t from_host_head, from_host_size;
static avr_irq_t* uart_in;
static avr_cycle_count_t last_rx_cycle;

// simavr's default sleep callback waits in real time; the bench keeps time itself.
static void sleep_none(avr_t* avr, avr_cycle_count_t how_long) {
  (void)avr;
  (void)how_long;
}

static avr_cycle_count_t on_millisecond(avr_t* avr, avr_cycle_count_t when, void* param) {
  (void)avr;
  return when + (avr_cycle_count_t)(uintptr_t)param;
}

static avr_cycle_count_t on_byte_time(avr_t* avr, avr_cycle_count_t when, void* param) {
  if (from_host_size && uart_xon && (avr->data[kUCSR0B] & (1 << 4))) {   // RXEN0: it listens
    avr_raise_irq(uart_in, from_host[from_host_head]);
    from_host_head = (from_host_head + 1) % sizeof(from_host);
    --from_host_size;
    ++bytes_from_host;
    last_rx_cycle = avr->cycle;
  }
  return when + (avr_cycle_count_t)(uintptr_t)param;
}

static void on_uart_output(struct avr_irq_t* irq, uint32_t value, void* param) {
  (void)irq;
  (void)param;
  if (to_host_size < sizeof(to_host)) to_host[to_host_size++] = (uint8_t)value;
  ++bytes_to_host;
}

static void on_xon(struct avr_irq_t* irq, uint32_t value, void* param) {
  (void)irq; (void)value; (void)param;
  uart_xon = 1;
}

static void on_xoff(struct avr_irq_t* irq, uint32_t value, void* param) {
  (void)irq; (void)value; (void)param;
  uart_xon = 0;
}

static void on_signal(int sig) {
  (void)sig;
  stop_requested = 1;
}

static int open_pty(const char* link) {
  int master = posix_openpt(O_RDWR | O_NOCTTY);
  if (master < 0 || grantpt(master) || unlockpt(master)) return -1;
  struct termios tio;
  if (tcgetattr(master, &tio) == 0) {
    cfmakeraw(&tio);
    tcsetattr(master, TCSANOW, &tio);
  }
  fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
  char tmp[4096];
  snprintf(tmp, sizeof(tmp), "%s.new", link);
  unlink(tmp);
  if (symlink(ptsname(master), tmp) || rename(tmp, link)) return -1;
  return master;
}

static int read_all(int fd, void* buffer, size_t size) {
  uint8_t* p = buffer;
  while (size) {
    ssize_t n = read(fd, p, size);
    if (n <= 0) {
      if (n < 0 && errno == EINTR && !stop_requested) continue;
      return -1;
    }
    p += n;
    size -= (size_t)n;
  }
  return 0;
}

static int write_all(int fd, const void* buffer, size_t size) {
  const uint8_t* p = buffer;
  while (size) {
    ssize_t n = write(fd, p, size);
    if (n <= 0) {
      if (n < 0 && errno == EINTR && !stop_requested) continue;
      return -1;
    }
    p += n;
    size -= (size_t)n;
  }
  return 0;
}

static double wall_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

int main(int argc, char** argv) {
  if (argc != 6) {
    fprintf(stderr, "usage: %s ELF LINK WORST_LOOP_ADDR FREE_RAM_ADDR REALTIME\n", argv[0]);
    return 2;
  }
  const uint32_t worst_addr = (uint32_t)strtoul(argv[3], NULL, 0);
  const uint32_t free_addr = (uint32_t)strtoul(argv[4], NULL, 0);
  const int realtime = atoi(argv[5]);
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  signal(SIGPIPE, SIG_IGN);

  elf_firmware_t firmware;
  memset(&firmware, 0, sizeof(firmware));
  if (elf_read_firmware(argv[1], &firmware)) {
    fprintf(stderr, "firmware_bench_sim: cannot read %s\n", argv[1]);
    return 1;
  }
  avr_t* avr = avr_make_mcu_by_name("atmega2560");
  if (!avr) {
    fprintf(stderr, "firmware_bench_sim: no atmega2560 in this simavr\n");
    return 1;
  }
  avr_init(avr);
  avr->frequency = 16000000;
  avr->vcc = avr->avcc = avr->aref = 5000;
  avr->log = LOG_ERROR;
  avr_load_firmware(avr, &firmware);
  avr->sleep = sleep_none;

  uint32_t flags = 0;
  avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                          on_uart_output, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                          on_xon, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                          on_xoff, NULL);
  avr_irq_t* adc[4];
  for (int i = 0; i < 4; ++i) adc[i] = avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0 + i);

  int master = open_pty(argv[2]);
  if (master < 0) {
    fprintf(stderr, "firmware_bench_sim: cannot put a pty at %s: %s\n", argv[2], strerror(errno));
    return 1;
  }
  fprintf(stderr, "firmware_bench_sim: %s on %s\n", argv[1], argv[2]);

  const avr_cycle_count_t per_ms = avr->frequency / 1000;
  const avr_cycle_count_t per_byte = avr->frequency / 11520;   // 10 bits at 115200 baud
  avr_cycle_timer_register(avr, per_ms, on_millisecond, (void*)(uintptr_t)per_ms);
  avr_cycle_timer_register(avr, per_byte, on_byte_time, (void*)(uintptr_t)per_byte);
  uint32_t changes = 0;
  uint16_t latency_us = 0xFFFF;
  uint8_t outputs[5] = {0};
  uint32_t rng = 12345u, silent_until_ms = 0, reopen_at_ms = 0;
  const double wall_start = wall_now();
  uint32_t sim_ms = 0;
  int code = 0;
  while (!stop_requested) {
    const avr_cycle_count_t end = (avr_cycle_count_t)(sim_ms + 1) * per_ms;
    while (avr->cycle < end) {
      const int state = avr_run(avr);
      // Command-to-output latency: a change of a duty or a direction pin, timed from the
      // last byte the host sent (the end of the PUMP frame that caused it).
      const uint8_t now_out[5] = {avr->data[kOCR3AL], avr->data[kOCR4AL],
                                  (uint8_t)(avr->data[kTCCR3A] & 0x80),
                                  (uint8_t)(avr->data[kTCCR4A] & 0x80),
                                  (uint8_t)(avr->data[kPORTA] & 0x03)};
      if (memcmp(now_out, outputs, sizeof(outputs))) {
        memcpy(outputs, now_out, sizeof(outputs));
        ++changes;
        const avr_cycle_count_t lag = (avr->cycle - last_rx_cycle) / (avr->frequency / 1000000);
        latency_us = lag > 0xFFFE ? 0xFFFE : (uint16_t)lag;
      }
      if (state == cpu_Done || state == cpu_Crashed) {
        fprintf(stderr, "firmware_bench_sim: the firmware stopped (state %d) at %u ms\n", state,
                sim_ms);
        code = 1;
        goto out;
      }
    }
    ++sim_ms;
    // The motor outputs: duty from OCRnA while the timer drives the pin, else the pin level.
    uint8_t report[26];
    const uint8_t pwm_on[2] = {avr->data[kTCCR3A] & 0x80, avr->data[kTCCR4A] & 0x80};
    const uint8_t ocr[2] = {avr->data[kOCR3AL], avr->data[kOCR4AL]};
    const uint8_t level[2] = {(avr->data[kPORTE] >> 3) & 1, (avr->data[kPORTH] >> 3) & 1};
    const uint32_t t_us = sim_ms * 1000U;
    memcpy(report, &t_us, 4);
    for (int i = 0; i < 2; ++i) {
      report[4 + i] = pwm_on[i] ? ocr[i] : (level[i] ? 255 : 0);
      report[6 + i] = (avr->data[kPORTA] >> i) & 1;
    }
    const uint16_t worst = (uint16_t)(avr->data[worst_addr] | avr->data[worst_addr + 1] << 8);
    const uint16_t free_ram = (uint16_t)(avr->data[free_addr] | avr->data[free_addr + 1] << 8);
    memcpy(report + 8, &worst, 2);
    memcpy(report + 10, &free_ram, 2);
    memcpy(report + 12, &bytes_to_host, 4);
    memcpy(report + 16, &bytes_from_host, 4);
    memcpy(report + 20, &changes, 4);
    memcpy(report + 24, &latency_us, 2);
    if (write_all(STDOUT_FILENO, report, sizeof(report))) break;
    uint16_t inputs[6];
    if (read_all(STDIN_FILENO, inputs, sizeof(inputs))) break;
    for (int i = 0; i < 4; ++i) avr_raise_irq(adc[i], inputs[i]);
    if (inputs[4] == 1) {
      for (uint16_t i = 0; i < inputs[5] && to_host_size < sizeof(to_host); ++i) {
        rng = rng * 1103515245u + 12345u;
        to_host[to_host_size++] = (uint8_t)(rng >> 16);
      }
    } else if (inputs[4] == 2) {
      silent_until_ms = sim_ms + inputs[5];
    } else if (inputs[4] == 3 && master >= 0) {
      close(master);
      master = -1;
      unlink(argv[2]);
      reopen_at_ms = sim_ms + inputs[5];
    }
    if (master < 0 && sim_ms >= reopen_at_ms) {
      master = open_pty(argv[2]);
      if (master < 0) {
        fprintf(stderr, "firmware_bench_sim: cannot reopen %s\n", argv[2]);
        code = 1;
        break;
      }
    }
    if (master < 0 || sim_ms < silent_until_ms) to_host_size = 0;   // the line drops it
    // The serial line: what the firmware sent goes out, what the host sent is queued.
    if (master >= 0 && to_host_size) {
      ssize_t n = write(master, to_host, to_host_size);
      if (n > 0) {
        memmove(to_host, to_host + n, to_host_size - (size_t)n);
        to_host_size -= (size_t)n;
      } else if (n < 0 && errno != EAGAIN && errno != EIO) {
        to_host_size = 0;
      } else if (n < 0) {
        to_host_size = 0;   // nobody has the port open: the bytes go nowhere, like a real UART
      }
    }
    uint8_t chunk[512];
    ssize_t got;
    while (master >= 0 && (got = read(master, chunk, sizeof(chunk))) > 0) {
      for (ssize_t i = 0; i < got && from_host_size < sizeof(from_host); ++i) {
        from_host[(from_host_head + from_host_size) % sizeof(from_host)] = chunk[i];
        ++from_host_size;
      }
    }
    if (realtime) {
      const double ahead = wall_start + sim_ms * 1e-3 - wall_now();
      if (ahead > 0) {
        struct timespec ts = {(time_t)ahead, (long)((ahead - (time_t)ahead) * 1e9)};
        nanosleep(&ts, NULL);
      }
    }
  }
out:
  if (master >= 0) close(master);
  unlink(argv[2]);
  return code;
}
