"""
Trajectory outputs: a MultiDOFJointTrajectory answered as one batch, or refused as a whole.

The pure part of issue 18 (the node's JointTrajectory messages are checked over DDS in
test/node/test_node_joint_trajectory.py): the answer equals the model on every point, its times
are the input's, and one refused point refuses the whole input, counted under its reason.
"""

from types import SimpleNamespace

import numpy as np
import pytest
from stewart_dynamics.feedforward import stamps
from stewart_dynamics.feedforward.config import FeedforwardConfig
from stewart_dynamics.feedforward.pipeline import FeedforwardPipeline
from stewart_dynamics.feedforward.setpoints import Setpoint
from stewart_dynamics.model.drive import transmission_ratio
from stewart_dynamics.trajectories.rotating import rotating_trajectory
from test_pipeline import trajectory

S = 1_000_000_000
MOUNTED = {
    'actuator.motor_signs': [1.0, -1.0, 1.0, -1.0, -1.0, 1.0],
    'actuator.zero_offsets': [0.25, 0.0, -1.0, 3.0, 0.0, 0.5],
    # both spaces switched on: the model computes the motor fields only for a consumer
    'outputs.leg_trajectory': True,
    'outputs.motor_trajectory': True,
}


@pytest.fixture(scope='module')
def config():
    return FeedforwardConfig.from_values(MOUNTED)


@pytest.fixture(scope='module')
def chunk():
    """Return 50 points (50 ms) of the hidden-style rotating trajectory, as setpoints."""
    batch = rotating_trajectory(1000.0, 0.05)
    return list(batch)[:50]


def message(setpoints, header_ns, start_ns):
    msg = trajectory(setpoints, start_ns)
    sec, nanosec = stamps.split_ns(header_ns)
    msg.header.stamp = SimpleNamespace(sec=sec, nanosec=nanosec)
    return msg


def test_every_point_equals_the_model_in_both_spaces(config, chunk):
    start = chunk[0].stamp_ns
    pipeline = FeedforwardPipeline(config)
    answer = pipeline.compute_trajectory(message(chunk, 0, start), now_ns=10**15)
    assert answer is not None and len(answer) == 50
    assert answer.header_stamp_ns == 0  # zero stays zero: JTC's "start now"
    np.testing.assert_array_equal(
        answer.times_from_start_ns, [sp.stamp_ns - start for sp in chunk]
    )
    values = np.array([sp.values for sp in chunk])
    ref = config.model.inverse_dynamics(
        values[:, 0:3], values[:, 3:7], values[:, 7:10], values[:, 10:13], values[:, 13:16],
        values[:, 16:19],
    )
    for field in ('lengths', 'rates', 'accelerations', 'forces', 'motor_positions',
                  'motor_velocities', 'motor_torques'):
        np.testing.assert_allclose(getattr(answer.result, field), getattr(ref, field),
                                   rtol=1e-9, atol=1e-9, err_msg=field)
    p = config.params
    r = transmission_ratio(p.actuator_screw_lead, p.actuator_gear_ratio)
    np.testing.assert_allclose(
        answer.motor_accelerations, p.actuator_motor_signs * ref.accelerations / r,
        rtol=1e-12, atol=0,
    )
    assert pipeline.statistics.events['trajectory_points'] == 50
    assert pipeline.take_refusals() == []
    # the timed path is untouched: nothing queued, nothing published
    assert len(pipeline.compute()) == 0 and pipeline.statistics.published == 0


@pytest.mark.parametrize('case, reason', [
    ('leg_length', 'leg_length_limits'),
    ('non_finite', 'non_finite'),
    ('wrong_frame', 'wrong_frame'),
    ('not_increasing', 'trajectory_not_increasing'),
    ('ended', 'trajectory_ended'),
])
def test_one_refused_point_refuses_the_whole_input(config, chunk, case, reason):
    start = chunk[0].stamp_ns
    points = list(chunk)
    header = 0
    now = 0
    bad = points[17]
    v = list(bad.values)
    if case == 'leg_length':
        v[2] += 1.0  # 1 m higher: legs beyond the default leg_length_limits
        points[17] = Setpoint(bad.stamp_ns, tuple(v), bad.frame_ids)
    elif case == 'non_finite':
        v[9] = float('nan')
        points[17] = Setpoint(bad.stamp_ns, tuple(v), bad.frame_ids)
    elif case == 'not_increasing':
        points[17] = Setpoint(points[16].stamp_ns, bad.values, bad.frame_ids)
    elif case == 'ended':
        header, now = 5 * S, 5 * S + points[-1].stamp_ns - start + 1
    msg = message(points, header, start)
    if case == 'wrong_frame':
        msg.header.frame_id = 'world'
    pipeline = FeedforwardPipeline(config)
    assert pipeline.compute_trajectory(msg, now_ns=now) is None
    counts = pipeline.statistics.rejected
    assert counts[reason] == 50 and sum(counts.values()) == 50
    (refusal,) = pipeline.take_refusals()
    assert refusal.reason == reason and 'refused as a whole' in refusal.detail
    assert pipeline.statistics.events['trajectory_points'] == 0


def test_ended_is_only_checked_for_a_non_zero_stamp(config, chunk):
    pipeline = FeedforwardPipeline(config)
    start = chunk[0].stamp_ns
    assert pipeline.compute_trajectory(message(chunk, 0, start), now_ns=10**18) is not None
    end = 7 * S + chunk[-1].stamp_ns - start
    assert pipeline.compute_trajectory(message(chunk, 7 * S, start), now_ns=end) is not None


def test_an_empty_trajectory_is_refused(config):
    pipeline = FeedforwardPipeline(config)
    msg = SimpleNamespace(header=SimpleNamespace(frame_id='', stamp=SimpleNamespace(sec=0,
                          nanosec=0)), joint_names=['platform'], points=[])
    assert pipeline.compute_trajectory(msg, 0) is None
    assert pipeline.statistics.rejected['malformed'] == 1
