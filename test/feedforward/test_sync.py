"""Unit tests of the stamp synchroniser (stewart_dynamics.feedforward.sync), no ROS."""

import itertools

import pytest

from stewart_dynamics.feedforward.sync import (
    DROP_OVERFLOW,
    DROP_SUPERSEDED,
    DROP_TIMEOUT,
    REJECT_DUPLICATE_STAMP,
    REJECT_STAMP_BACKWARDS,
    StampSynchronizer,
)

PARTS = ('pose', 'twist', 'accel')
MS = 1_000_000


def make(capacity=10, timeout_ns=500 * MS):
    return StampSynchronizer(PARTS, capacity, timeout_ns)


@pytest.mark.parametrize('order', list(itertools.permutations(PARTS)))
def test_any_arrival_order_completes_once(order):
    s = make()
    results = [s.add(p, 100, f'{p}-value', now_ns=k) for k, p in enumerate(order)]
    assert [r.complete for r in results[:2]] == [None, None]
    stamp, parts = results[2].complete
    assert stamp == 100
    assert list(parts) == list(PARTS)  # canonical order, whatever the arrival order
    assert parts == {p: f'{p}-value' for p in PARTS}
    assert all(r.rejected is None and not r.dropped for r in results)
    assert s.pending_count == 0 and s.last_completed_ns == 100


def test_interleaved_stamps_complete_in_arrival_order():
    s = make()
    seq = [('accel', 1), ('accel', 2), ('pose', 2), ('pose', 1), ('twist', 1), ('twist', 2)]
    done = [r.complete[0] for r in (s.add(p, st, None, 0) for p, st in seq) if r.complete]
    assert done == [1, 2]


def test_newer_completion_supersedes_older_partials_only():
    s = make()
    s.add('pose', 1, None, 0)
    s.add('pose', 3, None, 0)
    s.add('pose', 2, None, 0)
    s.add('twist', 2, None, 0)
    r = s.add('accel', 2, None, 0)
    assert r.complete[0] == 2
    assert [(d.stamp_ns, d.reason, d.parts) for d in r.dropped] == [
        (1, DROP_SUPERSEDED, ('pose',))
    ]
    assert s.pending_stamps() == [3]


def test_duplicate_part_and_duplicate_stamp_rejected():
    s = make()
    s.add('pose', 5, 'first', 0)
    r = s.add('pose', 5, 'second', 0)
    assert r.rejected == REJECT_DUPLICATE_STAMP
    s.add('twist', 5, None, 0)
    _, parts = s.add('accel', 5, None, 0).complete
    assert parts['pose'] == 'first'  # the duplicate did not overwrite
    for p in PARTS:  # the whole triple again
        assert s.add(p, 5, None, 0).rejected == REJECT_DUPLICATE_STAMP
    assert s.pending_count == 0


def test_stamp_backwards_rejected():
    s = make()
    for p in PARTS:
        s.add(p, 10, None, 0)
    assert s.add('twist', 9, None, 0).rejected == REJECT_STAMP_BACKWARDS
    assert s.pending_count == 0


def test_timeout_by_receive_time_on_add_and_on_expire():
    s = make(timeout_ns=100 * MS)
    s.add('pose', 1, None, now_ns=0)
    s.add('pose', 2, None, now_ns=50 * MS)
    assert s.expire(100 * MS) == ()  # exactly the timeout: kept
    drops = s.expire(101 * MS)
    assert [(d.stamp_ns, d.reason) for d in drops] == [(1, DROP_TIMEOUT)]
    r = s.add('twist', 3, None, now_ns=151 * MS)
    assert [(d.stamp_ns, d.reason) for d in r.dropped] == [(2, DROP_TIMEOUT)]
    assert s.pending_stamps() == [3]


def test_late_part_of_timed_out_stamp_starts_a_new_partial():
    s = make(timeout_ns=10)
    s.add('pose', 1, None, 0)
    r = s.add('twist', 1, None, 100)
    assert [d.reason for d in r.dropped] == [DROP_TIMEOUT] and r.complete is None
    assert s.pending_stamps() == [1]


def test_overflow_drops_oldest_stamp():
    s = make(capacity=3)
    drops = []
    for st in (5, 1, 7, 3):
        drops += s.add('pose', st, None, 0).dropped
    assert [(d.stamp_ns, d.reason) for d in drops] == [(1, DROP_OVERFLOW)]
    assert s.pending_stamps() == [3, 5, 7]
    r = s.add('pose', 2, None, 0)  # the new stamp is the oldest: it is the one dropped
    assert [(d.stamp_ns, d.reason) for d in r.dropped] == [(2, DROP_OVERFLOW)]


def test_flood_is_bounded():
    s = make(capacity=50)
    dropped = 0
    for st in range(10_000):
        dropped += len(s.add('pose', st, None, 0).dropped)
    assert s.pending_count == 50 and dropped == 10_000 - 50


def test_configure_shrinks_and_validates():
    s = make(capacity=10)
    for st in range(6):
        s.add('accel', st, None, 0)
    drops = s.configure(4, 100)
    assert [d.stamp_ns for d in drops] == [0, 1] and s.pending_count == 4
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError):
            s.configure(bad, 100)
    with pytest.raises(ValueError):
        s.configure(3, 0)


def test_unknown_part_and_bad_parts():
    with pytest.raises(ValueError):
        make().add('wrench', 1, None, 0)
    with pytest.raises(ValueError):
        StampSynchronizer(('a', 'a'), 1, 1)


def test_clear_forgets_last_stamp():
    s = make()
    for p in PARTS:
        s.add(p, 10, None, 0)
    s.clear()
    assert s.last_completed_ns is None
    assert s.add('pose', 5, None, 0).rejected is None


def test_missing_parts_of_a_partial():
    s = make()
    assert s.missing(5) == ()  # nothing pending
    s.add('twist', 5, None, 0)
    assert s.missing(5) == ('pose', 'accel')  # part order, whatever the arrival order
    s.add('accel', 5, None, 0)
    assert s.missing(5) == ('pose',) and s.missing(6) == ()
    s.add('pose', 5, None, 0)
    assert s.missing(5) == ()  # complete: no longer pending
