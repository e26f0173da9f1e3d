"""
Unit tests of the one setpoint pipeline (stewart_dynamics.feedforward.pipeline), no ROS.

The node and the replay both feed it; here it is fed directly, with given receive times, and every
output is compared with the core's inverse dynamics of the same setpoint.
"""

import itertools
import math
import subprocess
import sys
from types import SimpleNamespace

from node_helpers import make_setpoint
import numpy as np
import pytest
from stewart_dynamics.feedforward import stamps
from stewart_dynamics.feedforward.config import ALL_PARAMETERS, FeedforwardConfig
from stewart_dynamics.feedforward.pipeline import FeedforwardPipeline
from stewart_dynamics.feedforward.reasons import DROP_REASONS, REJECT_REASONS
from stewart_dynamics.feedforward.setpoints import PART_SLICES, PARTS, SetpointBatch
from stewart_dynamics.model.parameters import default_parameter_values

MS = 1_000_000
BASE = 'stewart_base'
T0 = 1_700_000_000 * 10**9
#: A clock time after every trajectory point of these tests: their points are due on arrival.
LATER = T0 + 3600 * 10**9


def values(**changes):
    """Return the flat parameter dict of every table entry at its default, with ``changes``."""
    v = default_parameter_values()
    v.update({p.name: p.default for p in ALL_PARAMETERS if p.name not in v})
    v.update(changes)
    return v


@pytest.fixture(scope='module')
def config():
    return FeedforwardConfig.from_values(values(**{'sync.queue_size': 5, 'sync.timeout': 0.1}))


@pytest.fixture
def pipeline(config):
    return FeedforwardPipeline(config)


def core(config, setpoints):
    """Return the core's result for ``setpoints`` (one batch)."""
    return config.model.inverse_dynamics(*SetpointBatch.from_setpoints(setpoints).model_inputs())


def add_parts(pipeline, setpoint, parts=PARTS, now_ns=0, frames=None):
    """Feed the parts of ``setpoint`` (in ``parts`` order), each with its frame id."""
    for part in parts:
        frame = (frames or {}).get(part, setpoint.frame_ids[0])
        values_ = setpoint.values[PART_SLICES[part]]
        pipeline.add_part(part, setpoint.stamp_ns, frame, values_, now_ns)


def assert_outputs(config, out, setpoints):
    """``out`` answers exactly ``setpoints``, in order, with the core's values."""
    assert out.stamps.tolist() == [s.stamp_ns for s in setpoints]
    ref = core(config, setpoints)
    for name in ('lengths', 'rates', 'accelerations', 'forces', 'condition'):
        np.testing.assert_allclose(
            getattr(out.result, name), getattr(ref, name), rtol=0, atol=1e-12, err_msg=name
        )


def reasons(refusals):
    return [r.reason for r in refusals]


def ns(**kw):
    return SimpleNamespace(**kw)


def trajectory(setpoints, start_ns, frame=BASE):
    """
    Return a MultiDOFJointTrajectory-shaped plain object (as a bag decoder gives it).

    Point k: ``time_from_start = stamp_ns - start_ns``, one transform, one velocity and one
    acceleration twist.
    """
    points = []
    for sp in setpoints:
        v = sp.values
        sec, nanosec = stamps.split_ns(sp.stamp_ns - start_ns)
        points.append(
            ns(
                transforms=[
                    ns(
                        translation=ns(x=v[0], y=v[1], z=v[2]),
                        rotation=ns(x=v[3], y=v[4], z=v[5], w=v[6]),
                    )
                ],
                velocities=[
                    ns(linear=ns(x=v[7], y=v[8], z=v[9]), angular=ns(x=v[10], y=v[11], z=v[12]))
                ],
                accelerations=[
                    ns(
                        linear=ns(x=v[13], y=v[14], z=v[15]),
                        angular=ns(x=v[16], y=v[17], z=v[18]),
                    )
                ],
                time_from_start=ns(sec=sec, nanosec=nanosec),
            )
        )
    return ns(header=ns(frame_id=frame), joint_names=['platform'], points=points)


