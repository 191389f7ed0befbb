# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``robust_check``: the robust-stability test ||W_T T||_inf < 1 for a controller config.

The controller is built exactly as the ``controller`` node builds it (design
preset, ``design.*`` overrides, ``weights.*``, ``control_rate``, from the same
params files), and T is the implemented discrete loop: LQI, Kalman filter and
integrator.  W_T comes from ``robustness.weight_*`` in the params files (what
``identify`` writes) or the design preset.  Prints PASS or FAIL with the peak and
the margin; exit status 0 on PASS, 1 on FAIL, 2 on a usage or configuration error.
"""

from __future__ import annotations

import argparse
import difflib
import math
from pathlib import Path
import sys
from typing import Any, Dict, List, Optional

from spa_gripper.core.control.finger_controller import (
    controller_config_from_values, ControllerConfig, FingerController)
from spa_gripper.core.control.robustness import robust_check, RobustCheck, weight_from_parameters
from spa_gripper.core.errors import SpaGripperError
from spa_gripper.core.model.presets import (
    design_from_parameters, DESIGN_NAMES, load_design, load_pump, load_robustness,
    read_parameters)


def _flatten(values: Dict[str, Any], prefix: str = '') -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    for key, value in values.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            out.update(_flatten(value, name + '.'))
        else:
            out[name] = value
    return out


def _parse_value(text: str) -> Any:
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


BUILTIN_PARAMETERS = ('use_sim_time',)
"""Parameters every ROS 2 node has: a params file may name them."""


def check_names(names: List[str], known: List[str], where: str) -> None:
    """
    Raise unless every name in ``names`` is one of ``known``, naming the nearest known name.

    A safety check must refuse what it does not understand: a misspelt name would otherwise
    be ignored and the check run on the defaults.
    """
    for name in names:
        if name in known:
            continue
        near = difflib.get_close_matches(name, known, n=1, cutoff=0.5)
        hint = f'; did you mean {near[0]!r}?' if near else ''
        raise SpaGripperError(f'{where}: unknown parameter {name!r}{hint}')


def _known_names() -> Dict[str, List[str]]:
    """Return the controller's parameter names and those of every node (params files)."""
    from spa_gripper.tools.parameter_tables import node_specs
    specs = node_specs()
    every = sorted({n for spec in specs.values() for n in spec.names} |
                   set(BUILTIN_PARAMETERS))
    return {'controller': list(specs['controller'].names), 'any': every}


def build(design_name: str, params_files: List[Path], overrides: List[str]):
    """
    Build the controller config and W_T from a preset, params files and ``name=value`` overrides.

    Every name must be known: a ``--set`` name to the controller, a params file's to some
    node of the package; otherwise :class:`SpaGripperError` names the nearest known name.

    Returns
    -------
    tuple
        (ControllerConfig, RobustnessWeight or None)

    """
    flat: Dict[str, Any] = {}
    preset = load_design(design_name)
    robustness = {f'robustness.{k}': v for k, v in load_robustness(design_name).items()}
    flat.update(robustness)
    known = _known_names()
    for path in params_files:
        values = _flatten(read_parameters(path))
        check_names(sorted(values), known['any'], f'--params-file {path}')
        flat.update(values)
    for item in overrides:
        if '=' not in item:
            raise SpaGripperError(f'--set expects name=value, got {item!r}')
        key, value = item.split('=', 1)
        check_names([key.strip()], known['controller'], f'--set {item}')
        flat[key.strip()] = _parse_value(value.strip())
    design_values = {f.split('.', 1)[1]: v for f, v in flat.items() if f.startswith('design.')}
    if design_values:
        base = {k: getattr(preset, k) for k in preset.__dataclass_fields__}
        base.update(design_values)
        design = design_from_parameters(base, 'design parameters')
    else:
        design = preset
    config = controller_config_from_values(design, load_pump(), flat)
    weight = weight_from_parameters(flat.get('robustness.weight_numerator'),
                                    flat.get('robustness.weight_denominator'))
    return config, weight


def write_figure(path: Path, result: RobustCheck, weight, config: ControllerConfig) -> Path:
    """Plot |T|, 1/|W_T| and |W_T T| (PNG)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    w = result.omega
    ax.loglog(w, result.complementary, label='|T| (implemented discrete loop)')
    ax.loglog(w, 1.0 / weight.magnitude(w), '--', label='1 / |W_T|')
    ax.loglog(w, result.weighted, 'k', lw=2.0, label='|W_T T|')
    ax.axhline(1.0, color='red', lw=1.0, ls=':')
    ax.plot([result.peak_frequency], [result.peak], 'ro')
    ax.set(xlabel='frequency [rad/s]', ylabel='magnitude',
           title=f'{config.design.name}: {result.summary()}', ylim=(1e-3, 1e2))
    ax.title.set_fontsize(8)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which='both')
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: Optional[List[str]] = None) -> int:
    """Run ``robust_check``."""
    parser = argparse.ArgumentParser(prog='robust_check',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('--design', default='design1', choices=DESIGN_NAMES,
                        help='finger design preset whose model is checked (default design1)')
    parser.add_argument('--params-file', type=Path, action='append', default=[],
                        help="ros__parameters YAML of the controller's parameters, e.g. "
                        "identify's output (repeatable; later files win; an unknown name "
                        'is an error)')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        help='override one parameter, e.g. weights.pressure_rate=1e6')
    parser.add_argument('--figure', type=Path, help='write |T|, 1/|W_T| and |W_T T| here')
    args = parser.parse_args(argv)
    try:
        config, weight = build(args.design, args.params_file, args.set)
        if weight is None:
            print('robust_check: no W_T (robustness.weight_numerator/denominator) in the preset '
                  'or the params files', file=sys.stderr)
            return 2
        controller = FingerController(config)
        result = robust_check(controller.gains, weight)
    except (SpaGripperError, ValueError) as err:
        print(f'robust_check: {err}', file=sys.stderr)
        return 2
    w = config.weights
    print(f'{config.design.name} at {config.control_rate:g} Hz, weights angle '
          f'{math.degrees(w.angle):.3g} deg, angular_rate {w.angular_rate:g} rad/s, pressure '
          f'{w.pressure:g} Pa, integral {math.degrees(w.integral):.3g} deg s, pressure_rate '
          f'{w.pressure_rate:g} Pa/s; model wn {config.model.omega_n:.4f} rad/s')
    print(f'W_T: |W_T(0)| = {weight.dc_gain:.3f}, |W_T(j inf)| = '
          f'{weight.high_frequency_gain:.3f}; nominal closed-loop spectral radius '
          f'{result.closed_loop_radius:.4f}')
    print(result.summary())
    if args.figure:
        print(f'wrote {write_figure(args.figure, result, weight, config)}')
    return 0 if result.passed else 1


if __name__ == '__main__':
    raise SystemExit(main())
