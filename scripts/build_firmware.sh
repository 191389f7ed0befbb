#!/usr/bin/env bash
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
#
# Build the Arduino Mega 2560 firmware (firmware/) with avr-gcc and the Debian Arduino AVR core,
# the Arduino IDE's flags, without the IDE: build/firmware/spa_gripper.{elf,hex}; prints the
# flash and RAM use. Rebuilds only when a source changed. Needs gcc-avr, avr-libc,
# binutils-avr and arduino-core-avr (scripts/setup.sh installs them when it may).
#
#   bash scripts/build_firmware.sh [--design designN]   # the safe pressure of that preset
#
# Upload to a real board (not run in CI; the port is the Mega's, e.g. /dev/ttyACM0):
#   avrdude -p atmega2560 -c wiring -P /dev/ttyACM0 -b 115200 -D \
#           -U flash:w:build/firmware/spa_gripper.hex:i
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
DESIGN=design1
if [ "${1:-}" = "--design" ]; then DESIGN=${2:?--design needs a preset name}; fi
CORE=/usr/share/arduino/hardware/arduino/avr
if ! command -v avr-g++ >/dev/null || [ ! -d "$CORE/cores/arduino" ]; then
  echo "build_firmware: avr-g++ or the Arduino AVR core ($CORE) is missing:" \
       "apt-get install gcc-avr avr-libc binutils-avr arduino-core-avr" >&2
  exit 3
fi
SAFE=$(python3 - "$ROOT/config/$DESIGN.yaml" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
print(float(re.search(r'safe_pressure:\s*([0-9.eE+-]+)', text).group(1)))
PY
)
MAX_SPEED=$(python3 - "$ROOT/config/pump.yaml" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
print(int(round(100 * float(re.search(r'max_motor_speed:\s*([0-9.eE+-]+)', text).group(1)))))
PY
)
OUT=$ROOT/build/firmware
mkdir -p "$OUT/core"
STAMP="$OUT/inputs.sha256"
INPUTS=$( (cat firmware/src/* firmware/spa_gripper/*.ino scripts/build_firmware.sh; \
           echo "$SAFE $MAX_SPEED"; avr-g++ --version | head -1) | sha256sum | cut -d' ' -f1)
if [ -f "$OUT/spa_gripper.hex" ] && [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$INPUTS" ]; then
  echo "[firmware] up to date: $OUT/spa_gripper.hex"
  exit 0
fi
MCU="-mmcu=atmega2560 -DF_CPU=16000000L -DARDUINO=10819 -DARDUINO_AVR_MEGA2560 -DARDUINO_ARCH_AVR"
INC="-I$CORE/cores/arduino -I$CORE/variants/mega"
COMMON="-Os -g -flto -ffunction-sections -fdata-sections -MMD $MCU $INC"
CFLAGS="$COMMON -std=gnu11 -fno-fat-lto-objects"
# avr-gcc 5.4's <float.h> lacks DECIMAL_DIG in C++ (the core's WString.cpp needs it).
CXXFLAGS="$COMMON -std=gnu++11 -fpermissive -fno-exceptions -fno-threadsafe-statics \
  -fno-rtti -Wall -Wextra -DDECIMAL_DIG=__DECIMAL_DIG__"
PROJECT_FLAGS="-DSPA_SAFE_PRESSURE_PA=$SAFE -DSPA_MAX_MOTOR_SPEED_CENTI=$MAX_SPEED"
objects=()
for src in "$CORE"/cores/arduino/*.c "$CORE"/cores/arduino/*.cpp "$CORE"/cores/arduino/*.S; do
  [ -f "$src" ] || continue
  obj="$OUT/core/$(basename "$src").o"
  case "$src" in
    *.c) avr-gcc $CFLAGS -c "$src" -o "$obj" ;;
    *.cpp) avr-g++ $CXXFLAGS -w -c "$src" -o "$obj" ;;
    *.S) avr-gcc -x assembler-with-cpp $COMMON -c "$src" -o "$obj" ;;
  esac
  objects+=("$obj")
done
avr-gcc-ar rcs "$OUT/core.a" "${objects[@]}"
own=()
for src in firmware/src/*.cpp; do
  obj="$OUT/$(basename "$src").o"
  avr-g++ $CXXFLAGS -Werror $PROJECT_FLAGS -c "$src" -o "$obj"
  own+=("$obj")
done
avr-g++ $CXXFLAGS -Werror $PROJECT_FLAGS -x c++ -c firmware/spa_gripper/spa_gripper.ino \
  -o "$OUT/spa_gripper.ino.o"
avr-gcc -Os -g -flto -fuse-linker-plugin -Wl,--gc-sections -mmcu=atmega2560 \
  -o "$OUT/spa_gripper.elf" "$OUT/spa_gripper.ino.o" "${own[@]}" "$OUT/core.a" -lm
avr-objcopy -O ihex -R .eeprom "$OUT/spa_gripper.elf" "$OUT/spa_gripper.hex"
echo "$INPUTS" > "$STAMP"
# Flash = .text + .data; RAM = .data + .bss (of 8192 bytes; the stack takes the rest).
avr-size -A "$OUT/spa_gripper.elf" | awk -v safe="$SAFE" -v design="$DESIGN" '
  $1 == ".text" { text = $2 } $1 == ".data" { data = $2 } $1 == ".bss" { bss = $2 }
  END { printf "[firmware] built build/firmware/spa_gripper.hex (%s, safe pressure %g Pa): " \
        "flash %d of 253952 bytes (%.1f %%), RAM %d of 8192 bytes (%.1f %%) static\n",
        design, safe, text + data, 100 * (text + data) / 253952, data + bss,
        100 * (data + bss) / 8192 }'
