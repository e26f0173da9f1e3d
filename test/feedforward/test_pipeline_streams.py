"""
The pipeline's streams and trajectories (stewart_dynamics.feedforward.pipeline), pure, no ROS.

Timed playout (points reach the queue only when due on the caller's clock), replanning, refused
non-increasing trajectories, late points, stream restarts beyond ``sync.restart_threshold``.
"""

from node_helpers import make_setpoint
import pytest
from stewart_dynamics.feedforward.config import FeedforwardConfig
from stewart_dynamics.feedforward.pipeline import FeedforwardPipeline
from stewart_dynamics.feedforward.reasons import REJECT_REASONS
from stewart_dynamics.feedforward.statistics import STREAM_EVENTS
from test_pipeline import add_parts, assert_outputs, MS, reasons, trajectory, values

T0 = 1_700_000_000 * 10**9
S = 10**9
#: A clock time after every point of these tests (their points are due on arrival).
LATE = T0 + 3600 * S


@pytest.fixture(scope='module')
def config():
    return FeedforwardConfig.from_values(values(**{'sync.restart_threshold': 1.0}))


@pytest.fixture
def pipeline(config):
    return FeedforwardPipeline(config)


def plan(first_ns, n, step_ns=100 * MS, k0=0):
    """Return ``n`` setpoints from ``first_ns`` [ns], ``step_ns`` apart."""
    return [make_setpoint(first_ns + j * step_ns, k0 + j) for j in range(n)]


def test_the_new_reason_and_events_are_diagnostics_keys():
    assert 'trajectory_not_increasing' in REJECT_REASONS
    assert STREAM_EVENTS == (
        'late_points', 'replaced_points', 'stream_restarts', 'clock_jumps', 'trajectory_points',
        'zeroed_commands',
    )


def test_points_reach_the_queue_only_when_due(pipeline, config):
    sps = plan(T0 + 100 * MS, 5)
    pipeline.add_trajectory(trajectory(sps, T0), T0, now_ns=T0)
    assert len(pipeline.compute()) == 0 and pipeline.held_count == 5
    assert pipeline.next_due_ns == sps[0].stamp_ns
    pipeline.release(sps[0].stamp_ns - 1)
    assert len(pipeline.compute()) == 0
    pipeline.release(sps[0].stamp_ns)
    assert_outputs(config, pipeline.compute(), sps[:1])
    pipeline.release(sps[3].stamp_ns + 50 * MS)
    assert_outputs(config, pipeline.compute(), sps[1:4])
    assert pipeline.next_due_ns == sps[4].stamp_ns
    pipeline.release_all()
    assert_outputs(config, pipeline.compute(), sps[4:])
    assert pipeline.next_due_ns is None and pipeline.take_refusals() == []
    assert pipeline.statistics.events['late_points'] == 0


def test_three_overlapping_plans_publish_exactly_the_expected_points(pipeline, config):
    """The issue's case: three 1 s plans 0.2 s apart; each keeps the previous one's due points."""
    published = []
    for k in range(3):
        now = T0 + k * 200 * MS
        pipeline.release(now)
        published += pipeline.compute().stamps.tolist()
        sps = plan(now + 50 * MS, 11, k0=10 * k)
        pipeline.add_trajectory(trajectory(sps, now), now, now_ns=now)
    pipeline.release(T0 + 10 * S)
    published += pipeline.compute().stamps.tolist()
    want = [50, 150, 250, 350] + list(range(450, 1451, 100))
    assert published == [T0 + t * MS for t in want]
    assert pipeline.take_refusals() == []
    ev = pipeline.statistics.events
    assert (ev['replaced_points'], ev['late_points']) == (18, 0)
    assert pipeline.statistics.published == len(want) == 15


def test_a_replan_keeps_the_points_before_its_first_time(pipeline, config):
    first = plan(T0 + 100 * MS, 4)
    pipeline.add_trajectory(trajectory(first, T0), T0, now_ns=T0)
    second = plan(T0 + 250 * MS, 3, k0=7)  # replaces 300 and 400; 100, 200 keep going
    pipeline.add_trajectory(trajectory(second, T0), T0, now_ns=T0 + MS)
    pipeline.release_all()
    assert_outputs(config, pipeline.compute(), first[:2] + second)
    assert pipeline.statistics.events['replaced_points'] == 2


def test_a_trajectory_whose_times_do_not_increase_is_refused_whole(pipeline, config):
    held = plan(T0 + 100 * MS, 3)
    pipeline.add_trajectory(trajectory(held, T0), T0, now_ns=T0)
    bad = plan(T0 + 150 * MS, 3, k0=5)
    bad[2] = make_setpoint(bad[1].stamp_ns, 9)  # equal times
    pipeline.add_trajectory(trajectory(bad, T0), T0, now_ns=T0)
    (refusal,) = pipeline.take_refusals()
    assert refusal.reason == 'trajectory_not_increasing' and 'point 2' in refusal.detail
    assert pipeline.statistics.rejected['trajectory_not_increasing'] == 1
    pipeline.release_all()
    assert_outputs(config, pipeline.compute(), held)  # the plan held is untouched


