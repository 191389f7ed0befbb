# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The paper's LQR and the open-loop law (core/control/baselines.py) against the production law."""

import math

from spa_gripper.core.control.baselines import OpenLoopController, PaperLqrController
from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.sim.closed_loop import simulate, step_metrics
from spa_gripper.core.sim.plant import GripperPlant


def _step(design, pump, cls, target=math.pi / 2, duration=6.0):
    plant = GripperPlant(design, pump, ('left',), seed=1)
    trace = simulate(plant, {'left': cls(ControllerConfig(design, pump))}, duration,
                     lambda t: 0.0 if t < 0.5 else target)['left']
    return trace, step_metrics(trace, target, 0.5), None


def test_baselines_run(designs, pump):
    d = designs['design1']
    _, paper, _ = _step(d, pump, PaperLqrController)
    _, open_loop, _ = _step(d, pump, OpenLoopController)
    _, production, _ = _step(d, pump, FingerController)
    # Open loop keeps the gain error; production removes it.
    assert abs(production.final - math.pi / 2) < abs(open_loop.final - math.pi / 2)
    assert math.isfinite(paper.final)
