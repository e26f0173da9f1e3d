"""
A setpoint bag with one of each kind of bad setpoint mixed in, and what the node makes of it.

Used by test_cli.py (offline replay: the counts by reason, the answered stamps) and by
test_cli_live.py (the parity of replay and play through the live node). Built from the paper
trajectory at 100 Hz (setpoints k = 0..100, 10 ms apart, log time = stamp) on the three setpoint
topics, followed by one MultiDOFJointTrajectory message of 11 points:

====  ==============================================================  ===========================
k     what                                                            the node's count
====  ==============================================================  ===========================
5     position x = NaN                                                rejected.non_finite
10    quaternion scaled by 2                                          rejected.bad_quaternion
15    accel in frame ``world``                                        rejected.wrong_frame
20    no accel: never completes; 21 completes 10 ms later             dropped.superseded
24+   the three messages of 24 again, 5 ms later                      rejected.duplicate_stamp x3
29+   the three messages of 12 again, 5 ms after 29                   rejected.stamp_backwards x3
35    z = 0.2 m: legs outside leg_length_limits                       rejected.leg_length_limits
40    its pose twice                                                  rejected.duplicate_stamp
45    only the pose, then 1 s without messages (> sync.timeout)       dropped.timeout
50    a platform anchor on its base anchor: a leg of length zero      rejected.model_error
55    rotated 89.75 deg about z at z = 0.8 m (near a singularity)     rejected.conditioning
100   no accel, last of the three topics: dropped when time passes    dropped.timeout
T3    trajectory point without velocity                               rejected.malformed
T6    trajectory point with position y = inf                          rejected.non_finite
====  ==============================================================  ===========================

Every other setpoint (92 of the three topics, 9 trajectory points) is answered once. Events of the
same kind are separated by at least 5 ms of log time and no gap is near sync.timeout (0.5 s), so
that the outcome does not depend on the order in which DDS delivers messages of different topics
published together, nor on the phase of the node's diagnostics timer.
"""

import copy
import math
from pathlib import Path

from bag_messages import multidof_messages, setpoint_messages, write_bag
import numpy as np

from stewart_dynamics import bags
from stewart_dynamics.feedforward import topics
from stewart_dynamics.model.kinematics import quaternion_to_rotation
from stewart_dynamics.model.parameters import PlatformParameters
from stewart_dynamics.trajectories.paper import paper_trajectory

#: Counts by /diagnostics key the node reports for the bag (every other key: 0).
EXPECTED_COUNTS = {
    'rejected.wrong_frame': 1,
    'rejected.non_finite': 2,
    'rejected.bad_quaternion': 1,
    'rejected.malformed': 1,
    'rejected.duplicate_stamp': 4,
    'rejected.stamp_backwards': 3,
    'rejected.model_error': 1,
    'rejected.leg_length_limits': 1,
    'rejected.conditioning': 1,
    'dropped.timeout': 2,
    'dropped.superseded': 1,
}
#: Setpoints of the three topics that get no output, and trajectory points that get none.
UNANSWERED = (5, 10, 15, 20, 35, 45, 50, 55, 100)
UNANSWERED_POINTS = (3, 6)
MS = 1_000_000


def _rows(batch):
    """Group setpoint_messages() by setpoint: [[pose, twist, accel], ...] as mutable lists."""
    msgs = [list(m) for m in setpoint_messages(batch)]
    return [msgs[3 * k:3 * k + 3] for k in range(len(batch))]


