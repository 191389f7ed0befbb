# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The paper's model (section III): Table II, pump equations, full system."""

import dataclasses
import math

import control
import numpy as np
import pytest

from spa_gripper.core.errors import ModelParameterError, UnitsError
from spa_gripper.core.model.finger import (
    ActuatorDesign, BendingModel, natural_frequency, second_moment_for_frequency)
from spa_gripper.core.model.pump import SyringePump
from spa_gripper.core.model.system import FullSystemModel

TABLE_II = {  # design: (estimated wn rad/s, error %)
    'design1': (1.812, 4.86), 'design2': (1.372, 16.84),
    'design3': (1.422, 7.10), 'design4': (8.709, 19.64),
}


@pytest.mark.parametrize('name', sorted(TABLE_II))
def test_table_ii_estimated_natural_frequency(designs, name):
    wn_paper, _ = TABLE_II[name]
    assert abs(designs[name].estimated_natural_frequency - wn_paper) <= 0.005


@pytest.mark.parametrize('name', sorted(TABLE_II))
def test_table_ii_error(designs, name):
    _, err_paper = TABLE_II[name]
    assert abs(100.0 * designs[name].natural_frequency_error - err_paper) <= 0.05


def test_natural_frequency_formula_by_hand():
    # E = 2 Pa, I = 3 m^4, M = 12 kg, L = 1 m -> sqrt(12 / 12) = 1 rad/s.
    assert natural_frequency(2.0, 3.0, 12.0, 1.0) == pytest.approx(1.0)
    assert natural_frequency(8.0, 1.0, 1.0, 2.0) == pytest.approx(2.0)
    i = second_moment_for_frequency(1.812, 0.34e6, 0.17 / 9.80665, 0.094)
    assert natural_frequency(0.34e6, i, 0.17 / 9.80665, 0.094) == pytest.approx(1.812)


def test_mass_is_weight_over_gravity(designs):
    assert designs['design1'].mass == pytest.approx(0.17 / 9.80665)


def test_pump_equations_against_hand_numbers():
    # l = 8 mm, bore 20 mm -> A = pi * 0.01^2 = 3.14159e-4 m^2.
    pump = SyringePump(screw_lead=0.008, bore_diameter=0.020, stroke=0.1,
                       max_motor_speed=50.0, tube_volume=0.0,
                       atmospheric_pressure=100000.0)
    omega = 2.0 * math.pi  # one revolution per second
    assert pump.bore_area == pytest.approx(3.14159265e-4)
    assert pump.slider_speed(omega) == pytest.approx(0.008)          # eq. 7: 8 mm/s
    assert pump.flow_rate(omega) == pytest.approx(2.51327412e-6)     # eq. 8: A v
    # V0 = 31.4159 mL syringe + 10 mL finger = 4.14159e-5 m^3; C = V0 / 1e5 Pa.
    c_s = pump.capacitance(1.0e-5)
    assert c_s == pytest.approx(4.14159265e-10)
    assert pump.pressure_rate(omega, 1.0e-5) == pytest.approx(2.51327412e-6 / 4.14159265e-10)
    assert pump.gain(1.0e-5) == pytest.approx(0.008 * 3.14159265e-4 / (2 * math.pi * c_s))
    # Isothermal full stroke: p V0 = p' (V0 - 31.4159 mL).
    assert pump.max_pressure_by_stroke(1.0e-5) == pytest.approx(
        1e5 * (4.14159265e-5 / 1.0e-5 - 1.0))
    assert pump.max_slider_speed == pytest.approx(0.008 * 50.0 / (2 * math.pi))


@pytest.mark.parametrize('name', sorted(TABLE_II))
def test_open_loop_poles(designs, pump, name):
    d = designs[name]
    full = FullSystemModel.from_design(d, pump)
    wn, z = d.estimated_natural_frequency, d.damping_ratio
    expected = [0.0, complex(-z * wn, wn * math.sqrt(1 - z * z)),
                complex(-z * wn, -wn * math.sqrt(1 - z * z))]
    got = sorted(full.poles(), key=lambda p: (p.real, p.imag))
    want = sorted(expected, key=lambda p: (p.real, p.imag))
    np.testing.assert_allclose(got, want, atol=1e-9)
    tf_poles = sorted(control.poles(full.transfer_function()), key=lambda p: (p.real, p.imag))
    np.testing.assert_allclose(tf_poles, want, atol=1e-9)


def _same_tf(sys_a, sys_b):
    """Compare two SISO systems by frequency response on a grid."""
    w = np.logspace(-2, 2, 60)
    ra = np.array([complex(sys_a(1j * x)) for x in w])
    rb = np.array([complex(sys_b(1j * x)) for x in w])
    np.testing.assert_allclose(ra, rb, rtol=1e-9)


