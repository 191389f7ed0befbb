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
model_report --all