def test_points_already_due_are_published_at_once_and_counted_late(pipeline, config):
    sps = plan(T0, 4)
    now = T0 + 150 * MS  # 0 and 100 ms are past
    pipeline.add_trajectory(trajectory(sps, T0), T0, now_ns=now)
    assert_outputs(config, pipeline.compute(), sps[:2])
    assert pipeline.statistics.events['late_points'] == 2 and pipeline.held_count == 2


def test_a_malformed_point_is_refused_when_due(pipeline, config):
    sps = plan(T0 + 100 * MS, 3)
    msg = trajectory(sps, T0)
    msg.points[1].velocities = []
    pipeline.add_trajectory(msg, T0, now_ns=T0)
    assert pipeline.take_refusals() == []  # held: not yet due
    pipeline.release(sps[1].stamp_ns)
    assert_outputs(config, pipeline.compute(), sps[:1])
    assert reasons(pipeline.take_refusals()) == ['malformed']


def test_a_stamp_far_back_starts_a_new_stream(pipeline, config):
    first = make_setpoint(T0 + 5 * S)
    add_parts(pipeline, first)
    pipeline.compute()
    small = make_setpoint(T0 + 4 * S + 1, 1)  # 1 s - 1 ns back: not beyond the threshold
    add_parts(pipeline, small)
    assert len(pipeline.compute()) == 0
    assert reasons(pipeline.take_refusals()) == ['stamp_backwards'] * 3
    assert pipeline.statistics.events['stream_restarts'] == 0
    again = make_setpoint(T0, 2)  # 5 s back: a new stream, answered
    add_parts(pipeline, again)
    assert_outputs(config, pipeline.compute(), [again])
    assert pipeline.statistics.events['stream_restarts'] == 1
    assert pipeline.take_refusals() == []
    (notice,) = pipeline.take_notices()
    assert 'new stream' in notice and '5.000 s older' in notice
    later = make_setpoint(T0 + MS, 3)  # the new stream's order holds
    add_parts(pipeline, later)
    assert_outputs(config, pipeline.compute(), [later])


def test_a_trajectory_far_back_restarts_and_forgets_the_held_points(pipeline, config):
    pipeline.add_setpoint(make_setpoint(T0 + 10 * S))
    pipeline.compute()
    held = plan(T0 + 11 * S, 3)
    pipeline.add_trajectory(trajectory(held, T0), T0, now_ns=T0 + 10 * S)
    new = plan(T0 + 100 * MS, 2, k0=4)
    pipeline.add_trajectory(trajectory(new, T0), T0, now_ns=T0)
    ev = pipeline.statistics.events
    assert (ev['stream_restarts'], ev['replaced_points']) == (1, 3)
    pipeline.release_all()
    assert_outputs(config, pipeline.compute(), new)
    assert pipeline.take_refusals() == []


def test_reset_forgets_held_points(pipeline, config):
    pipeline.add_trajectory(trajectory(plan(T0 + S, 3), T0), T0, now_ns=T0)
    pipeline.reset()
    assert pipeline.held_count == 0 and pipeline.next_due_ns is None
    assert pipeline.statistics.events['replaced_points'] == 3
    pipeline.release_all()
    assert len(pipeline.compute()) == 0


def test_a_stamp_exactly_the_threshold_back_is_refused_one_ns_more_restarts(pipeline, config):
    """``sync.restart_threshold`` = 1 s: 1 s back is an old stamp; 1 s + 1 ns is a new stream."""
    add_parts(pipeline, make_setpoint(T0 + 5 * S))
    pipeline.compute()
    add_parts(pipeline, make_setpoint(T0 + 4 * S, 1))  # exactly the threshold back
    assert len(pipeline.compute()) == 0
    assert reasons(pipeline.take_refusals()) == ['stamp_backwards'] * 3
    assert pipeline.statistics.events['stream_restarts'] == 0
    beyond = make_setpoint(T0 + 4 * S - 1, 2)
    add_parts(pipeline, beyond)
    assert_outputs(config, pipeline.compute(), [beyond])
    assert pipeline.statistics.events['stream_restarts'] == 1


def test_a_trajectory_restart_is_decided_on_its_first_point(pipeline, config):
    """A plan from 1.5 s back to 1 s ahead of the last setpoint: a new stream, every point out."""
    pipeline.add_setpoint(make_setpoint(T0 + 10 * S))
    pipeline.compute()
    new = plan(T0 + 8500 * MS, 6, step_ns=500 * MS, k0=1)  # 8.5 s ... 11 s
    pipeline.add_trajectory(trajectory(new, T0), T0, now_ns=T0 + 10 * S)
    assert pipeline.statistics.events['stream_restarts'] == 1
    pipeline.release_all()
    assert_outputs(config, pipeline.compute(), new)
    assert pipeline.take_refusals() == []
    # within the threshold (its first point 0.5 s back): no restart, that point is refused
    late = plan(T0 + 10500 * MS, 2, step_ns=S, k0=7)  # 10.5 s, 11.5 s
    pipeline.add_trajectory(trajectory(late, T0), T0, now_ns=LATE)
    assert pipeline.statistics.events['stream_restarts'] == 1
    assert reasons(pipeline.take_refusals()) == ['stamp_backwards']
    assert_outputs(config, pipeline.compute(), late[1:])