@pytest.mark.parametrize('order', list(itertools.permutations(PARTS)))
def test_three_parts_in_any_order(pipeline, config, order):
    sp = make_setpoint(T0, 0.3)
    for k, part in enumerate(order):
        assert len(pipeline.compute()) == 0
        if k:
            assert set(pipeline.missing_parts(T0)) == set(order[k:])
        add_parts(pipeline, sp, [part])
    assert pipeline.missing_parts(T0) == ()
    assert_outputs(config, pipeline.compute(), [sp])
    assert pipeline.take_refusals() == []
    assert pipeline.statistics.published == 1
    assert len(pipeline.compute()) == 0  # computed once


def test_interleaved_stamps_and_a_batch(pipeline, config):
    a, b, c = (make_setpoint(T0 + k * MS, k) for k in range(3))
    add_parts(pipeline, b, ['accel', 'pose'])
    add_parts(pipeline, a, ['accel', 'pose', 'twist'])
    add_parts(pipeline, b, ['twist'])
    add_parts(pipeline, c)
    assert_outputs(config, pipeline.compute(), [a, b, c])  # one batch, stream order


def test_duplicates_are_refused_per_message(pipeline, config):
    sp = make_setpoint(T0)
    add_parts(pipeline, sp, ['pose'])
    add_parts(pipeline, sp, ['pose'])  # the same part twice while buffered
    add_parts(pipeline, sp, ['twist', 'accel'])
    assert_outputs(config, pipeline.compute(), [sp])
    add_parts(pipeline, make_setpoint(T0, 5.0))  # the whole triple again, other values
    pipeline.add_setpoint(make_setpoint(T0))  # and as a complete setpoint
    assert len(pipeline.compute()) == 0
    refusals = pipeline.take_refusals()
    assert reasons(refusals) == ['duplicate_stamp'] * 5
    assert all(r.stamp_ns == T0 and not r.dropped for r in refusals)
    assert pipeline.statistics.rejected['duplicate_stamp'] == 5


def test_backward_stamps_are_refused(pipeline, config):
    new, old = make_setpoint(T0 + MS), make_setpoint(T0)
    add_parts(pipeline, new)
    add_parts(pipeline, old)
    pipeline.add_setpoint(old)
    assert_outputs(config, pipeline.compute(), [new])
    refusals = pipeline.take_refusals()
    assert reasons(refusals) == ['stamp_backwards'] * 4
    assert 'older than the last completed setpoint' in refusals[0].detail
    assert 'is older than the last setpoint' in refusals[3].detail


def test_timeout_with_a_given_now(pipeline):
    sp = make_setpoint(T0)
    add_parts(pipeline, sp, ['pose', 'twist'], now_ns=0)
    pipeline.expire(100 * MS)  # exactly sync.timeout: kept
    assert pipeline.pending_count == 1 and pipeline.take_refusals() == []
    pipeline.expire(100 * MS + 1)
    (drop,) = pipeline.take_refusals()
    assert (drop.reason, drop.dropped, drop.stamp_ns) == ('timeout', True, T0)
    assert drop.detail == (
        f'partial setpoint stamp {T0} ns with only pose, twist dropped (timeout)'
    )
    assert pipeline.statistics.dropped['timeout'] == 1 and pipeline.pending_count == 0
    assert pipeline.statistics.last_error == f'dropped (timeout): {drop.detail}'


def test_timeout_on_a_later_part(pipeline):
    add_parts(pipeline, make_setpoint(T0), ['pose'], now_ns=0)
    add_parts(pipeline, make_setpoint(T0 + MS), ['pose'], now_ns=200 * MS)
    assert reasons(pipeline.take_refusals()) == ['timeout']


def test_a_newer_completion_supersedes_older_partials(pipeline, config):
    old, new, newer = (make_setpoint(T0 + k * MS, k) for k in range(3))
    add_parts(pipeline, old, ['pose'])
    add_parts(pipeline, newer, ['twist'])
    add_parts(pipeline, new)
    assert_outputs(config, pipeline.compute(), [new])
    (drop,) = pipeline.take_refusals()
    assert (drop.reason, drop.stamp_ns) == ('superseded', old.stamp_ns)
    assert pipeline.missing_parts(newer.stamp_ns) == ('pose', 'accel')


