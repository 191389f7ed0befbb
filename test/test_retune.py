# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The controller's side of the coordinator's calibrated damping (ROS-free)."""

import math

import pytest

from spa_gripper.core.control.retune import CalibratedDamping


def test_a_measured_ratio_is_retuned_on_once_and_a_zero_puts_the_own_back():
    damping = CalibratedDamping(own=0.0)
    assert damping.offer(0.0, 0.0) is None          # the coordinator has none: nothing to do
    assert damping.offer(0.52, 0.0) == 0.52
    assert damping.offer(0.52, 0.0) is None          # its repeat while the retune is built
    assert damping.took() == 0.52 and damping.taken == 0.52 and damping.pending is None
    assert damping.offer(0.52, 0.52) is None         # the repeat every second
    assert damping.offer(0.55, 0.52) == 0.55         # a new calibration
    damping.took()
    # The coordinator forgot it (0): back to the controller's own, not to the last measured.
    assert damping.offer(0.0, 0.55) == 0.0
    assert damping.took() == 0.0 and damping.taken == 0.0


def test_the_own_ratio_is_read_while_no_measured_one_is_in_force():
    damping = CalibratedDamping(own=0.6)
    # Set by hand since (no calibration in force): that is the own one to come back to.
    assert damping.offer(0.5, 0.65) == 0.5
    damping.took()
    assert damping.own == 0.65
    # A hand-set value while a measured one is in force is not the own one.
    assert damping.offer(0.0, 0.7) == 0.65


@pytest.mark.parametrize('bad', [math.nan, math.inf, -0.1])
def test_a_value_that_is_no_ratio_is_refused_once(bad):
    damping = CalibratedDamping(own=0.0)
    with pytest.raises(ValueError, match='not a damping ratio'):
        damping.offer(bad, 0.0)
    assert damping.pending is None and damping.taken == 0.0
    if not math.isnan(bad):                      # (nan never equals: refused each time)
        assert damping.offer(bad, 0.0) is None   # its repeats are not refused again


def test_a_failed_retune_is_refused_once_and_the_last_one_stays():
    damping = CalibratedDamping(own=0.0)
    assert damping.offer(0.5, 0.0) == 0.5
    damping.took()
    assert damping.offer(0.05, 0.5) == 0.05         # its design fails (below the minimum)
    assert damping.refuse() == 0.05
    assert damping.taken == 0.5 and damping.pending is None
    assert damping.offer(0.05, 0.5) is None          # its repeats ask for nothing
    assert damping.offer(0.55, 0.5) == 0.55          # a new one is tried
    with pytest.raises(RuntimeError):
        CalibratedDamping(0.0).took()