def bad_setpoint_bag(path, start_ns=1_700_000_000 * 10**9):
    """
    Write the bag to ``path``; return ``(path, answered stamps)``.

    ``start_ns``: in the past (2023): played live, the node's clock (the wall clock) is past every
    trajectory point, as the log time is offline (the trajectory message comes 1 s after its
    points), so both publish the points at once and count them as ``late_points``.

    ``answered``: the sorted stamps [ns] the node answers (each once).
    """
    params = PlatformParameters.default()
    base = paper_trajectory(100.0, 1.0, start_ns=start_ns)
    stamps = base.stamps.tolist()
    rows = _rows(base)
    pose, accel = 0, 2  # indices of the parts in a row (twist is 1)

    def entry(k, part):
        return rows[k][part][2]

    entry(5, pose)['pose']['position']['x'] = math.nan
    q = entry(10, pose)['pose']['orientation']
    for c in 'xyzw':
        q[c] *= 2.0
    entry(15, accel)['header'] = dict(entry(15, accel)['header'], frame_id='world')
    del rows[20][accel]
    entry(35, pose)['pose']['position']['z'] = 0.2
    rows[40].insert(1, copy.deepcopy(rows[40][pose]))
    rows[45] = rows[45][:1]
    q50 = base.orientation[50:51]
    p50 = params.base_anchors[0] - quaternion_to_rotation(q50)[0] @ params.platform_anchors[0]
    entry(50, pose)['pose']['position'] = dict(zip('xyz', p50.tolist()))
    half = math.radians(89.75) / 2
    # at z = 0.8 m the joint angles (41 deg) are within joint_limits: refused for conditioning
    entry(55, pose)['pose']['position'] = {'x': 0.0, 'y': 0.0, 'z': 0.8}
    entry(55, pose)['pose']['orientation'] = {
        'x': 0.0, 'y': 0.0, 'z': math.sin(half), 'w': math.cos(half)
    }  # fmt: skip
    del rows[100][accel]

    messages = []
    shift = 0
    for k, row in enumerate(rows):
        if k == 46:
            shift = 1000 * MS  # one second without messages after the lone pose of 45
        for topic, _, msg in row:
            messages.append((topic, stamps[k] + shift, msg))
        if k == 24:
            messages += [(t, stamps[24] + shift + 5 * MS, copy.deepcopy(m)) for t, _, m in row]
        if k == 29:
            messages += [
                (t, stamps[29] + shift + 5 * MS, copy.deepcopy(m)) for t, _, m in _rows(base)[12]
            ]
    points = paper_trajectory(100.0, 1.0, start_ns=stamps[-1] + 10 * MS).select(slice(0, 11))
    topic, _, traj = next(multidof_messages(points, points_per_message=len(points)))
    traj['points'][3]['velocities'] = []
    traj['points'][6]['transforms'][0]['translation']['y'] = math.inf
    messages.append((topic, messages[-1][1] + 10 * MS, traj))

    table = topics.SETPOINT_PARTS + (topics.TRAJECTORY,)
    out = write_bag(Path(path), bags.topic_map(table), messages)
    answered = sorted(
        [s for k, s in enumerate(stamps) if k not in UNANSWERED]
        + [s for j, s in enumerate(points.stamps.tolist()) if j not in UNANSWERED_POINTS]
    )
    return out, answered


def nonzero(counts):
    """Return the non-zero entries of a counts dict."""
    return {k: n for k, n in counts.items() if n}


def printed_counts(text):
    """Return the counts ``  rejected.<reason>: n`` / ``  dropped.<reason>: n`` printed in text."""
    import re

    return {
        m.group(1): int(m.group(2))
        for m in re.finditer(r'^\s+((?:rejected|dropped)\.\w+): (\d+)', text, re.MULTILINE)
    }


def printed_events(text):
    """Return the stream events of the line ``  stream events: late_points 3, ...`` in text."""
    import re

    m = re.search(r'^\s+stream events: (.*)$', text, re.MULTILINE)
    if m is None:
        return {}
    return {k: int(n) for k, n in (item.split() for item in m.group(1).split(', '))}


def leg_rows(text):
    """Return the six sizing rows printed in ``text`` as {leg: [six numbers]}."""
    import re

    out = {}
    for m in re.finditer(
        r'^\s+([1-6])\s+(\S+)\.\.(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s*$', text, re.MULTILINE
    ):
        out[int(m.group(1))] = [float(x) for x in m.groups()[1:]]
    return out


def expected_leg_rows(lengths, rates, forces):
    """Return the six sizing rows computed here, independently: {leg: [six numbers]}."""
    lengths, rates, forces = (np.asarray(x, dtype=float) for x in (lengths, rates, forces))
    return {
        i + 1: [
            lengths[:, i].min(),
            lengths[:, i].max(),
            np.abs(forces[:, i]).max(),
            math.sqrt(float(np.mean(forces[:, i] ** 2))),
            np.abs(forces[:, i] * rates[:, i]).max(),
            np.abs(rates[:, i]).max(),
        ]
        for i in range(6)
    }


def assert_sizing_rows(text, lengths, rates, forces):
    """Check all six printed sizing rows against per-leg values computed from the outputs."""
    got = leg_rows(text)
    want = expected_leg_rows(lengths, rates, forces)
    assert sorted(got) == [1, 2, 3, 4, 5, 6], text
    decimals = (4, 4, 3, 3, 4, 4)  # as printed: lengths .4f, forces .3f, power and rate .4f
    for leg in range(1, 7):
        for value, expected, d in zip(got[leg], want[leg], decimals):
            assert value == round(expected, d) or abs(value - expected) <= 0.5 * 10**-d, (
                leg, value, expected
            )
