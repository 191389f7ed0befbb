# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The robot description: the xacro macros expand, and their kinematics are the model's."""

import math
from pathlib import Path
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from spa_gripper.core.grasp.coordinator import CoordinatorConfig
from spa_gripper.core.model.presets import DESIGN_NAMES, load_design, load_pump
from spa_gripper.core.sim.objects import FINGER_SPACING
from spa_gripper.nodes.common import DEFAULT_NAMESPACE
from spa_gripper.nodes.messages import joint_name
import yaml

REPO = Path(__file__).resolve().parents[1]
URDF = REPO / 'description' / 'urdf'
SRDF = REPO / 'description' / 'srdf'
TIP_TOLERANCE = 0.5e-3
"""m: how far the drawn fingertip may lie from the exact constant-curvature arc."""


def _expand(path: Path, **args: str) -> str:
    import xacro
    doc = xacro.process_file(str(path), mappings={'config_dir': str(REPO / 'config'), **args})
    return doc.toprettyxml(indent='  ')


def _robot(text: str, tmp_path: Path, name: str = 'robot.urdf'):
    import yourdfpy
    path = tmp_path / name
    path.write_text(text)
    return yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=False)


@pytest.mark.parametrize('design', DESIGN_NAMES)
def test_the_fingertips_follow_the_constant_curvature_arc(design, tmp_path):
    robot = _robot(_expand(URDF / 'spa_gripper_standalone.urdf.xacro', design=design), tmp_path)
    preset = load_design(design)
    length = preset.length
    # Only the bending angles are actuated: the segments follow as mimic joints.
    assert robot.actuated_joint_names == [joint_name('left'), joint_name('right')]
    worst = 0.0
    for theta in np.linspace(0.0, preset.max_angle, 25):
        robot.update_cfg({joint_name('left'): theta, joint_name('right'): theta})
        along = length if theta == 0.0 else length * math.sin(theta) / theta
        inward = 0.0 if theta == 0.0 else length * (1.0 - math.cos(theta)) / theta
        for side, sign in (('left', 1.0), ('right', -1.0)):
            tip = robot.get_transform(f'{side}_finger_tip', f'{side}_finger_mount')[:3, 3]
            worst = max(worst, math.hypot(sign * tip[0] - inward, tip[2] - along))
            assert abs(tip[1]) < 1e-12
    assert worst < TIP_TOLERANCE, f'{design}: tip {worst * 1e3:.3f} mm off the arc'


def test_the_fingers_sit_where_the_simulator_puts_them_and_weigh_what_the_preset_says(
        tmp_path):
    text = _expand(URDF / 'spa_gripper_standalone.urdf.xacro', design='design3')
    robot = _robot(text, tmp_path)
    robot.update_cfg({joint_name('left'): 0.0, joint_name('right'): 0.0})
    left = robot.get_transform('left_finger_tip', 'base_link')[:3, 3]
    right = robot.get_transform('right_finger_tip', 'base_link')[:3, 3]
    assert right[0] - left[0] == pytest.approx(FINGER_SPACING)
    tcp = robot.get_transform('tcp', 'base_link')[:3, 3]
    assert tcp == pytest.approx((left + right) / 2.0)     # between the tips at rest
    design = load_design('design3')
    root = ET.fromstring(text)
    mass = sum(float(link.find('inertial/mass').get('value')) for link in root.iter('link')
               if link.get('name').startswith('left_finger_segment'))
    assert mass == pytest.approx(design.weight / 9.80665)


def test_two_grippers_on_one_parent_have_no_name_in_common(tmp_path):
    text = _expand(URDF / 'two_grippers_example.urdf.xacro')
    root = ET.fromstring(text)
    for tag in ('link', 'joint'):
        names = [e.get('name') for e in root.iter(tag)]
        assert len(names) == len(set(names)), tag
    robot = _robot(text, tmp_path)
    assert sorted(robot.actuated_joint_names) == sorted(
        f'{prefix}{joint_name(f)}' for prefix in ('left_', 'right_') for f in ('left', 'right'))
    for prefix in ('left_', 'right_'):
        assert f'{prefix}tcp' in robot.link_map and f'{prefix}base_link' in robot.link_map


def test_the_srdf_and_the_moveit_entries_name_what_exists(tmp_path):
    urdf = ET.fromstring(_expand(URDF / 'spa_gripper_standalone.urdf.xacro'))
    links = {e.get('name') for e in urdf.iter('link')}
    joints = {e.get('name') for e in urdf.iter('joint')}
    srdf = ET.fromstring(_expand(SRDF / 'spa_gripper_standalone.srdf.xacro'))
    group = srdf.find("group[@name='gripper']")
    assert [j.get('name') for j in group.iter('joint')] == [joint_name('left'),
                                                            joint_name('right')]
    states = {s.get('name'): {j.get('name'): float(j.get('value')) for j in s.iter('joint')}
              for s in srdf.iter('group_state')}
    close = CoordinatorConfig(load_design('design1'), load_pump()).close_angle
    assert states['open'] == {joint_name('left'): 0.0, joint_name('right'): 0.0}
    assert all(v == pytest.approx(close, abs=1e-5) for v in states['closed'].values())
    pairs = [(d.get('link1'), d.get('link2')) for d in srdf.iter('disable_collisions')]
    assert pairs and all(a in links and b in links for a, b in pairs)
    assert srdf.find('end_effector').get('parent_link') in links
    # MoveIt's controller entries: the coordinator's actions, under its namespace, on the
    # group's joints (MoveIt picks a controller only if it covers every joint it plans).
    servers = {'GripperCommand': 'gripper_cmd', 'ParallelGripperCommand': 'parallel_gripper_cmd'}
    seen = set()
    for path in sorted((REPO / 'config' / 'moveit').glob('moveit*controllers.yaml')):
        manager = yaml.safe_load(path.read_text())['moveit_simple_controller_manager']
        for name in manager['controller_names']:
            entry = manager[name]
            seen.add(entry['type'])
            assert f'/{name}/{entry["action_ns"]}' == \
                f'/{DEFAULT_NAMESPACE}/{servers[entry["type"]]}', path.name
            assert set(entry['joints']) == {joint_name('left'), joint_name('right')}, path.name
            assert set(entry['joints']) <= joints
            if entry['type'] == 'GripperCommand':
                assert entry['command_joint'] in entry['joints']
    assert seen == set(servers)


def test_the_installed_macro_finds_its_presets():
    from ament_index_python.packages import get_package_share_directory, PackageNotFoundError
    import xacro
    try:
        share = Path(get_package_share_directory('spa_gripper'))
    except PackageNotFoundError:
        pytest.skip('spa_gripper is not installed (run scripts/setup.sh)')
    # As an arm's xacro would include it: $(find spa_gripper) for the presets.
    doc = xacro.process_file(str(share / 'description' / 'urdf' /
                                 'spa_gripper_standalone.urdf.xacro'), mappings={'prefix': 'g1_'})
    names = {e.getAttribute('name') for e in doc.getElementsByTagName('joint')}
    assert {'g1_left_finger_joint', 'g1_right_finger_joint', 'g1_tcp_joint'} <= names
    assert (share / 'config' / 'moveit' / 'moveit_controllers.yaml').is_file()
    assert (share / 'description' / 'srdf' / 'spa_gripper.srdf.xacro').is_file()