def test_overflow_drops_the_oldest_stamp(pipeline, config):
    sps = [make_setpoint(T0 + k * MS, k) for k in range(8)]
    for sp in sps:  # sync.queue_size is 5
        add_parts(pipeline, sp, ['pose'])
    drops = pipeline.take_refusals()
    assert reasons(drops) == ['overflow'] * 3
    assert [d.stamp_ns for d in drops] == [s.stamp_ns for s in sps[:3]]
    assert pipeline.pending_count == 5
    add_parts(pipeline, sps[-1], ['twist', 'accel'])
    assert_outputs(config, pipeline.compute(), [sps[-1]])
    assert reasons(pipeline.take_refusals()) == ['superseded'] * 4


def test_trajectory_with_a_malformed_point(pipeline, config):
    sps = [make_setpoint(T0 + k * MS, k) for k in range(3)]
    msg = trajectory(sps, T0 - MS)
    msg.points[1].velocities = []  # refused, never assumed zero
    pipeline.add_trajectory(msg, T0 - MS, LATER)
    assert_outputs(config, pipeline.compute(), [sps[0], sps[2]])
    (refusal,) = pipeline.take_refusals()
    assert (refusal.reason, refusal.stamp_ns) == ('malformed', sps[1].stamp_ns)
    assert 'trajectory point 1 has (transforms, velocities, accelerations) = (1, 0, 1)' in (
        refusal.detail
    )


def test_a_malformed_point_consumes_its_stamp(pipeline, config):
    sp = make_setpoint(T0)
    msg = trajectory([sp], T0)
    msg.points[0].accelerations = []
    pipeline.add_trajectory(msg, T0, LATER)
    add_parts(pipeline, sp)  # a later copy of that stamp is a duplicate
    assert len(pipeline.compute()) == 0
    assert reasons(pipeline.take_refusals()) == ['malformed', 'duplicate_stamp']


def test_a_point_beyond_the_time_range_does_not_block(pipeline, config):
    msg = trajectory([make_setpoint(stamps.STAMP_LIMIT_NS)], T0)
    pipeline.add_trajectory(msg, T0, LATER)
    (refusal,) = pipeline.take_refusals()
    assert refusal.reason == 'malformed' and 'outside the range' in refusal.detail
    good = make_setpoint(T0 + MS)
    pipeline.add_trajectory(trajectory([good], T0), T0, LATER)
    assert_outputs(config, pipeline.compute(), [good])


def test_a_trajectory_of_the_wrong_frame_and_time_from_start_as_a_mapping(pipeline, config):
    sp = make_setpoint(T0)
    msg = trajectory([sp], T0, frame='world')
    msg.points[0].time_from_start = {'sec': 0, 'nanosec': 0}  # a decoder may give mappings
    pipeline.add_trajectory(msg, T0, LATER)
    assert len(pipeline.compute()) == 0
    assert reasons(pipeline.take_refusals()) == ['wrong_frame']


def leg_zero_setpoint(config, stamp_ns):
    """Return a setpoint that passes the input checks but the core refuses: leg 1 of length 0."""
    p = config.params
    position = p.base_anchors[0] - p.platform_anchors[0]
    return make_setpoint(stamp_ns, position=position, orientation=np.array([0, 0, 0, 1.0]))


def test_a_model_error_row_in_a_batch(pipeline, config):
    good1, good2 = make_setpoint(T0, 0.1), make_setpoint(T0 + 2 * MS, 0.2)
    bad = leg_zero_setpoint(config, T0 + MS)
    for sp in (good1, bad, good2):
        pipeline.add_setpoint(sp)
    assert_outputs(config, pipeline.compute(), [good1, good2])
    (refusal,) = pipeline.take_refusals()
    assert (refusal.reason, refusal.stamp_ns) == ('model_error', bad.stamp_ns)
    assert 'shorter than' in refusal.detail
    pipeline.add_setpoint(leg_zero_setpoint(config, T0 + 3 * MS))  # a batch of only that
    assert len(pipeline.compute()) == 0
    assert reasons(pipeline.take_refusals()) == ['model_error']


