#!/usr/bin/env bash
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
#
# Set up everything spa_gripper needs, idempotently:
#   1. a venv at .venv with the pinned requirements (ROS 2 Jazzy from PyPI wheels);
#   2. a colcon build of this package into install/;
#   3. the Arduino firmware (build/firmware/spa_gripper.{elf,hex}) and the firmware-in-the-loop
#      simulator (build/firmware/firmware_bench_sim), installing gcc-avr, arduino-core-avr and
#      libsimavr-dev with apt-get when they are missing and we are root; otherwise it says why
#      and the firmware tests skip with that reason (build/firmware/UNAVAILABLE).
# A second run skips each step whose inputs did not change.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
say() { printf '[setup] %s\n' "$*"; }
# pip, quietly; this machine's pip config names local indexes that may not exist.
pip_quiet() {
  .venv/bin/python -m pip --quiet --disable-pip-version-check "$@" 2>&1 |
    { grep -v 'is ignored: it is neither a file nor a directory' || true; }
  return "${PIPESTATUS[0]}"
}

pick_python() {
  local candidate
  for candidate in ${PYTHON:-} python3.11 python3.12 python3.13 python3.10 python3; do
    if command -v "$candidate" >/dev/null 2>&1 &&
       "$candidate" -c 'import sys; sys.exit(not ((3, 10) <= sys.version_info[:2] <= (3, 13)))'; then
      echo "$candidate"; return 0
    fi
  done
  return 1
}

if [ ! -x .venv/bin/python ]; then
  PY=$(pick_python) || { echo 'setup: need CPython 3.10-3.13 (the ROS 2 Jazzy wheels exist for those)' >&2; exit 1; }
  say "creating .venv with $("$PY" --version)"
  if ! "$PY" -m venv .venv 2>/dev/null; then
    rm -rf .venv
    # Debian/Ubuntu ship venv separately; install it when we may.
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
      say 'installing python3-venv with apt-get'
      apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv >/dev/null
      "$PY" -m venv .venv
    else
      echo 'setup: "python3 -m venv" failed; install python3-venv (apt-get install python3-venv)' >&2
      exit 1
    fi
  fi
fi
# colcon must never crawl the venv.
touch .venv/COLCON_IGNORE

req_stamp=.venv/.requirements.sha256
if ! sha256sum --status -c "$req_stamp" 2>/dev/null; then
  say 'installing pinned requirements into .venv'
  pip_quiet install --upgrade pip
  pip_quiet install -r requirements.txt
  sha256sum requirements.txt > "$req_stamp"
else
  say 'requirements up to date'
fi

# Rebuild only when a file that goes into the install changed.
# control_msgs (GripperCommand, ParallelGripperCommand) for the coordinator's action servers.
# A full ROS 2 install brings the real package; a PyPI-only venv has none, so the project's
# wire-compatible stand-in in interfaces/control_msgs is built into the venv (merge install:
# no second setup file to source). Rebuilt only when its sources change.
iface_hash=$(find interfaces/control_msgs -type f | LC_ALL=C sort | xargs sha256sum | sha256sum |
             cut -d' ' -f1)
iface_stamp=.venv/share/control_msgs/.spa_gripper_stand_in.sha256
has_control_msgs() { ( set +u; source .venv/bin/activate; AMENT_PREFIX_PATH="$ROOT/.venv" \
  python -c 'import control_msgs.action, control_msgs.msg' ) >/dev/null 2>&1; }
if [ -f "$iface_stamp" ] && [ "$(cat "$iface_stamp")" = "$iface_hash" ] && has_control_msgs; then
  say 'control_msgs stand-in up to date'
elif [ ! -f "$iface_stamp" ] && has_control_msgs; then
  say 'control_msgs found (a ROS 2 install): using it'
