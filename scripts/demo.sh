#!/usr/bin/env bash
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
#
# Set everything up, then run the main job on the default config.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$ROOT/scripts/setup.sh"
set +u
# shellcheck disable=SC1091
source "$ROOT/env.sh"
set -u
# A DDS domain of this run's own, kept on this machine.
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( ($$ % 100) + 1 ))}
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
mkdir -p "$ROOT/demo_out"
model_report --design design1
echo
sim_demo --design design1 --png "$ROOT/demo_out/sim_demo.png" "$@"
