# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The nodes' message helpers that carry numbers as text (/diagnostics)."""

from diagnostic_msgs.msg import DiagnosticStatus
from spa_gripper.nodes.messages import status


def test_diagnostic_instants_keep_a_tenth_of_a_millisecond_and_other_floats_six_digits():
    # A monotonic instant hours into the machine's uptime: at 6 significant digits it would
    # keep only 0.1 s, and a detection delay (two instants subtracted) came out 250 / 500 ms.
    values = {'left_contact_time': 23456.789123, 'left_contact_declared_time': -1.0,
              'sync_error_rad': 0.0123456789, 'steps': 12, 'calibrated': True}
    msg = status('coordinator', DiagnosticStatus.OK, 'ok', values)
    text = {kv.key: kv.value for kv in msg.values}
    assert text == {'left_contact_time': '23456.7891', 'left_contact_declared_time': '-1.0000',
                    'sync_error_rad': '0.0123457', 'steps': '12', 'calibrated': 'True'}