def test_input_checks_in_a_batch(pipeline, config):
    good = [make_setpoint(T0 + k * MS, k) for k in (0, 4)]
    bad = [
        make_setpoint(T0 + MS, position=np.array([0.0, math.nan, 0.78])),
        make_setpoint(T0 + 2 * MS, orientation=np.array([0.0, 0.0, 0.0, 1.1])),
        make_setpoint(T0 + 3 * MS, frame='world'),
    ]
    for sp in (good[0], *bad, good[1]):
        pipeline.add_setpoint(sp)
    assert_outputs(config, pipeline.compute(), good)
    assert reasons(pipeline.take_refusals()) == ['non_finite', 'bad_quaternion', 'wrong_frame']


def test_empty_frame_and_near_unit_quaternion(pipeline, config):
    sp = make_setpoint(T0, frame='')
    q = make_setpoint(T0 + MS).vector('orientation') * (1 + 5e-4)
    near = make_setpoint(T0 + MS, orientation=q)
    pipeline.add_setpoint(sp)
    pipeline.add_setpoint(near)
    out = pipeline.compute()
    assert_outputs(config, out, [sp, near])  # the core normalises the same way
    assert pipeline.take_refusals() == []


def test_output_limits(config):
    strict = FeedforwardConfig.from_values(
        values(leg_length_limits=[0.6, 0.8], max_condition_number=1.01), config
    )
    pipeline = FeedforwardPipeline(strict)
    lengths = core(strict, [make_setpoint(T0)]).lengths[0]
    assert lengths.max() > 0.8  # the test's premise
    pipeline.add_setpoint(make_setpoint(T0))
    assert len(pipeline.compute()) == 0
    (refusal,) = pipeline.take_refusals()
    assert refusal.reason == 'leg_length_limits'
    assert 'outside leg_length_limits [0.6, 0.8] m' in refusal.detail
    pipeline.configure(FeedforwardConfig.from_values(values(max_condition_number=1.01), strict))
    pipeline.add_setpoint(make_setpoint(T0 + MS))
    assert len(pipeline.compute()) == 0
    assert reasons(pipeline.take_refusals()) == ['conditioning']


def test_counts_by_reason(config):
    pipeline = FeedforwardPipeline(config)
    sp = make_setpoint(T0)
    add_parts(pipeline, sp)
    add_parts(pipeline, sp, ['pose'])  # duplicate
    pipeline.add_setpoint(make_setpoint(T0 - MS))  # backwards
    pipeline.add_setpoint(make_setpoint(T0 + MS, frame='world'))
    pipeline.add_setpoint(leg_zero_setpoint(config, T0 + 2 * MS))
    add_parts(pipeline, make_setpoint(T0 + 3 * MS), ['pose'], now_ns=0)
    pipeline.expire(10**9)
    pipeline.compute()
    counts = pipeline.statistics.counts()
    assert set(counts) == {f'rejected.{r}' for r in REJECT_REASONS} | {
        f'dropped.{r}' for r in DROP_REASONS
    }
    expected = {
        'rejected.duplicate_stamp': 1,
        'rejected.stamp_backwards': 1,
        'rejected.wrong_frame': 1,
        'rejected.model_error': 1,
        'dropped.timeout': 1,
    }
    assert {k: n for k, n in counts.items() if n} == expected
    assert sorted(reasons(pipeline.take_refusals())) == sorted(
        k.split('.', 1)[1] for k in expected
    )
    assert pipeline.statistics.published == 1


def test_configure_swaps_the_model_between_setpoints(config):
    heavy = FeedforwardConfig.from_values(
        values(**{'piston.mass': 2.5, 'sync.queue_size': 2}), config
    )
    assert heavy.model is not config.model
    pipeline = FeedforwardPipeline(config)
    first, second = make_setpoint(T0, 0.1), make_setpoint(T0 + MS, 0.2)
    add_parts(pipeline, first)
    out1 = pipeline.compute()
    for k in range(3):  # partials, then a smaller buffer drops the oldest
        add_parts(pipeline, make_setpoint(T0 + (10 + k) * MS), ['pose'])
    pipeline.configure(heavy)
    assert pipeline.config is heavy
    assert reasons(pipeline.take_refusals()) == ['overflow']
    pipeline.add_setpoint(second)  # older than the partials, newer than the last completed
    out2 = pipeline.compute()
    assert_outputs(config, out1, [first])
    assert_outputs(heavy, out2, [second])
    assert not np.allclose(out2.result.forces, core(config, [second]).forces)