else
  missing=()
  for tool in cmake gcc g++ make; do command -v "$tool" >/dev/null 2>&1 || missing+=("$tool"); done
  if [ "${#missing[@]}" -gt 0 ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
      say "installing ${missing[*]} with apt-get (to build the control_msgs interfaces)"
      apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
        cmake gcc g++ make >/dev/null
    else
      echo "setup: building the control_msgs interfaces needs ${missing[*]}:" \
           'apt-get install cmake gcc g++ make (or source a ROS 2 install that has control_msgs)' >&2
      exit 1
    fi
  fi
  say 'building the control_msgs stand-in (interfaces/control_msgs) into .venv'
  # The generator wheels export the include paths of the container they were built in
  # (/opt/python/cp3XX-cp3XX/...): point them at this venv's Python and numpy.
  .venv/bin/python - <<'PY'
import re, sysconfig
from pathlib import Path
import numpy
include, numpy_include = sysconfig.get_paths()['include'], numpy.get_include()
if not Path(include, 'Python.h').exists():
    raise SystemExit(f'setup: no Python.h under {include}: install the Python development '
                     'headers (apt-get install python3-dev)')
for path in Path('.venv/share').glob('*/cmake/*__rosidl_generator_pyExport.cmake'):
    text = path.read_text()
    new = re.sub(r'/opt/python/cp\d+-cp\d+/include/python3\.\d+', include, text)
    new = re.sub(r'/opt/python/cp\d+-cp\d+/lib/python3\.\d+/site-packages/numpy/_core/include',
                 numpy_include, new)
    if new != text:
        path.write_text(new)
PY
  mkdir -p log
  ( set +u; source .venv/bin/activate
    export AMENT_PREFIX_PATH="$ROOT/.venv"; unset COLCON_PREFIX_PATH
    colcon --log-base log build --base-paths interfaces/control_msgs \
      --build-base build/interfaces --install-base .venv --merge-install \
      --event-handlers console_cohesion- summary- \
      --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$ROOT/.venv/bin/python" \
      >log/control_msgs_build.out 2>&1 ) ||
    { cat log/control_msgs_build.out >&2; echo 'setup: the control_msgs build failed' >&2; exit 1; }
  has_control_msgs || { echo 'setup: control_msgs built but does not import' >&2; exit 1; }
  echo "$iface_hash" > "$iface_stamp"
fi

inputs=()
for path in package.xml setup.py setup.cfg resource spa_gripper config launch; do
  if [ -e "$path" ]; then inputs+=("$path"); fi
done
src_hash=$(find "${inputs[@]}" -type f -not -name '*.pyc' -not -path '*/__pycache__/*' |
           LC_ALL=C sort | xargs sha256sum | sha256sum | cut -d' ' -f1)
build_stamp=install/.spa_gripper_source.sha256
if [ -f "$build_stamp" ] && [ "$(cat "$build_stamp")" = "$src_hash" ] &&
   [ -x install/spa_gripper/lib/spa_gripper/model_report ]; then
  say 'install/ up to date'
else
  say 'building with colcon into install/'
  mkdir -p log
  # shellcheck disable=SC1091
  ( set +u; source .venv/bin/activate
    unset AMENT_PREFIX_PATH COLCON_PREFIX_PATH
    colcon --log-base log build --base-paths "$ROOT" --build-base build --install-base install \
      --packages-select spa_gripper --event-handlers console_cohesion- summary- \
      >log/colcon_build.out 2>&1 ) ||
    { cat log/colcon_build.out >&2; echo 'setup: colcon build failed; see log/latest_build' >&2; exit 1; }
  echo "$src_hash" > "$build_stamp"
fi
firmware_unavailable() {
  mkdir -p build/firmware
  echo "$*" > build/firmware/UNAVAILABLE
  say "firmware NOT built: $*"
}
firmware_tools_present() {
  command -v avr-g++ >/dev/null 2>&1 && [ -d /usr/share/arduino/hardware/arduino/avr/cores ] &&
    pkg-config --exists simavr 2>/dev/null && command -v gcc >/dev/null 2>&1
}
if [ "${SPA_GRIPPER_SKIP_FIRMWARE:-0}" = 1 ]; then
  firmware_unavailable 'SPA_GRIPPER_SKIP_FIRMWARE=1'
else
  if ! firmware_tools_present; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
      mkdir -p log
      say 'installing the AVR toolchain, the Arduino core and simavr with apt-get'
      { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
          --no-install-recommends gcc-avr avr-libc binutils-avr arduino-core-avr simavr \
          libsimavr-dev libelf-dev pkg-config gcc make; } >log/apt_firmware.out 2>&1 ||
        say 'apt-get failed (see log/apt_firmware.out)'
    fi
  fi
  if firmware_tools_present; then
    rm -f build/firmware/UNAVAILABLE
    bash scripts/build_firmware.sh
    sim_src=firmware/sim/firmware_bench_sim.c
    sim_bin=build/firmware/firmware_bench_sim
    if [ ! -x "$sim_bin" ] || [ "$sim_src" -nt "$sim_bin" ]; then
      # shellcheck disable=SC2046
      gcc -O2 -Wall -Wextra -Werror -o "$sim_bin" "$sim_src" $(pkg-config --cflags --libs simavr) \
        -lelf || { firmware_unavailable "the simulator did not compile"; exit 1; }
      say "built $sim_bin (libsimavr $(pkg-config --modversion simavr 2>/dev/null || echo '?'))"
    fi
  else
    firmware_unavailable 'needs gcc-avr, avr-libc, binutils-avr, arduino-core-avr, simavr,' \
      'libsimavr-dev, libelf-dev and pkg-config (apt-get install them as root, then rerun setup)'
  fi
fi
say "ready: source $ROOT/env.sh to use it"
