# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The syringe pump's isothermal gain (core/model/pump.py)."""

import pytest
from spa_gripper.core.model.pump import PumpGain


def test_pump_gain_grows_with_pressure(designs, pump):
    g = PumpGain(pump, designs['design1'].chamber_volume)
    assert g.gain(0.0) == pytest.approx(pump.gain(designs['design1'].chamber_volume))
    assert g.gain(50e3) > g.gain(0.0)
    assert g.plunger_for_pressure(0.0) == 0.0
