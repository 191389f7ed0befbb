# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Identify, design, verify on installed executables: record -> identify -> robust_check."""

import subprocess

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from spa_gripper.core.identification.bags import load_bag
from spa_gripper.core.identification.damping import fit_second_order
from spa_gripper.core.identification.records import load_csv

from .harness import executable, next_domain_id, Probe, Stack


def _run(stack: Stack, name: str, *args: str, timeout: float = 120.0):
    return subprocess.run([executable(name), *args], env=stack.env, cwd=stack.log_dir,
                          capture_output=True, text=True, timeout=timeout)


def test_record_identify_and_check_a_simulated_finger(tmp_path):
    stack = Stack(next_domain_id(), tmp_path)
    try:
        stack.start('sim_plant', 'sim_plant', '-p', 'seed:=6')
        out = tmp_path / 'runs'
        rec = _run(stack, 'record', '--ros-args', '-p', 'step_duration:=4.0', '-p',
                   'repeats:=2', '-p', 'rest_time:=0.5', '-p', f'output_dir:={out}')
        assert rec.returncode == 0, rec.stderr + rec.stdout
        csvs = sorted(out.glob('P*.csv'))
        bags = sorted(p for p in out.glob('P*_bag') if p.is_dir())
        assert [p.name for p in csvs] == ['P1.csv', 'P2.csv']
        assert [p.name for p in bags] == ['P1_bag', 'P2_bag']
        # The bag and the CSV of one run are the same samples: the same fit.
        a = fit_second_order(load_csv(csvs[0]))
        b = fit_second_order(load_bag(bags[0], 'left'))
        assert a.damping_ratio == pytest.approx(b.damping_ratio, abs=1e-6)
        assert a.natural_frequency == pytest.approx(b.natural_frequency, rel=1e-6)
        # Live data of the Design 1 family: zeta 0.6 +- 0.1 and wn near 1.9 rad/s.
        assert 0.45 <= a.damping_ratio <= 0.75
        assert 1.75 <= a.natural_frequency <= 2.05
        assert a.fit_percent > 95.0

        ident = _run(stack, 'identify', *map(str, csvs), '--out', str(tmp_path / 'id.yaml'),
                     '--figures', str(tmp_path / 'fig'))
        assert ident.returncode == 0, ident.stderr
        assert 'zeta = ' in ident.stdout and 'W_T(s) = ' in ident.stdout
        # Recorded runs of the left finger: the parameters are its controller's alone.
        assert '\n/**/controller_left:\n' in (tmp_path / 'id.yaml').read_text()
        # Two runs of one simulated finger: the report says W_T would fit noise and the
        # file keeps the preset's (the robust check below is then the family's).
        assert 'WARNING: the runs show almost no spread' in ident.stdout
        assert "W_T not written: the preset's W_T stays" in ident.stdout
        assert 'weight_numerator' not in (tmp_path / 'id.yaml').read_text()
        for png in ('step_fits.png', 'n4sid_fits.png', 'weight.png'):
            assert (tmp_path / 'fig' / png).stat().st_size > 10_000
        from_bags = _run(stack, 'identify', *map(str, bags), '--out',
                         str(tmp_path / 'id_bag.yaml'))
        assert from_bags.returncode == 0, from_bags.stderr
        table = [line.split()[1:] for line in ident.stdout.splitlines()
                 if line.startswith('P1 ')]
        table_bag = [line.split()[1:] for line in from_bags.stdout.splitlines()
                     if line.startswith('P1_bag')]
        assert table == table_bag   # identical numbers, whichever format
        fitted = _run(stack, 'identify', *map(str, csvs), '--write-weight', '--out',
                      str(tmp_path / 'id_fitted.yaml'))
        assert fitted.returncode == 0, fitted.stderr
        assert 'weight_numerator' in (tmp_path / 'id_fitted.yaml').read_text()

        check = _run(stack, 'robust_check', '--params-file', str(tmp_path / 'id.yaml'),
                     '--figure', str(tmp_path / 'fig' / 'robust.png'))
        assert check.returncode == 0, check.stdout + check.stderr
        assert 'PASS' in check.stdout
        # An aggressive loop fails against a family's W_T: the preset's, from seven simulated
        # fingers of the family. (Not against the W_T just identified: two runs of one finger
        # fit it to run-to-run noise, and its high-frequency gain varied 0.0028-0.0076 between
        # live runs, so the same aggressive loop scored 0.27 once and 3.5-4.4 otherwise.)
        aggressive = _run(stack, 'robust_check', '--design', 'design1', '--set',
                          'weights.angle=0.0035', '--set', 'weights.pressure_rate=1e6')
        assert aggressive.returncode == 1
        assert 'FAIL' in aggressive.stdout
    finally:
        stack.stop()


def test_record_refuses_while_a_controller_drives_the_pump(tmp_path):
    stack = Stack(next_domain_id(), tmp_path)
    try:
        stack.start('sim_plant', 'sim_plant')
        stack.start('controller', 'controller', '-p', 'finger:=left')
        rec = _run(stack, 'record', '--ros-args', '-p', f'output_dir:={tmp_path / "runs"}',
                   timeout=60.0)
        assert rec.returncode == 1
        assert 'other publisher' in rec.stdout + rec.stderr
        assert not (tmp_path / 'runs').exists()
    finally:
        stack.stop()


def test_controller_refuses_a_loop_that_fails_the_robust_check(tmp_path):
    stack = Stack(next_domain_id(), tmp_path)
    try:
        refused = _run(stack, 'controller', '--ros-args', '-p', 'weights.angle:=0.0035',
                       '-p', 'weights.pressure_rate:=1000000.0', timeout=60.0)
        assert refused.returncode == 1
        assert '[FATAL]' in refused.stderr and 'robust check FAIL' in refused.stderr
        # Told to warn, the same loop starts, says so, and reports the check.
        stack.start('warned', 'controller', '-p', 'weights.angle:=0.0035', '-p',
                    'weights.pressure_rate:=1000000.0', '-p', 'robustness.on_failure:=warn')
        probe = Probe(stack.domain_id)
        try:
            diags = probe.record(DiagnosticArray, '/diagnostics', 10)
            probe.wait_for(lambda: any('robust' in ''.join(kv.key for kv in s.values)
                                       for _, m in list(diags) for s in m.status), 30.0,
                           'controller diagnostics')
        finally:
            probe.close()
        log = stack.log('warned')
        assert 'running anyway' in log
        values = {kv.key: kv.value for _, m in list(diags) for s in m.status for kv in s.values}
        assert values['robust_check'].startswith('FAIL')
        # No measurements yet: the lag is the prior and the lead is the prior's.
        assert float(values['motor_lag_estimate_s']) == pytest.approx(0.01)
        assert float(values['feedforward_lead_s']) == pytest.approx(0.02)
    finally:
        stack.stop()
