"""
The first check of a parameter file: the machine at a pose, its margins, and the file's mistakes.

:func:`machine_report` evaluates the model at one platform pose (default the file's home pose)
at rest: leg lengths, U- and S-joint angles, conditioning of the inverse Jacobian, the static
forces, and the margin to every limit of the node's output checks. :func:`parameter_file_problems`
lists what makes a file unusable although each value passes its own range: a home pose its own
limits refuse, an ``actuator.zero_length`` outside ``leg_length_limits``, a screw lead or gear
ratio outside any plausible range (units slip: a lead in mm), and names in the node's own
sections of the file that match no parameter (a typo such as ``platfrom:`` that the node only
warns about and runs on the default). ``stewart-dynamics check`` and ``show`` print these.
"""

from __future__ import annotations

from dataclasses import dataclass
import difflib
from pathlib import Path
from typing import List, Optional, Sequence, Tuple

import numpy as np

from stewart_dynamics.errors import ToolError
from stewart_dynamics.feedforward.config import (
    FeedforwardConfig,
    PARAMETERS_BY_NAME,
    unknown_overrides,
)
from stewart_dynamics.feedforward.topics import FEEDFORWARD_NODE as NODE_NAME
from stewart_dynamics.model.kinematics import bryan_quaternions
from stewart_dynamics.model.param_files import section_keys

__all__ = [
    'SCREW_LEAD_RANGE',
    'GEAR_RATIO_RANGE',
    'Margin',
    'MachineReport',
    'machine_report',
    'parameter_file_problems',
]

#: Plausible ball/roller-screw leads [m per screw revolution]: 0.1 mm to 100 mm.
SCREW_LEAD_RANGE = (1e-4, 0.1)
#: Plausible gear ratios [motor revolutions per screw revolution]: a 1:10 step-up to 500:1.
GEAR_RATIO_RANGE = (0.1, 500.0)


@dataclass(frozen=True)
class Margin:
    """
    The margin of one quantity to one limit.

    ``name`` the limit's parameter, ``what`` the quantity (e.g. ``'leg 3 length'``), ``value`` and
    ``limit`` in the parameter's unit, ``margin`` >= 0 inside (distance to the limit, same unit),
    < 0 beyond it.
    """

    name: str
    what: str
    value: float
    limit: float
    margin: float


@dataclass(frozen=True)
class MachineReport:
    """
    The machine at one pose at rest.

    ``position`` (3,) C in R_b [m]; ``angles`` (3,) Bryan angles alpha, beta, gamma of
    R = Rx Ry Rz [rad]; ``lengths`` (6,) l_i [m]; ``base_angles``, ``platform_angles`` (6,) U- and
    S-joint angles [rad]; ``condition`` the conditioning of J^-1 [-]; ``forces`` (6,) the static
    leg forces Gamma_i [N]; ``margins`` the :class:`Margin` of every limit, the smallest of each
    kind first.
    """

    position: np.ndarray
    angles: np.ndarray
    lengths: np.ndarray
    base_angles: np.ndarray
    platform_angles: np.ndarray
    condition: float
    forces: np.ndarray
    margins: Tuple[Margin, ...]

    def violations(self) -> List[Margin]:
        """Return the margins below zero (the limits the pose breaks)."""
        return [m for m in self.margins if m.margin < 0.0]

    def text(self) -> str:
        """Return the report as lines of text."""
        deg = np.degrees
        lines = [
            'pose: C = [' + ', '.join(f'{x:.6g}' for x in self.position) + '] m (R_b), '
            'alpha, beta, gamma = [' + ', '.join(f'{x:.6g}' for x in deg(self.angles))
            + '] deg',
            '  leg  length [m]  U angle [deg]  S angle [deg]  static force [N]',
        ]
        for i in range(6):
            lines.append(
                f'  {i + 1:3d}  {self.lengths[i]:10.6f}  {deg(self.base_angles[i]):13.3f}  '
                f'{deg(self.platform_angles[i]):13.3f}  {self.forces[i]:16.3f}'
            )
        lines.append(f'  conditioning of J^-1: {self.condition:.4g}')
        lines.append('margins (smallest per limit; negative: beyond it):')
        for m in self.margins:
            lines.append(
                f'  {m.name:34s} {m.what:18s} {m.value:10.6g} vs {m.limit:10.6g}: '
                f'margin {m.margin:+.6g}'
            )
        return '\n'.join(lines)


