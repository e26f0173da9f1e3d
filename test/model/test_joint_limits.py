"""
The joint limits of the output checks: the pipeline refuses exactly the poses beyond them.

The angles are computed here from their definition (docs/drive.md), independently of the core:
leg i runs from A_i (base, R_b) to B_i = p_C + R b_i; n_i = (B_i - A_i) / |B_i - A_i|; the base (U)
joint angle is angle(n_i, a_i), the platform (S) joint angle angle(n_i, R c_i), all in R_b.
"""

import math

from joint_angles import EPS, independent_angles, node_values, random_poses
from node_helpers import make_setpoint
import numpy as np
import pytest
from stewart_dynamics.feedforward.checks import OutputLimits
from stewart_dynamics.feedforward.config import FeedforwardConfig
from stewart_dynamics.feedforward.pipeline import FeedforwardPipeline
from stewart_dynamics.feedforward.reasons import REJECT_JOINT_LIMIT
from stewart_dynamics.model.parameters import ParameterError

T0 = 1_700_000_000 * 10**9
MS = 1_000_000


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
    for k, (position, q) in enumerate(random_poses()):
        base, platform = independent_angles(node_values(), position, q)
        angles = base if joint == 'base' else platform
        worst = float(angles.max())
        leg = int(angles.argmax()) + 1
        legs_named.add(leg)
        above = FeedforwardConfig.from_values(
            node_values(**{name: worst * (1 + EPS), other: math.pi})
        )
        out, refusals = _run(above, position, q, T0 + k * MS)
        assert len(out) == 1 and refusals == []
        # the pipeline checks the cosines (no arctangent); they are those of the angles
        got = getattr(out.result, f'{joint}_joint_cosines')[0]
        np.testing.assert_allclose(got, np.cos(angles), rtol=0, atol=1e-15)
        below = FeedforwardConfig.from_values(
            node_values(**{name: worst * (1 - EPS), other: math.pi})
        )
        out, refusals = _run(below, position, q, T0 + k * MS)
        assert len(out) == 0 and [r.reason for r in refusals] == [REJECT_JOINT_LIMIT]
        kind = 'base (U)' if joint == 'base' else 'platform (S)'
        assert f'leg {leg} {kind} joint angle {worst:.6g} rad' in refusals[0].detail
        assert f'joint_limits.{joint}_max_angle' in refusals[0].detail
    assert legs_named == {1, 2, 3, 4, 5, 6}  # every leg's joint was the binding one once


def test_the_defaults_admit_the_default_workspace_and_order_of_checks():
    """The default limits pass the poses above; a leg length refusal comes before a joint one."""
    config = FeedforwardConfig.from_values(node_values())
    assert config.limits.base_max_angle == pytest.approx(math.radians(45), rel=1e-15)
    assert config.limits.platform_max_angle == pytest.approx(math.radians(60), rel=1e-15)
    for k, (position, q) in enumerate(random_poses()):
        base, platform = independent_angles(node_values(), position, q)
        assert base.max() < config.limits.base_max_angle
        assert platform.max() < config.limits.platform_max_angle
        out, refusals = _run(config, position, q, T0 + k * MS)
        assert len(out) == 1 and refusals == []
    tight = FeedforwardConfig.from_values(
        node_values(**{'joint_limits.base_max_angle': 1e-3, 'leg_length_limits': [0.6, 0.7]})
    )
    position, q = random_poses()[0]
    _, refusals = _run(tight, position, q, T0)
    assert [r.reason for r in refusals] == ['leg_length_limits']


@pytest.mark.parametrize('bad', [0.0, -0.1, math.pi + 1e-9, math.nan])
def test_limits_out_of_range_are_refused(bad):
    for name in ('joint_limits.base_max_angle', 'joint_limits.platform_max_angle'):
        with pytest.raises(ParameterError, match=name):
            OutputLimits.from_parameters({name: bad})
    assert OutputLimits.from_parameters({'joint_limits.base_max_angle': math.pi}).base_max_angle \
        == math.pi


def _bryan_xyz(phi, theta, psi):
    """Return the quaternion (x, y, z, w) of R = Rx(phi) Ry(theta) Rz(psi) (Bryan angles x-y-z)."""
    def axis(k, a):
        q = np.zeros(4)
        q[k], q[3] = math.sin(a / 2), math.cos(a / 2)
        return q

    def mul(p, q):
        (x1, y1, z1, w1), (x2, y2, z2, w2) = p, q
        return np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                         w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                         w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
                         w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])

    return mul(mul(axis(0, phi), axis(1, theta)), axis(2, psi))


def test_the_yaml_comment_states_the_workspace_joint_angles():
    """The default file's comment: the largest U / S angles over the stated box, to 0.05 deg."""
    import itertools
    import re

    from stewart_dynamics.paths import default_params

    text = default_params().read_text()
    got = re.search(r'at most ([\d.]+) / ([\d.]+) deg within a \+-0\.1 m box and \+-15 deg', text)
    assert got, 'the joint-limit comment of config/stewart_platform.yaml changed its form'
    values = node_values()
    worst = np.zeros(2)
    corners = np.linspace(-1.0, 1.0, 5)
    for c in itertools.product(corners, repeat=6):
        p = np.array([0.0, 0.0, 0.78]) + 0.1 * np.array(c[:3])
        q = _bryan_xyz(*np.radians(15.0) * np.array(c[3:]))
        base, plat = independent_angles(values, p, q)
        worst = np.maximum(worst, [base.max(), plat.max()])
    np.testing.assert_allclose(np.degrees(worst), [float(got[1]), float(got[2])], atol=0.05)
