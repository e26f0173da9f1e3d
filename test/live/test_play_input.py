"""
The bag side of a live play, offline: records, the stamps they carry, the namespace, the tallies.

The player publishes what :class:`PlayInput` yields; this checks it against the per-message reading
(``read_messages`` and the stamps each message carries) and checks :class:`PlayTally`'s figures
against sets, without DDS.
"""

from bag_messages import multidof_messages, setpoint_messages, write_bag
import numpy as np

from stewart_dynamics import bags
from stewart_dynamics.feedforward import stamps, topics
from stewart_dynamics.live.play_input import PlayInput, PlayTally
from stewart_dynamics.trajectories.paper import paper_trajectory

PARTS = bags.topic_map(topics.SETPOINT_PARTS)
TRAJ = bags.topic_map((topics.TRAJECTORY,))


def carried(m, wanted):
    """Return the stamps a decoded message carries, as the player always counted them."""
    if wanted[m.topic].part:
        return [stamps.to_ns(m.msg.header.stamp)]
    start = stamps.to_ns(m.msg.header.stamp)
    return [] if start == 0 else [start + stamps.to_ns(p.time_from_start) for p in m.msg.points]


def test_records_and_stamps_are_those_of_the_messages(tmp_path):
    s = paper_trajectory(100.0, 1.0)
    zero = paper_trajectory(100.0, 0.2, start_ns=0)
    bag = write_bag(
        tmp_path / 'mixed',
        {**PARTS, **TRAJ},
        sorted(
            list(setpoint_messages(s.select(slice(0, 50))))
            + list(multidof_messages(s.select(slice(50, None)), 7))
            + [(t, s.stamps[-1] + 1, m) for t, _, m in multidof_messages(zero)],
            key=lambda e: e[1],
        ),
    )
    with PlayInput(bag, chunk_records=13) as src:
        assert src.namespace == '' and src.total == 50 * 3 + 8 + 1
        got = [
            (c.names[i], int(c.log_time[i]), c.data[i],
             c.stamps[c.offsets[i]:c.offsets[i + 1]].tolist())
            for c in src.chunks() for i in range(len(c))
        ]  # fmt: skip
        wanted = src.wanted
    ref = [(m.topic, m.log_time, m.data, carried(m, wanted)) for m in bags.read_messages(bag)]
    assert got == ref
    assert got[-1][3] == []  # a zero-stamp trajectory: the node stamps it


def test_the_namespace_of_the_bag_or_the_root(tmp_path):
    s = paper_trajectory(100.0, 0.2)
    ns_bag = write_bag(
        tmp_path / 'ns',
        bags.topic_map(topics.SETPOINT_PARTS, '/hexapod'),
        setpoint_messages(s, namespace='/hexapod'),
    )
    root_bag = write_bag(tmp_path / 'root', PARTS, setpoint_messages(s))
    with PlayInput(ns_bag, 'hexapod') as src:
        assert src.namespace == '/hexapod'
        assert set(src.wanted) == {topics.absolute(t, '/hexapod') for t in topics.SETPOINT_PARTS}
    with PlayInput(root_bag, '/hexapod') as src:  # recorded without one, played to a node in one
        assert src.namespace == '' and set(src.wanted) == set(PARTS)


def test_the_tally():
    t = PlayTally()

    class Chunk:
        def __init__(self, st, offsets):
            self.stamps, self.offsets = np.array(st), np.array(offsets)

        def __len__(self):
            return len(self.offsets) - 1

    t.sent(Chunk([1, 1, 2, 2, 3, 4], [0, 1, 2, 3, 4, 5, 6]), [10, 11, 12, 13, 14, 15])
    t.sent(Chunk([5, 6, 7], [0, 3]), [20])
    t.received(np.array([2, 1, 2, 9]), np.array([30, 31, 32, 33]))
    r = t.results()
    assert r['sent'].tolist() == [1, 2, 3, 4, 5, 6, 7] and t.messages == 7
    assert r['unanswered'] == [3, 4, 5, 6, 7] and r['unexpected'] == [9]
    assert r['duplicates'] == [2]
    assert r['latencies_ns'].tolist() == [31 - 11, 30 - 13]  # first answer - last publish