def test_reset_starts_a_new_stream(pipeline, config):
    add_parts(pipeline, make_setpoint(T0 + MS))
    add_parts(pipeline, make_setpoint(T0 + 2 * MS), ['pose'])
    pipeline.compute()
    pipeline.reset()
    assert pipeline.pending_count == 0
    sp = make_setpoint(T0)  # older than before the reset
    add_parts(pipeline, sp)
    assert_outputs(config, pipeline.compute(), [sp])
    assert pipeline.take_refusals() == []


def test_importing_the_pipeline_loads_no_ros():
    """The pipeline is pure: no rclpy and no message package in a fresh interpreter."""
    code = (
        'import sys\n'
        'import stewart_dynamics.feedforward.pipeline\n'
        'import stewart_dynamics.feedforward.config\n'
        "tops = {m.split('.')[0] for m in sys.modules}\n"
        "print(sorted(t for t in tops if t.startswith('rcl') or t.endswith('_msgs')))\n"
    )
    proc = subprocess.run(
        [sys.executable, '-c', code], capture_output=True, text=True, timeout=120, check=True
    )
    assert proc.stdout.strip() == '[]', proc.stdout + proc.stderr


MOTOR_FIELDS = ('motor_positions', 'motor_velocities', 'motor_torques', 'motor_currents')


@pytest.mark.parametrize('flag', [None, 'outputs.motor_feedforward',
                                  'outputs.motor_effort_command', 'outputs.motor_current_command'])
def test_the_model_computes_what_the_configuration_reads(flag):
    """
    The node's default computes the leg outputs and the joint cosines, no drive, no arctangent.

    A motor output switched on adds the four motor fields. The leg outputs and the refusals do
    not depend on the request: they equal the core's full call.
    """
    config = FeedforwardConfig.from_values(values(**({flag: True} if flag else {})))
    pipeline = FeedforwardPipeline(config)
    sps = [make_setpoint(T0 + k * MS, 0.4 * k) for k in range(5)]
    for sp in sps:
        pipeline.add_setpoint(sp)
    out = pipeline.compute()
    full = core(config, sps)
    r = out.result
    for name in ('lengths', 'rates', 'accelerations', 'forces', 'condition',
                 'base_joint_cosines', 'platform_joint_cosines'):
        np.testing.assert_array_equal(getattr(r, name), getattr(full, name), err_msg=name)
    assert r.base_joint_angles is None and r.platform_joint_angles is None
    for name in MOTOR_FIELDS:
        if flag is None:
            assert getattr(r, name) is None, name
        else:
            np.testing.assert_array_equal(getattr(r, name), getattr(full, name), err_msg=name)
    d = dict(pipeline.statistics.report(1.0, 0)[2])
    worst = math.acos(float(full.base_joint_cosines.min()))
    assert d['worst base joint angle [rad]'] == f'{worst:.6g}'
    assert float(d['worst base joint angle [rad]']) == pytest.approx(
        float(full.base_joint_angles.max()), rel=1e-5
    )
    if flag is None:  # nothing computed the drive: no peak to report
        assert d['peak motor torque [N m]'] == d['peak motor speed [rad/s]'] == 'n/a'
    else:
        peak = float(np.abs(full.motor_torques).max())
        assert d['peak motor torque [N m]'] == f'{peak:.6g}'


def test_a_caller_adds_outputs_and_a_new_configuration_changes_the_request():
    """outputs= adds fields (the replay asks for all); configure() recomputes the request."""
    from stewart_dynamics.model.model import OUTPUT_FIELDS

    config = FeedforwardConfig.from_values(values())
    everything = FeedforwardPipeline(config, outputs=OUTPUT_FIELDS)
    sp = make_setpoint(T0, 0.3)
    everything.add_setpoint(sp)
    r = everything.compute().result
    full = core(config, [sp])
    for name in OUTPUT_FIELDS:
        np.testing.assert_array_equal(getattr(r, name), getattr(full, name), err_msg=name)
    pipeline = FeedforwardPipeline(config)
    pipeline.configure(
        FeedforwardConfig.from_values(values(**{'outputs.motor_current_command': True}), config)
    )
    pipeline.add_setpoint(sp)
    r = pipeline.compute().result
    np.testing.assert_array_equal(r.motor_currents, full.motor_currents)