@pytest.mark.parametrize('name', sorted(TABLE_II))
def test_canonical_and_physical_forms_give_the_same_transfer_function(designs, pump, name):
    full = FullSystemModel.from_design(designs[name], pump)
    phys = full.physical_state_space()
    can = full.canonical_state_space()
    tf = full.transfer_function()
    theta_phys = control.ss(phys.A, phys.B, phys.C[:1], phys.D[:1])
    _same_tf(theta_phys, tf)
    _same_tf(can.to_control(), tf)
    # The similarity transform maps one realisation onto the other.
    t = full.canonical_to_physical()
    np.testing.assert_allclose(t @ can.A @ np.linalg.inv(t), phys.A, atol=1e-9)
    np.testing.assert_allclose(t @ can.B, phys.B, atol=1e-12)


def test_transfer_function_numerator_is_g_times_b(designs, pump):
    full = FullSystemModel.from_design(designs['design1'], pump)
    g = pump.gain(designs['design1'].chamber_volume)
    b = designs['design1'].static_gain * designs['design1'].estimated_natural_frequency ** 2
    assert full.lumped_gain == pytest.approx(g * b)
    # DC gain of theta/P is the static gain.
    assert control.dcgain(full.bending.transfer_function()) == pytest.approx(
        designs['design1'].static_gain)


def _design(**over):
    base = {'name': 't', 'youngs_modulus': 0.34e6, 'weight': 0.17, 'length': 0.094,
            'second_moment_of_area': 7.4e-10, 'static_gain': 3e-5, 'safe_pressure': 90e3}
    base.update(over)
    return ActuatorDesign(**base)


@pytest.mark.parametrize('field,value,error', [
    ('youngs_modulus', 0.0, ModelParameterError),
    ('youngs_modulus', -1.0, ModelParameterError),
    ('youngs_modulus', 0.34, UnitsError),          # MPa given as Pa
    ('weight', 0.0, ModelParameterError),
    ('weight', -0.17, ModelParameterError),
    ('length', 0.0, ModelParameterError),
    ('length', 94.0, UnitsError),                  # mm given as m
    ('length', float('nan'), ModelParameterError),
    ('damping_ratio', 0.0, ModelParameterError),
    ('damping_ratio', 5.0, ModelParameterError),
    ('damping_ratio', float('inf'), ModelParameterError),
    ('safe_pressure', 80.0, UnitsError),           # psi given as Pa
    ('static_gain', 'fast', ModelParameterError),
    ('max_angle', 90.0, UnitsError),               # degrees given as rad
])
def test_invalid_design_parameters_raise(field, value, error):
    with pytest.raises(error, match=field):
        _design(**{field: value})


def test_max_angle_beyond_safe_pressure_is_refused():
    with pytest.raises(ModelParameterError, match='safe pressure'):
        _design(static_gain=1e-5, safe_pressure=50e3, max_angle=1.0)


@pytest.mark.parametrize('field,value', [
    ('screw_lead', 8.0), ('bore_diameter', 26.7), ('stroke', -0.1),
    ('max_motor_speed', 0.0), ('atmospheric_pressure', 14.7), ('tube_volume', float('nan')),
])
def test_invalid_pump_parameters_raise(field, value):
    with pytest.raises(ModelParameterError, match=field):
        SyringePump(**{field: value})


def test_bending_model_validates():
    with pytest.raises(ModelParameterError):
        BendingModel(omega_n=-1.0, damping_ratio=0.6, static_gain=3e-5)
    with pytest.raises(ModelParameterError):
        BendingModel(omega_n=1.8, damping_ratio=0.6, static_gain=0.0)


def test_models_are_frozen(designs, pump):
    with pytest.raises(dataclasses.FrozenInstanceError):
        designs['design1'].length = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        pump.stroke = 1.0


def test_advance_response_follows_the_analytic_step_response():
    # y'' + 2 zeta wn y' + wn^2 y = wn^2 u, a unit step from rest.
    model = BendingModel(omega_n=2.0, damping_ratio=0.6, static_gain=3e-5)
    wd = 2.0 * math.sqrt(1.0 - 0.6 ** 2)
    y, rate, t = 0.0, 0.0, 0.0
    for _ in range(150):   # 10 ms samples split into 1 ms steps
        y, rate = model.advance_response(y, rate, 1.0, 0.01, 0.001)
        t += 0.01
        envelope = math.exp(-1.2 * t)
        exact = 1.0 - envelope * (math.cos(wd * t) + 0.6 / 0.8 * math.sin(wd * t))
        assert abs(y - exact) < 2e-3
    # One call over the whole interval splits it the same way.
    assert model.advance_response(0.0, 0.0, 1.0, 1.5, 0.001)[0] == pytest.approx(y, abs=1e-9)
