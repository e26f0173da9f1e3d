"""
The parameter table of the plant node ``stewart_sim_node`` and its configuration (no ROS import).

:data:`PLANT_NODE_PARAMETER_SPECS` holds one
:class:`~stewart_dynamics.model.specs.ParameterSpec` per ROS parameter of the plant node (name,
kind, default, range, units and frame in the description): the node declares them with the
feedforward node's descriptors (:func:`stewart_dynamics.node.parameters.declare_parameters`), and
:meth:`PlantNodeConfig.from_values` validates the values as one batch, every error a
:class:`~stewart_dynamics.model.specs.ParameterError` naming the parameter. The drives' default
gains come from :func:`~stewart_dynamics.simulation.drives.resolve_gains` of the MODEL (the
``model_file``, by default the ``plant_file``), as ``stewart-dynamics simulate`` takes them.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Dict, Mapping, Tuple

from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.model.kinematics import bryan_quaternions
from stewart_dynamics.model.parameters import PlatformParameters
from stewart_dynamics.model.specs import coerce_value, ParameterError, ParameterSpec
from stewart_dynamics.paths import default_params
from stewart_dynamics.simulation.drives import resolve_gains, ServoGains
from stewart_dynamics.trajectories.paper import HOME_POSITION, PAPER_ANGLES_DEG

__all__ = [
    'PLANT_NODE_PARAMETER_SPECS',
    'PLANT_PARAMETERS_BY_NAME',
    'PlantNodeConfig',
    'plant_parameter_help',
]

#: The clock modes of the plant node: a wall timer, or one step per ``motors/feedforward`` stamp.
CLOCK_MODES = ('wall', 'feedforward')
#: Where a lock-step plant starts: in the first command's state, or at rest at the start pose.
START_MODES = ('first_command', 'pose')

PLANT_NODE_PARAMETER_SPECS: Tuple[ParameterSpec, ...] = (
    ParameterSpec(
        'plant_file',
        'string',
        str(default_params()),
        'The machine: a parameter file of the feedforward node (its model parameters are the '
        "plant's); default the package's config/stewart_platform.yaml.",
        read_only=True,
    ),
    ParameterSpec(
        'model_file',
        'string',
        '',
        'The model the drives are tuned on (the default kp and kd), a parameter file of the '
        "feedforward node, as 'stewart-dynamics simulate --params'; empty: the plant_file.",
        read_only=True,
    ),
    ParameterSpec(
        'kp',
        'double',
        -1.0,
        'Proportional gain of each drive, at the motor [N m/rad]; negative: the default gains of '
        'the model (20 Hz, critically damped).',
        read_only=True,
    ),
    ParameterSpec(
        'kd',
        'double',
        -1.0,
        'Derivative gain of each drive, at the motor [N m s/rad]; negative: the default gains of '
        'the model.',
        read_only=True,
    ),
    ParameterSpec(
        'feedforward',
        'bool',
        True,
        "Add the command's effort tau_ff to the drives' torque; false: PD alone.",
        read_only=True,
    ),
    ParameterSpec(
        'initial_position',
        'double_array',
        [float(v) for v in HOME_POSITION],
        "Start position of C in R_b, at rest [m]; default the paper trajectory's start.",
        length=3,
        read_only=True,
    ),
    ParameterSpec(
        'initial_orientation',
        'double_array',
        bryan_quaternions(*(math.radians(a) for a in PAPER_ANGLES_DEG)).tolist(),
        'Start orientation of R_p in R_b as a quaternion (x, y, z, w), at rest; default the '
        "paper's Bryan angles (15, 10, 5) deg.",
        length=4,
        read_only=True,
    ),
    ParameterSpec(
        'clock',
        'string',
        'wall',
        "'wall': a steady timer at rate_hz steps the plant by 1 / rate_hz per tick and the "
        "messages carry the node's clock; 'feedforward': each motors/feedforward message steps "
        "the plant from the previous message's stamp to its own, the outputs carry that stamp "
        '(lock-step, the sequence of simulate).',
        read_only=True,
        choices=CLOCK_MODES,
    ),
    ParameterSpec(
        'rate_hz',
        'double',
        1000.0,
        "Rate of the wall clock's timer [Hz].",
        min_value=0.0,
        max_value=1.0e6,
        exclusive_min=True,
        read_only=True,
    ),
    ParameterSpec(
        'publish_clock',
        'bool',
        False,
        "Publish /clock with the plant's time (wall: start + k / rate_hz; lock-step: the "
        'stamps), so that a graph with use_sim_time follows the plant.',
        read_only=True,
    ),
    ParameterSpec(
        'queue_depth',
        'integer',
        1000,
        'KEEP_LAST depth of the subscription and the publishers [messages]: in lock-step a '
        'command lost to a full queue makes the plant cross the gap under the held torque.',
        min_value=1,
        max_value=100000,
        read_only=True,
    ),
    ParameterSpec(
        'start',
        'string',
        'first_command',
        "'first_command': in lock-step the plant starts in the state of the first command "
        '(the pose from the forward kinematics of its leg lengths, the twist from its rates), '
        "as simulate starts at the first setpoint; 'pose': at rest at the start pose (always "
        'so with the wall clock).',
        read_only=True,
        choices=START_MODES,
    ),
)
PLANT_PARAMETERS_BY_NAME: Dict[str, ParameterSpec] = {
    s.name: s for s in PLANT_NODE_PARAMETER_SPECS
}


@dataclass(frozen=True, eq=False)
class PlantNodeConfig:
    """
    The validated configuration of the plant node.

    ``values``: the canonical parameter values (every name of the table); ``params``: the plant's
    parameters (from ``plant_file``); ``gains``: the drives' gains at the motor (``kp``, ``kd``,
    a negative one from the model's default gains).
    """

    values: Mapping[str, Any]
    params: PlatformParameters
    gains: ServoGains

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> 'PlantNodeConfig':
        """
        Validate ``values`` (missing names take their defaults) as one batch; load the files.

        Raises :class:`~stewart_dynamics.model.specs.ParameterError` naming the first bad
        parameter, or :class:`~stewart_dynamics.feedforward.param_file.ParameterFileError` for a
        parameter file that cannot be used.
        """
        unknown = sorted(set(values) - set(PLANT_PARAMETERS_BY_NAME))
        if unknown:
            raise ParameterError(unknown[0], 'is not a parameter of the plant node')
        canonical = {
            s.name: coerce_value(s, values.get(s.name, s.default))
            for s in PLANT_NODE_PARAMETER_SPECS
        }
        params = load_config(canonical['plant_file']).params
        model_file = canonical['model_file']
        model = load_config(model_file).params if model_file else params
        kp, kd = (canonical[k] if canonical[k] >= 0 else None for k in ('kp', 'kd'))
        return cls(canonical, params, resolve_gains(model, kp, kd))

    @property
    def lockstep(self) -> bool:
        """Whether each ``motors/feedforward`` stamp steps the plant (``clock: feedforward``)."""
        return self.values['clock'] == 'feedforward'


def plant_parameter_help() -> str:
    """Return the parameter list of the plant node's ``--help`` (one entry per spec)."""
    lines = []
    for s in PLANT_NODE_PARAMETER_SPECS:
        kind = s.kind + (f'[{s.length}]' if s.length else '')
        lines.append(f'* {s.name} ({kind}, default {s.default!r}): {s.description}')
    return '\n'.join(lines)