def machine_report(
    config: FeedforwardConfig,
    position: Optional[Sequence[float]] = None,
    angles: Optional[Sequence[float]] = None,
) -> MachineReport:
    """
    Evaluate the model of ``config`` at one pose at rest; see :class:`MachineReport`.

    ``position`` (3,) C in R_b [m] and ``angles`` (3,) Bryan angles [rad] default to the file's
    home pose (``home.position``, ``home.orientation``). Raises ToolError where the model
    refuses the pose (a degenerate leg, a singularity).
    """
    params, limits = config.params, config.limits
    p = np.asarray(params.home_position if position is None else position, dtype=float)
    a = np.asarray(params.home_orientation if angles is None else angles, dtype=float)
    z = np.zeros((1, 3))
    try:
        r = config.model.inverse_dynamics(p[None], bryan_quaternions(*a)[None], z, z, z, z)
    except ValueError as exc:
        raise ToolError(f'the model refuses the pose: {exc}') from None
    lengths, phi_b, phi_p = r.lengths[0], r.base_joint_angles[0], r.platform_joint_angles[0]
    margins = []
    i = int(np.argmin(lengths))
    margins.append(Margin('leg_length_limits[0]', f'leg {i + 1} length', lengths[i],
                          limits.leg_length_min, lengths[i] - limits.leg_length_min))
    i = int(np.argmax(lengths))
    margins.append(Margin('leg_length_limits[1]', f'leg {i + 1} length', lengths[i],
                          limits.leg_length_max, limits.leg_length_max - lengths[i]))
    for name, values, limit, joint in (
        ('joint_limits.base_max_angle', phi_b, limits.base_max_angle, 'U'),
        ('joint_limits.platform_max_angle', phi_p, limits.platform_max_angle, 'S'),
    ):
        i = int(np.argmax(values))
        margins.append(Margin(name, f'leg {i + 1} {joint} [rad]', values[i], limit,
                              limit - values[i]))
    cond = float(r.condition[0])
    margins.append(Margin('max_condition_number', 'conditioning', cond,
                          limits.max_condition_number, limits.max_condition_number - cond))
    return MachineReport(p, a, lengths, phi_b, phi_p, cond, r.forces[0], tuple(margins))


def _own_section_names(path: Path, node_name: str = NODE_NAME) -> List[Tuple[str, str]]:
    """Return ``(section key, name)`` of the sections meant for the node (last token its name)."""
    out = []
    for key, names in section_keys(str(path)).items():
        if [t for t in key.strip('/').split('/') if t][-1:] == [node_name]:
            out += [(key, n) for n in names]
    return out


def parameter_file_problems(path: Path, config: FeedforwardConfig) -> List[str]:
    """
    Return one line per mistake of the parameter file ``path`` (its ``config``); [] if none.

    The mistakes: the home pose beyond any of the file's own limits (or refused by the model),
    ``actuator.zero_length`` outside ``leg_length_limits``, ``actuator.screw_lead`` outside
    :data:`SCREW_LEAD_RANGE` or ``actuator.gear_ratio`` outside :data:`GEAR_RATIO_RANGE`, and a
    name in a section of the node (key ending in ``stewart_feedforward``) that is no parameter
    of the table nor rclpy's. Sections of other nodes, and ``/**``, are not the node's alone and
    are left alone.
    """
    params, limits = config.params, config.limits
    problems = []
    try:
        report = machine_report(config)
    except ToolError as exc:
        problems.append(f'home pose (home.position, home.orientation): {exc}')
    else:
        for m in report.violations():
            problems.append(
                f'home pose is beyond {m.name}: {m.what} {m.value:.6g} vs limit '
                f'{m.limit:.6g} (the file refuses its own home)'
            )
    zero = params.actuator_zero_length
    if not limits.leg_length_min <= zero <= limits.leg_length_max:
        problems.append(
            f'actuator.zero_length {zero:.6g} m is outside leg_length_limits '
            f'[{limits.leg_length_min:.6g}, {limits.leg_length_max:.6g}] m'
        )
    for name, value, (lo, hi), unit in (
        ('actuator.screw_lead', params.actuator_screw_lead, SCREW_LEAD_RANGE,
         'm per screw revolution'),
        ('actuator.gear_ratio', params.actuator_gear_ratio, GEAR_RATIO_RANGE,
         'motor revolutions per screw revolution'),
    ):
        if not lo <= value <= hi:
            problems.append(
                f'{name} {value:.6g} {unit} is outside the plausible range [{lo:g}, {hi:g}] '
                '(a unit slip?)'
            )
    for key, name in _own_section_names(Path(path)):
        if unknown_overrides([name], PARAMETERS_BY_NAME):
            close = difflib.get_close_matches(name, list(PARAMETERS_BY_NAME), n=1, cutoff=0.8)
            hint = f' (did you mean {close[0]}?)' if close else ''
            problems.append(
                f"section '{key}': '{name}' is no parameter of {NODE_NAME}{hint}; the node would "
                'ignore it and run on the default'
            )
    return problems
