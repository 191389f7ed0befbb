# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""control_msgs as the gripper actions use it: wire-compatible with upstream (type hashes)."""

import json
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
import pytest

# Upstream ros-controls/control_msgs (jazzy; identical on humble and rolling).
UPSTREAM = {
    'control_msgs/msg/GripperCommand':
        'RIHS01_57eb8f326c9889ca8bb34ead82cc94cc09bf6bc5c3b6c09546dca3a00b589890',
    'control_msgs/action/GripperCommand':
        'RIHS01_e17c0e644eccf14bea84a0a93e0977182872c2eb7873ca6694900059b46dbc84',
    'control_msgs/action/ParallelGripperCommand':
        'RIHS01_adfd3c1ebe8abc38ebcc0e454b6423d291d4010dd5697d14eca5b9be4726ae18',
}


@pytest.mark.parametrize('type_name', sorted(UPSTREAM))
def test_type_hash_matches_upstream(type_name):
    package, kind, name = type_name.split('/')
    description = Path(get_package_share_directory(package)) / kind / f'{name}.json'
    hashes = {h['type_name']: h['hash_string']
              for h in json.loads(description.read_text())['type_hashes']}
    print(f'{type_name}: {hashes[type_name]}')
    assert hashes[type_name] == UPSTREAM[type_name]


def test_the_python_types_import_with_the_upstream_fields():
    from control_msgs.action import GripperCommand, ParallelGripperCommand
    from control_msgs.msg import GripperCommand as GripperCommandMsg
    assert set(GripperCommandMsg.get_fields_and_field_types()) == {'position', 'max_effort'}
    fields = {'position', 'effort', 'stalled', 'reached_goal'}
    assert set(GripperCommand.Result.get_fields_and_field_types()) == fields
    assert set(GripperCommand.Feedback.get_fields_and_field_types()) == fields
    assert set(ParallelGripperCommand.Goal.get_fields_and_field_types()) == {'command'}
    assert set(ParallelGripperCommand.Result.get_fields_and_field_types()) == {
        'state', 'stalled', 'reached_goal'}
    assert set(ParallelGripperCommand.Feedback.get_fields_and_field_types()) == {'state'}
