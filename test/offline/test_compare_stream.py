"""
The streaming comparison of two output bags decides as the in-memory one.

Output bags of random values are written with damage of every kind the comparison reports
(values out of tolerance, stamps missing on either side, duplicate stamps, other joint names or
frame, another number of effort commands, an exact comparison with zero tolerances); the merge
over the two streams (small chunks: many merge steps) must give the same result as
``compare_feedforward`` on the whole bags, field by field. A bag not in stamp order is compared in
memory.
"""

import numpy as np
import pytest

from stewart_dynamics import bags
from stewart_dynamics.bags import cdr
from stewart_dynamics.feedforward import topics
from stewart_dynamics.offline.compare import compare_feedforward, format_compare
from stewart_dynamics.offline.compare_stream import compare_bags

JS, EF = (topics.absolute(t) for t in topics.OUTPUTS)
NAMES = [f'leg_{i}' for i in range(1, 7)]


def write(path, stamps, values, names=None, frames='stewart_base', efforts=None):
    """Write an output bag: one JointState per stamp, ``efforts`` (M, 6) effort commands."""
    n = len(stamps)
    names = [NAMES] * n if names is None else names
    js = cdr.encode_joint_state(stamps, frames, names, values, values * 2, values * 3)
    efforts = values * 3 if efforts is None else efforts
    with bags.BagWriter(path, bags.topic_map(topics.OUTPUTS)) as w:
        w.write_batch(JS, np.maximum(stamps, 0), js)
        ef = cdr.encode_float64_multi_array(efforts)
        w.write_batch(EF, np.arange(len(ef)), ef)
    return path


def assert_same(a, b, rtol=1e-6, atol=1e-9):
    streamed = compare_bags(a, b, rtol, atol, chunk_records=97)
    whole = compare_feedforward(bags.read_feedforward(a), bags.read_feedforward(b), rtol, atol)
    assert repr(streamed) == repr(whole), (  # repr: NaN equals NaN
        format_compare(streamed, 'a', 'b', rtol, atol)
        + '\n'
        + format_compare(whole, 'a', 'b', rtol, atol)
    )
    return streamed


@pytest.fixture()
def base():
    rng = np.random.default_rng(0)
    n = 1500
    return 10**18 + 10**6 * np.arange(n, dtype=np.int64), rng.normal(size=(n, 6))


def test_equal_bags(tmp_path, base):
    st, v = base
    res = assert_same(write(tmp_path / 'a', st, v), write(tmp_path / 'b', st, v))
    assert res.ok and res.common == len(st) and res.worst['ratio'] == 0.0


def test_values_out_of_tolerance(tmp_path, base):
    st, v = base
    w = v.copy()
    w[[3, 700, 1400], [0, 5, 2]] += [1e-3, 1e-2, 5e-3]
    w[900, 1] = np.nan
    res = assert_same(write(tmp_path / 'a', st, w), write(tmp_path / 'b', st, v))
    assert res.mismatches > 3 and not res.ok
    res = assert_same(write(tmp_path / 'c', st, v), write(tmp_path / 'd', st, v), 0.0, 0.0)
    assert res.ok


def test_missing_and_duplicate_stamps(tmp_path, base):
    st, v = base
    keep = np.ones(len(st), dtype=bool)
    keep[[0, 10, 11, 500, 1499]] = False
    dup = np.sort(np.concatenate([np.flatnonzero(keep), [20, 20, 96, 97, 800]]))
    a = write(tmp_path / 'a', st[dup], v[dup] + 1e-12)
    b = write(tmp_path / 'b', st[200:], v[200:])
    res = assert_same(a, b)
    assert res.n_missing_in_a == 2 and res.n_missing_in_b > 100
    assert any('duplicate' in p for p in res.problems)
    assert any('effort_command count differs' in p for p in res.problems)


def test_names_frames_and_effort_values(tmp_path, base):
    st, v = base
    names = [NAMES] * len(st)
    names[600] = NAMES[::-1]
    frames = ['stewart_base'] * len(st)
    frames[1000] = 'world'
    efforts = v * 3
    efforts[1200, 4] += 1.0
    a = write(tmp_path / 'a', st, v, names=names, frames=frames, efforts=efforts)
    res = assert_same(a, write(tmp_path / 'b', st, v))
    assert len(res.problems) == 2 and res.worst['field'] == 'effort_command'


def test_a_bag_out_of_stamp_order_is_compared_in_memory(tmp_path, base):
    st, v = base
    order = np.arange(len(st))
    order[[100, 101]] = order[[101, 100]]
    a = write(tmp_path / 'a', st[order], v[order], efforts=v * 3)
    res = assert_same(a, write(tmp_path / 'b', st, v))
    assert res.ok
