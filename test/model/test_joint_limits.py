"""
The joint limits of the output checks: the pipeline refuses exactly the poses beyond them.

The angles are computed here from their definition (docs/drive.md), independently of the core:
leg i runs from A_i (base, R_b) to B_i = p_C + R b_i; n_i = (B_i - A_i) / |B_i - A_i|; the base (U)
joint angle is angle(n_i, a_i), the platform (S) joint angle angle(n_i, R c_i), all in R_b.
"""

import math

from node_helpers import make_setpoint, quaternion_from_rotvec
import numpy as np
import pytest
from stewart_dynamics.feedforward.checks import OutputLimits
from stewart_dynamics.feedforward.config import ALL_PARAMETERS, FeedforwardConfig
from stewart_dynamics.feedforward.pipeline import FeedforwardPipeline
from stewart_dynamics.feedforward.reasons import REJECT_JOINT_LIMIT
from stewart_dynamics.model.parameters import default_parameter_values, ParameterError

T0 = 1_700_000_000 * 10**9
MS = 1_000_000
#: A limit this far (relative) from the pose's angle decides the pose (the core's angles agree with
#: the formula here to ~1e-15 rad).
EPS = 1e-9


def _values(**changes):
    v = default_parameter_values()
    v.update({p.name: p.default for p in ALL_PARAMETERS if p.name not in v})
    v.update(changes)
    return v


def _rotation(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _angle(u, v):
    """Return the angle between the rows of u and v [rad], atan2 form (exact near 0 and pi)."""
    return np.arctan2(np.linalg.norm(np.cross(u, v), axis=1), np.einsum('ij,ij->i', u, v))


def independent_angles(values, position, quaternion):
    """Return (6,) base and (6,) platform joint angles [rad] of a pose from the definition."""
    a = np.reshape(values['geometry.base_anchors'], (6, 3))
    b = np.reshape(values['geometry.platform_anchors'], (6, 3))
    axes_a = np.reshape(values['geometry.base_joint_axes'], (6, 3)).astype(float)
    axes_c = np.reshape(values['geometry.platform_joint_axes'], (6, 3)).astype(float)
    axes_a /= np.linalg.norm(axes_a, axis=1)[:, None]
    axes_c /= np.linalg.norm(axes_c, axis=1)[:, None]
    rot = _rotation(np.asarray(quaternion) / np.linalg.norm(quaternion))
    leg = np.asarray(position) + b @ rot.T - a
    n = leg / np.linalg.norm(leg, axis=1)[:, None]
    return _angle(n, axes_a), _angle(n, axes_c @ rot.T)


def _poses():
    """Return 24 fixed random poses within +-0.08 m of home and rotations of at most 0.2 rad."""
    rng = np.random.default_rng(10)
    return [
        (
            np.array([0.0, 0.0, 0.78]) + rng.uniform(-0.08, 0.08, 3),
            quaternion_from_rotvec(rng.uniform(-0.2, 0.2, 3) / math.sqrt(3)),
        )
        for _ in range(24)
    ]


def _run(config, position, q, stamp_ns):
    pipeline = FeedforwardPipeline(config)
    pipeline.add_setpoint(make_setpoint(stamp_ns, position=position, orientation=q))
    return pipeline.compute(), pipeline.take_refusals()


@pytest.mark.parametrize('joint', ['base', 'platform'])
def test_the_limit_refuses_exactly_the_poses_beyond_it(joint):
    """Per pose and joint kind: a limit just above the largest angle passes, just below refuses."""
    name = f'joint_limits.{joint}_max_angle'
    other = 'joint_limits.' + ('platform' if joint == 'base' else 'base') + '_max_angle'
    legs_named = set()
    for k, (position, q) in enumerate(_poses()):
        base, platform = independent_angles(_values(), position, q)
        angles = base if joint == 'base' else platform
        worst = float(angles.max())
        leg = int(angles.argmax()) + 1
        legs_named.add(leg)
        above = FeedforwardConfig.from_values(_values(**{name: worst * (1 + EPS), other: math.pi}))
        out, refusals = _run(above, position, q, T0 + k * MS)
        assert len(out) == 1 and refusals == []
        # the pipeline checks the cosines (no arctangent); they are those of the angles
        got = getattr(out.result, f'{joint}_joint_cosines')[0]
        np.testing.assert_allclose(got, np.cos(angles), rtol=0, atol=1e-15)
        below = FeedforwardConfig.from_values(_values(**{name: worst * (1 - EPS), other: math.pi}))
        out, refusals = _run(below, position, q, T0 + k * MS)
        assert len(out) == 0 and [r.reason for r in refusals] == [REJECT_JOINT_LIMIT]
        kind = 'base (U)' if joint == 'base' else 'platform (S)'
        assert f'leg {leg} {kind} joint angle {worst:.6g} rad' in refusals[0].detail
        assert f'joint_limits.{joint}_max_angle' in refusals[0].detail
    assert legs_named == {1, 2, 3, 4, 5, 6}  # every leg's joint was the binding one once


def test_the_defaults_admit_the_default_workspace_and_order_of_checks():
    """The default limits pass the poses above; a leg length refusal comes before a joint one."""
    config = FeedforwardConfig.from_values(_values())
    assert config.limits.base_max_angle == pytest.approx(math.radians(45), rel=1e-15)
    assert config.limits.platform_max_angle == pytest.approx(math.radians(60), rel=1e-15)
    for k, (position, q) in enumerate(_poses()):
        base, platform = independent_angles(_values(), position, q)
        assert base.max() < config.limits.base_max_angle
        assert platform.max() < config.limits.platform_max_angle
        out, refusals = _run(config, position, q, T0 + k * MS)
        assert len(out) == 1 and refusals == []
    tight = FeedforwardConfig.from_values(
        _values(**{'joint_limits.base_max_angle': 1e-3, 'leg_length_limits': [0.6, 0.7]})
    )
    position, q = _poses()[0]
    _, refusals = _run(tight, position, q, T0)
    assert [r.reason for r in refusals] == ['leg_length_limits']


@pytest.mark.parametrize('bad', [0.0, -0.1, math.pi + 1e-9, math.nan])
def test_limits_out_of_range_are_refused(bad):
    for name in ('joint_limits.base_max_angle', 'joint_limits.platform_max_angle'):
        with pytest.raises(ParameterError, match=name):
            OutputLimits.from_parameters({name: bad})
    assert OutputLimits.from_parameters({'joint_limits.base_max_angle': math.pi}).base_max_angle \
        == math.pi
