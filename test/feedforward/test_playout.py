"""Replanning and timed release of trajectory points (feedforward/playout.py), pure Python."""

from stewart_dynamics.feedforward.playout import TrajectoryPlayout
from stewart_dynamics.feedforward.setpoints import Setpoint

MS = 1_000_000


def _points(start_ms, n, step_ms=100):
    return [Setpoint((start_ms + k * step_ms) * MS, (float(k),) * 19) for k in range(n)]


def _stamps_ms(points):
    return [p.stamp_ns // MS for p in points]


def test_points_are_released_when_due_never_early():
    playout = TrajectoryPlayout()
    r = playout.insert(_points(1000, 5), now_ns=900 * MS)
    assert (r.accepted, r.replaced, r.late) == (True, 0, 0)
    assert playout.next_due_ns == 1000 * MS
    assert playout.release(999 * MS) == []
    assert _stamps_ms(playout.release(1000 * MS)) == [1000]
    assert _stamps_ms(playout.release(1250 * MS)) == [1100, 1200]
    assert playout.next_due_ns == 1300 * MS
    assert _stamps_ms(playout.release(10_000 * MS)) == [1300, 1400]
    assert playout.next_due_ns is None and playout.pending_count == 0


def test_replan_replaces_held_points_from_its_first_time_on():
    """Three 1 s plans sent 0.2 s apart: each keeps the earlier plan's points before its start."""
    playout = TrajectoryPlayout()
    released = []
    for k in range(3):
        now = 1000 + 200 * k
        released += _stamps_ms(playout.release(now * MS))
        r = playout.insert(_points(now + 50, 11), now_ns=now * MS)
        assert r.accepted and r.late == 0
        assert r.replaced == (0 if k == 0 else 9)  # points at >= now + 50 of the previous plan
    released += _stamps_ms(playout.release(10_000 * MS))
    # first plan: 1050, 1150; second: 1250, 1350; third: all 11 points from 1450 on
    assert released == [1050, 1150, 1250, 1350] + list(range(1450, 2451, 100))
    assert released == sorted(set(released))


def test_points_not_increasing_refuse_the_message_and_keep_the_plan():
    playout = TrajectoryPlayout()
    playout.insert(_points(1000, 3), now_ns=0)
    bad = _points(1100, 3)
    bad[2] = bad[1]
    r = playout.insert(bad, now_ns=0)
    assert not r.accepted and 'point 2' in r.detail and 'increase' in r.detail
    assert _stamps_ms(playout.release_all()) == [1000, 1100, 1200]


def test_late_points_are_counted_and_released_at_once():
    playout = TrajectoryPlayout()
    r = playout.insert(_points(1000, 4), now_ns=1150 * MS)
    assert r.late == 2  # 1000 and 1100 were due on arrival
    assert _stamps_ms(playout.release(1150 * MS)) == [1000, 1100]


def test_clear_forgets_everything():
    playout = TrajectoryPlayout()
    playout.insert(_points(1000, 3), now_ns=0)
    assert playout.clear() == (1000 * MS, 1100 * MS, 1200 * MS)
    assert playout.release_all() == [] and playout.next_due_ns is None


def test_a_point_due_exactly_on_arrival_is_late_one_ns_later_is_held():
    playout = TrajectoryPlayout()
    assert playout.insert(_points(1000, 3), now_ns=1000 * MS).late == 1  # stamp == now: due
    assert _stamps_ms(playout.release(1000 * MS)) == [1000]
    playout = TrajectoryPlayout()
    assert playout.insert(_points(1000, 3), now_ns=1000 * MS - 1).late == 0
    assert playout.release(1000 * MS - 1) == [] and playout.next_due_ns == 1000 * MS
