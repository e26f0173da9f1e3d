"""
Model parameters of the Gough-Stewart platform: one table, one loader, one validator.

The table :data:`PARAMETER_SPECS` is the single source of truth for the parameter names, types,
defaults, units, frames and ranges. The ROS node declares its parameters from it, the YAML loader
reads the same names, and :func:`validate_parameters` checks a whole flat dict at once and names
the parameter and the rule in every error.

Frames (stated once, used everywhere):

* ``R_b``: the fixed base frame (ROS frame id ``base_frame``). Gravity, base anchors ``A_i``,
  platform position, velocities and accelerations are expressed in ``R_b``.
* ``R_p``: the platform frame, origin ``C``. Platform anchors ``b_i``, the platform CoM offset
  ``g_p`` and the platform principal inertia are expressed in ``R_p``.
* ``R_bi``: the leg frame of leg i, x axis along the leg (paper eq. 2). Leg CoM distances are
  measured along that axis and leg principal inertias are given in its axes.

Units are SI: m, kg, kg m^2, m/s^2, rad; the drive parameters (``actuator.*``, identical drives
on all legs, see ``docs/drive.md``) add N s/m, N m/A and m per screw revolution.

Default values are the paper's Table 1 (Fried, Djouani, Borojeni, Iqbal) and the default geometry
of ``config/stewart_platform.yaml``: base anchors on a 0.5 m circle at [-15, 15, 105, 135, 225,
255] deg, platform anchors on a 0.3 m circle at [-45, 45, 75, 165, 195, 285] deg, both at z = 0.
The passive-joint neutral axes default to the base z axis (U joints, in R_b) and the platform z
axis (S joints, in R_p). The drive defaults are examples of a small ball-screw actuator (5 mm
lead, direct drive); the rigid-body results do not depend on them. Replace them with the data of
the actual drive.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from stewart_dynamics.model.param_files import node_parameters
from stewart_dynamics.model.parameter_table import PARAMETER_SPECS
from stewart_dynamics.model.specs import (
    checked_number,
    coerce_value,
    format_range,
    ParameterError,
    ParameterSpec,
)

__all__ = [
    'ParameterError',
    'ParameterSpec',
    'format_range',
    'checked_number',
    'coerce_value',
    'PARAMETER_SPECS',
    'PlatformParameters',
    'default_parameter_values',
    'validate_parameters',
]

#: Two anchors closer than this [m] are considered the same point.
ANCHOR_DISTINCT_TOL = 1e-6
#: Smallest singular value of the home-pose inverse Jacobian, relative to the largest, below which
#: the geometry is declared degenerate (anchors collinear, coplanar legs through one line, ...).
GEOMETRY_RANK_TOL = 1e-6
#: A joint axis whose norm differs from 1 by at most this is kept as it is (it is already a unit
#: vector to round-off), so that normalising is idempotent and a validated parameter set
#: round-trips exactly through :meth:`PlatformParameters.to_flat_dict`.
AXIS_UNIT_TOL = 4.0 * np.finfo(float).eps


_SPECS_BY_NAME = {s.name: s for s in PARAMETER_SPECS}
# The actuator parameters that are not scalars of PlatformParameters.
_ACTUATOR_ARRAYS = ('actuator.joint_names', 'actuator.motor_signs', 'actuator.zero_offsets')


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def default_parameter_values() -> dict[str, Any]:
    """Flat dict ``{name: default}`` of every model parameter (fresh copies of the lists)."""
    return {
        s.name: (list(s.default) if isinstance(s.default, list) else s.default)
        for s in PARAMETER_SPECS
    }


def validate_parameters(values: Mapping[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """
    Validate a complete flat parameter dict as one batch.

    ``values`` maps parameter names (``"piston.mass"``, ...) to values; missing names take their
    defaults, unknown names are an error (a typo would otherwise be ignored silently). Returns
    ``(canonical, warnings)``: the canonical dict (floats, lists) and human-readable warnings.
    Raises :class:`ParameterError` naming the first parameter that breaks a rule. Rules: array
    lengths, finite numbers, masses > 0, principal moments > 0, CoM distances >= 0, distinct
    anchors, non-zero joint axes (returned normalised), the drive ranges of the table, motor signs
    of exactly +1 or -1, a non-degenerate geometry (the inverse Jacobian at the nominal pose has
    full rank), a ``base_frame`` that is a tf2 frame id (non-empty, no blanks around it, no
    leading ``/``).
    The triangle inequality of principal moments is only a warning: the paper's Table 1 piston
    breaks it (13 > 6.25 + 6.25, times 1e-4) and the paper's parameters must load.
    """
    unknown = sorted(set(values) - set(_SPECS_BY_NAME))
    if unknown:
        raise ParameterError(unknown[0], f'unknown parameter (known: {", ".join(_SPECS_BY_NAME)})')
    merged = default_parameter_values()
    merged.update(values)
    canonical = {s.name: coerce_value(s, merged[s.name]) for s in PARAMETER_SPECS}
    for name in ('base_frame', 'platform_frame'):
        frame = canonical[name]
        if not frame.strip() or frame.startswith('/') or frame != frame.strip():
            raise ParameterError(
                name,
                f'must be a frame id: non-empty, no leading or trailing blanks, no leading /, '
                f'got {frame!r}',
            )
    if canonical['platform_frame'] == canonical['base_frame']:
        raise ParameterError('platform_frame', 'must differ from base_frame')

    warnings: list[str] = []
    for name in ('cylinder.inertia', 'piston.inertia', 'platform.inertia'):
        a, b, c = canonical[name]
        for x, y, z, axis in ((a, b, c, 'x'), (b, c, a, 'y'), (c, a, b, 'z')):
            if x > y + z:
                warnings.append(
                    f"parameter '{name}': principal moment {axis}={x:g} exceeds the sum of the "
                    f"other two ({y:g} + {z:g}); no rigid body has such an inertia (Table 1's "
                    'piston does)'
                )

    for name in ('geometry.base_anchors', 'geometry.platform_anchors'):
        pts = np.asarray(canonical[name]).reshape(6, 3)
        dist = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1) + np.eye(6)
        if dist.min() < ANCHOR_DISTINCT_TOL:
            i, j = np.unravel_index(np.argmin(dist), dist.shape)
            raise ParameterError(
                name,
                f'anchors {i + 1} and {j + 1} coincide (closer than '
                f'{ANCHOR_DISTINCT_TOL:g} m); anchors must be distinct',
            )

    for name in ('geometry.base_joint_axes', 'geometry.platform_joint_axes'):
        canonical[name] = _unit_axes(name, canonical[name])

    signs = canonical['actuator.motor_signs']
    if any(x not in (-1.0, 1.0) for x in signs):
        raise ParameterError(
            'actuator.motor_signs', f'every element must be +1 or -1, got {signs}'
        )

    static = canonical['actuator.static_friction']
    if static != 0.0 and static < canonical['actuator.coulomb_friction']:
        raise ParameterError(
            'actuator.static_friction',
            f'must be 0 (Stribeck term off) or >= actuator.coulomb_friction '
            f'({canonical["actuator.coulomb_friction"]:g} N), got {static:g} N',
        )

    _check_geometry(canonical)
    return canonical, warnings


def _unit_axes(name: str, flat: Sequence[float]) -> list[float]:
    """
    Normalise six joint axes, flattened (18,) -> (18,) unit vectors; refuse a zero vector.

    The axes are scaled by their largest component before the norm is taken, so that any finite
    non-zero vector (even 1e-300 or 1e300 long) is normalised without underflow or overflow. A row
    already of unit norm to :data:`AXIS_UNIT_TOL` is kept bit for bit (idempotent loader).
    """
    axes = np.asarray(flat, dtype=float).reshape(6, 3)
    out = axes.copy()
    for i in range(6):
        big = float(np.abs(axes[i]).max())
        if big == 0.0:
            raise ParameterError(
                name,
                f'axis {i + 1} (elements {3 * i}..{3 * i + 2}) is the zero vector; a joint '
                'axis must be a non-zero vector (it is normalised by the loader)',
            )
        if big <= 1.0 and abs(float(np.linalg.norm(axes[i])) - 1.0) <= AXIS_UNIT_TOL:
            continue  # already a unit vector: kept bit for bit
        scaled = axes[i] / big
        out[i] = scaled / np.linalg.norm(scaled)
    return out.reshape(-1).tolist()


def _check_geometry(canonical: Mapping[str, Any]) -> None:
    """
    Refuse a geometry whose inverse Jacobian (eq. 9) is rank deficient at its nominal pose.

    The nominal pose is the platform origin above the centroid of the base anchors, 1.5 times the
    larger mean anchor radius (at least 1 mm) above the base, no rotation. Each row of the inverse
    Jacobian is [(b_i x n_i)^T, n_i^T]; a rank-deficient matrix means the platform has an
    uncontrolled motion at every pose near the nominal one (e.g. all anchors collinear).
    """
    A = np.asarray(canonical['geometry.base_anchors']).reshape(6, 3)
    b = np.asarray(canonical['geometry.platform_anchors']).reshape(6, 3)
    span = max(
        np.linalg.norm(A - A.mean(0), axis=1).mean(), np.linalg.norm(b, axis=1).mean(), 1e-3
    )
    p = A.mean(0) - b.mean(0) + np.array([0.0, 0.0, 1.5 * span])
    d = p + b - A
    n = d / np.linalg.norm(d, axis=1, keepdims=True)
    J_inv = np.hstack([np.cross(b, n), n])
    s = np.linalg.svd(J_inv, compute_uv=False)
    if s[-1] <= GEOMETRY_RANK_TOL * s[0]:
        raise ParameterError(
            'geometry.platform_anchors',
            'degenerate geometry: the inverse Jacobian of the nominal pose is singular '
            f'(singular values {np.array2string(s, precision=3)}); check that the anchors '
            'are not collinear and that the legs do not all meet one line',
        )


@dataclass(frozen=True, eq=False)
class PlatformParameters:
    """
    Validated geometry and inertial parameters, as NumPy arrays (read-only).

    Build with :meth:`default`, :meth:`from_yaml`, :meth:`from_flat_dict` or :meth:`replace`; every
    path runs :func:`validate_parameters`. Shapes and frames: ``base_anchors`` (6, 3) A_i in R_b
    [m]; ``platform_anchors`` (6, 3) b_i in R_p [m]; ``gravity`` (3,) g in R_b [m/s^2];
    ``cylinder_inertia``, ``piston_inertia`` (3,) principal moments in leg axes [kg m^2];
    ``platform_com`` (3,) g_p in R_p [m]; ``platform_inertia`` (3,) principal moments about G in
    R_p axes [kg m^2]; ``base_joint_axes`` (6, 3) unit a_i in R_b, ``platform_joint_axes`` (6, 3)
    unit c_i in R_p; ``actuator_*`` the drive parameters (``actuator.*`` of the table, same units;
    ``actuator_motor_signs`` and ``actuator_zero_offsets`` are (6,), legs 1..6);
    ``home_position`` (3,) C in R_b [m] and ``home_orientation`` (3,) Bryan angles
    [alpha, beta, gamma] of R = Rx Ry Rz [rad] (the home pose); ``platform_frame`` the frame id
    of R_p. ``warnings`` lists the validator's warnings.
    """

    base_anchors: np.ndarray
    platform_anchors: np.ndarray
    base_joint_axes: np.ndarray
    platform_joint_axes: np.ndarray
    gravity: np.ndarray
    cylinder_mass: float
    cylinder_com: float
    cylinder_inertia: np.ndarray
    piston_mass: float
    piston_com: float
    piston_inertia: np.ndarray
    piston_inertia_length_coeff: float
    piston_inertia_length_ref: float
    platform_mass: float
    platform_com: np.ndarray
    platform_inertia: np.ndarray
    actuator_screw_lead: float
    actuator_gear_ratio: float
    actuator_efficiency: float
    actuator_rotor_inertia: float
    actuator_screw_inertia: float
    actuator_viscous_friction: float
    actuator_coulomb_friction: float
    actuator_coulomb_velocity: float
    actuator_torque_constant: float
    actuator_zero_length: float
    actuator_motor_signs: np.ndarray = dataclasses.field(
        default_factory=lambda: _frozen(np.ones(6)))
    actuator_zero_offsets: np.ndarray = dataclasses.field(
        default_factory=lambda: _frozen(np.zeros(6)))
    actuator_static_friction: float = 0.0
    actuator_stribeck_velocity: float = 0.01
    home_position: np.ndarray = dataclasses.field(
        default_factory=lambda: np.array([0.0, 0.0, 0.78]))
    home_orientation: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    base_frame: str = 'stewart_base'
    platform_frame: str = 'stewart_platform'
    joint_names: tuple[str, ...] = tuple(f'leg_{i}' for i in range(1, 7))
    actuator_joint_names: tuple[str, ...] = tuple(f'motor_{i}' for i in range(1, 7))
    warnings: tuple[str, ...] = ()

    # attribute name <-> ROS parameter name
    _FIELD_TO_PARAM = {
        'base_frame': 'base_frame',
        'platform_frame': 'platform_frame',
        'home_position': 'home.position',
        'home_orientation': 'home.orientation',
        'joint_names': 'joint_names',
        'gravity': 'gravity',
        'base_anchors': 'geometry.base_anchors',
        'platform_anchors': 'geometry.platform_anchors',
        'cylinder_mass': 'cylinder.mass',
        'cylinder_com': 'cylinder.com',
        'cylinder_inertia': 'cylinder.inertia',
        'piston_mass': 'piston.mass',
        'piston_com': 'piston.com',
        'piston_inertia': 'piston.inertia',
        'piston_inertia_length_coeff': 'piston.inertia_length_coeff',
        'piston_inertia_length_ref': 'piston.inertia_length_ref',
        'platform_mass': 'platform.mass',
        'platform_com': 'platform.com',
        'platform_inertia': 'platform.inertia',
        'base_joint_axes': 'geometry.base_joint_axes',
        'platform_joint_axes': 'geometry.platform_joint_axes',
        'actuator_screw_lead': 'actuator.screw_lead',
        'actuator_gear_ratio': 'actuator.gear_ratio',
        'actuator_efficiency': 'actuator.efficiency',
        'actuator_rotor_inertia': 'actuator.rotor_inertia',
        'actuator_screw_inertia': 'actuator.screw_inertia',
        'actuator_viscous_friction': 'actuator.viscous_friction',
        'actuator_coulomb_friction': 'actuator.coulomb_friction',
        'actuator_coulomb_velocity': 'actuator.coulomb_velocity',
        'actuator_static_friction': 'actuator.static_friction',
        'actuator_stribeck_velocity': 'actuator.stribeck_velocity',
        'actuator_torque_constant': 'actuator.torque_constant',
        'actuator_zero_length': 'actuator.zero_length',
        'actuator_motor_signs': 'actuator.motor_signs',
        'actuator_zero_offsets': 'actuator.zero_offsets',
        'actuator_joint_names': 'actuator.joint_names',
    }

    @classmethod
    def from_flat_dict(cls, values: Mapping[str, Any]) -> 'PlatformParameters':
        """Validate a flat ``{ros_name: value}`` dict (missing names: defaults) and build it."""
        canonical, warnings = validate_parameters(values)

        def arr(name: str, shape: tuple[int, ...]) -> np.ndarray:
            a = np.array(canonical[name], dtype=float).reshape(shape)
            a.setflags(write=False)
            return a

        return cls(
            base_anchors=arr('geometry.base_anchors', (6, 3)),
            platform_anchors=arr('geometry.platform_anchors', (6, 3)),
            base_joint_axes=arr('geometry.base_joint_axes', (6, 3)),
            platform_joint_axes=arr('geometry.platform_joint_axes', (6, 3)),
            gravity=arr('gravity', (3,)),
            cylinder_mass=canonical['cylinder.mass'],
            cylinder_com=canonical['cylinder.com'],
            cylinder_inertia=arr('cylinder.inertia', (3,)),
            piston_mass=canonical['piston.mass'],
            piston_com=canonical['piston.com'],
            piston_inertia=arr('piston.inertia', (3,)),
            piston_inertia_length_coeff=canonical['piston.inertia_length_coeff'],
            piston_inertia_length_ref=canonical['piston.inertia_length_ref'],
            platform_mass=canonical['platform.mass'],
            platform_com=arr('platform.com', (3,)),
            platform_inertia=arr('platform.inertia', (3,)),
            home_position=arr('home.position', (3,)),
            home_orientation=arr('home.orientation', (3,)),
            **{
                field: canonical[name]
                for field, name in cls._FIELD_TO_PARAM.items()
                if name.startswith('actuator.') and name not in _ACTUATOR_ARRAYS
            },
            actuator_motor_signs=arr('actuator.motor_signs', (6,)),
            actuator_zero_offsets=arr('actuator.zero_offsets', (6,)),
            base_frame=canonical['base_frame'],
            platform_frame=canonical['platform_frame'],
            joint_names=tuple(canonical['joint_names']),
            actuator_joint_names=tuple(canonical['actuator.joint_names']),
            warnings=tuple(warnings),
        )

    @classmethod
    def default(cls) -> 'PlatformParameters':
        """Return Table 1 with the default geometry (the values of the config/ parameter file)."""
        return cls.from_flat_dict({})

    @classmethod
    def from_yaml(cls, path: str | Path, node: str) -> 'PlatformParameters':
        """
        Load and validate the model parameters a parameter file gives the ROS node ``node``.

        ``node``: the node's name or fully qualified name; the sections are read with rcl's key
        rules (:func:`stewart_dynamics.model.param_files.node_parameters`). Parameters that are
        not the model's (the node's limits, QoS, ...) are left out.
        """
        flat = node_parameters(path, node)
        return cls.from_flat_dict({k: v for k, v in flat.items() if k in _SPECS_BY_NAME})

    def to_flat_dict(self) -> dict[str, Any]:
        """Return the parameters as a flat ``{ros_name: value}`` dict of floats, lists, strings."""
        out: dict[str, Any] = {}
        for field, name in self._FIELD_TO_PARAM.items():
            v = getattr(self, field)
            if isinstance(v, np.ndarray):
                v = v.reshape(-1).tolist()
            elif isinstance(v, tuple):
                v = list(v)
            out[name] = v
        return out

    def replace(self, **changes: Any) -> 'PlatformParameters':
        """Return a validated copy with some fields changed by attribute (``piston_mass=2.0``)."""
        unknown = set(changes) - set(self._FIELD_TO_PARAM)
        if unknown:
            raise TypeError(
                f'unknown field(s) {sorted(unknown)}; fields: {sorted(self._FIELD_TO_PARAM)}'
            )
        flat = self.to_flat_dict()
        for field, value in changes.items():
            flat[self._FIELD_TO_PARAM[field]] = (
                np.asarray(value, dtype=float).reshape(-1).tolist()
                if isinstance(value, np.ndarray)
                else value
            )
        return self.from_flat_dict(flat)

    def __repr__(self) -> str:  # arrays make the dataclass repr unreadable
        return f'PlatformParameters({self.to_flat_dict()!r})'


# `_FIELD_TO_PARAM` is a class attribute, not a dataclass field.
assert '_FIELD_TO_PARAM' not in {f.name for f in dataclasses.fields(PlatformParameters)}
