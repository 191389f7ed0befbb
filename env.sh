# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
#
# Source this file (bash) to get the ROS 2 Jazzy environment of this checkout:
#   source env.sh
# It activates .venv, puts the venv prefix on AMENT_PREFIX_PATH (the PyPI wheels'
# message packages live there) and sources the colcon install's local setup.
SPA_GRIPPER_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
export SPA_GRIPPER_ROOT
if [ ! -f "$SPA_GRIPPER_ROOT/.venv/bin/activate" ]; then
  echo "env.sh: no .venv yet; run scripts/setup.sh first" >&2
  return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
source "$SPA_GRIPPER_ROOT/.venv/bin/activate"
case ":${AMENT_PREFIX_PATH:-}:" in
  *":$SPA_GRIPPER_ROOT/.venv:"*) ;;
  *) export AMENT_PREFIX_PATH="$SPA_GRIPPER_ROOT/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
esac
if [ -f "$SPA_GRIPPER_ROOT/install/local_setup.bash" ]; then
  _spa_nounset=$(set +o | grep nounset); set +u
  # shellcheck disable=SC1091
  COLCON_CURRENT_PREFIX="$SPA_GRIPPER_ROOT/install" source "$SPA_GRIPPER_ROOT/install/local_setup.bash"
  eval "$_spa_nounset"; unset _spa_nounset
fi
# Executables live in lib/spa_gripper (where `ros2 run spa_gripper X` looks); put them on
# PATH so that they also run by name without ros2cli.
case ":$PATH:" in
  *":$SPA_GRIPPER_ROOT/install/spa_gripper/lib/spa_gripper:"*) ;;
  *) export PATH="$SPA_GRIPPER_ROOT/install/spa_gripper/lib/spa_gripper:$PATH" ;;
esac
# Keep DDS on this machine unless the caller chose otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
# Fast DDS: announce new participants for 2 s and then every 1 s (its defaults, 0.5 s and
# 3 s, left a process started just after another undiscovered for up to 3 s).
export FASTRTPS_DEFAULT_PROFILES_FILE=${FASTRTPS_DEFAULT_PROFILES_FILE:-$SPA_GRIPPER_ROOT/config/fastdds.xml}
