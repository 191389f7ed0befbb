#!/usr/bin/env bash
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
#
# Set everything up, then run the whole test suite (unit, integration, packaging, linters).
# Extra arguments go to pytest.  Exits non-zero when any test fails or none ran.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$ROOT/scripts/setup.sh"
set +u
# shellcheck disable=SC1091
source "$ROOT/env.sh"
set -u
cd "$ROOT"
# A DDS domain of this run's own, so parallel runs do not hear each other.
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( ($$ % 100) + 101 ))}
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
set +e
python -m pytest -p no:cacheprovider "$@" test
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
  echo 'test.sh: pytest collected no tests; that is a failure' >&2
  exit 1
fi
exit "$rc"
