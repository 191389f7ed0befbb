# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Angles paired with the pressure of their own sample, whichever comes first."""

import pytest
from spa_gripper.core.grasp.pairing import PairedSample, SamplePairing


def _pairs(out):
    return [(s.theta, s.pressure, s.stamp) for s in out]


@pytest.fixture
def pairing():
    return SamplePairing(['left', 'right'])


def test_an_angle_after_its_pressure_pairs_at_once(pairing):
    assert pairing.pressure('left', 100.0, 1.0) == []
    assert pairing.angle('left', 0.1, 1.0) == [PairedSample('left', 0.1, 100.0, 1.0)]


def test_an_angle_before_its_pressure_waits_for_it(pairing):
    # Under load the joint subscription is read before the pressure of the same sample:
    # paired with the newest pressure, it would meet the previous sample's.
    pairing.pressure('left', 100.0, 1.00)
    assert pairing.angle('left', 0.2, 1.01) == []
    assert _pairs(pairing.pressure('left', 110.0, 1.01)) == [(0.2, 110.0, 1.01)]
    assert pairing.pressure('left', 120.0, 1.02) == []   # nothing waits any more
    assert (pairing.waited, pairing.unmatched) == (1, 0)


def test_an_angle_whose_pressure_is_lost_goes_with_the_one_before(pairing):
    pairing.pressure('left', 100.0, 1.00)
    assert pairing.angle('left', 0.2, 1.01) == []
    # Its own pressure never comes; the next sample's shows it will not.
    assert _pairs(pairing.pressure('left', 120.0, 1.02)) == [(0.2, 100.0, 1.01)]
    assert _pairs(pairing.angle('left', 0.3, 1.02)) == [(0.3, 120.0, 1.02)]
    assert (pairing.waited, pairing.unmatched) == (1, 1)


def test_a_newer_angle_sends_the_one_still_waiting_first(pairing):
    pairing.pressure('left', 100.0, 1.00)
    assert pairing.angle('left', 0.2, 1.01) == []
    assert _pairs(pairing.angle('left', 0.3, 1.02)) == [(0.2, 100.0, 1.01)]
    assert _pairs(pairing.pressure('left', 120.0, 1.02)) == [(0.3, 120.0, 1.02)]


def test_streams_stamped_apart_pair_with_the_nearest_earlier_pressure(pairing):
    # A source whose two streams carry different stamps: never more than a sample late.
    out = []
    for k in range(5):
        out += pairing.pressure('left', 100.0 + k, 1.0 + 0.01 * k)
        out += pairing.angle('left', 0.1 * k, 1.005 + 0.01 * k)
    out += pairing.pressure('left', 200.0, 1.05)
    assert _pairs(out) == [(0.1 * k, 100.0 + k, 1.005 + 0.01 * k) for k in range(5)]


def test_unstamped_angles_take_the_newest_pressure_and_fingers_are_apart(pairing):
    assert pairing.angle('right', 0.1, None) == []          # no pressure yet
    pairing.pressure('right', 50.0, None)
    pairing.pressure('left', 70.0, 2.0)
    assert _pairs(pairing.angle('right', 0.1, None)) == [(0.1, 50.0, None)]
    assert _pairs(pairing.angle('left', 0.4, 2.0)) == [(0.4, 70.0, 2.0)]
