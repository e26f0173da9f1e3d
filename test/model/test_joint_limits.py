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
        got = getattr(out.result, f'{joint}_joint_angles')[0]
        np.testing.assert_allclose(got, angles, rtol=0, atol=1e-12)
        below = FeedforwardConfig.from_values(
            node_values(**{name: worst * (1 - EPS), other: math.pi})
        )
        out, refusals = _run(below, position, q, T0 + k * MS)
        assert len(out) == 0 and [r.reason for r in refusals] == [REJECT_JOINT_LIMIT]
        kind = 'base (U)' if joint == 'base' else 'platform (S)'
        assert f'leg {leg} {kind} joint angle' in refusals[0].detail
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
