"""
The one comparison of two output bags (a streamed merge) decides as a plain in-memory one.

Output bags of random values are written with damage of every kind the comparison reports
(values out of tolerance, stamps missing on either side, duplicate stamps, other joint names or
frame, another number of effort commands, an exact comparison with zero tolerances); the merge
over the two streams (small chunks: many merge steps) must give the same result as the plain
``compare_feedforward`` of test/support on the whole bags, field by field. A bag not in stamp order
is read whole, sorted. The motor outputs are compared like the leg outputs.
"""

import dataclasses

import numpy as np
import pytest
from reference_compare import compare_feedforward

from stewart_dynamics import bags
from stewart_dynamics.bags import cdr
from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.stamps import format_ns
from stewart_dynamics.offline.compare import compare_bags, format_compare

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
    assert streamed.compared == ['legs/effort_command'] and streamed.one_sided == {}
    whole = compare_feedforward(bags.read_feedforward(a), bags.read_feedforward(b), rtol, atol)
    whole = dataclasses.replace(whole, compared=streamed.compared)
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


def write_motors(path, stamps, values, currents, motors=True):
    """Write an output bag with the leg outputs and (``motors``) the three motor outputs."""
    table = topics.OUTPUTS + (topics.MOTOR_OUTPUTS if motors else ())
    js = cdr.encode_joint_state(stamps, 'stewart_base', [NAMES] * len(stamps), values,
                                values * 2, values * 3)
    with bags.BagWriter(path, bags.topic_map(table)) as w:
        w.write_batch(JS, stamps, js)
        w.write_batch(EF, stamps, cdr.encode_float64_multi_array(values * 3))
        if motors:
            names = [[f'motor_{i}' for i in range(1, 7)]] * len(stamps)
            w.write_batch(topics.absolute(topics.MOTOR_FEEDFORWARD), stamps,
                          cdr.encode_joint_state(stamps, 'stewart_base', names, values * 40,
                                                 values * 80, values / 40))
            w.write_batch(topics.absolute(topics.MOTOR_EFFORT_COMMAND), stamps,
                          cdr.encode_float64_multi_array(values / 40))
            w.write_batch(topics.absolute(topics.MOTOR_CURRENT_COMMAND), stamps,
                          cdr.encode_float64_multi_array(currents))
    return path


def test_the_motor_outputs_are_compared(tmp_path, base):
    st, v = base
    cur = v * 0.5
    a = write_motors(tmp_path / 'a', st, v, cur)
    res = compare_bags(a, write_motors(tmp_path / 'b', st, v, cur), 0.0, 0.0, chunk_records=97)
    assert res.ok and res.compared == [
        'legs/effort_command', 'motors/feedforward', 'motors/effort_command',
        'motors/current_command',
    ]
    bad = cur.copy()
    bad[321, 2] += 1e-3  # one current of motor 3, message 321
    res = compare_bags(a, write_motors(tmp_path / 'c', st, v, bad), 0.0, 0.0, chunk_records=97)
    assert not res.ok and res.mismatches == 1 and res.problems == []
    w = res.worst
    assert (w['field'], w['index'], w['leg'], w['stamp']) == (
        'motors/current_command', 321, 3, None
    )
    text = format_compare(res, 'a', 'c', 0.0, 0.0)
    assert 'worst error: motors/current_command motor 3 at message 321' in text
    # a motor stamp missing in B: a problem of motors/feedforward, the legs agree
    keep = np.arange(len(st)) != 50
    b = tmp_path / 'd'
    with bags.BagWriter(b, bags.topic_map(topics.OUTPUTS + (topics.MOTOR_FEEDFORWARD,))) as wr:
        wr.write_batch(JS, st, cdr.encode_joint_state(
            st, 'stewart_base', [NAMES] * len(st), v, v * 2, v * 3))
        wr.write_batch(EF, st, cdr.encode_float64_multi_array(v * 3))
        names = [[f'motor_{i}' for i in range(1, 7)]] * int(keep.sum())
        wr.write_batch(topics.absolute(topics.MOTOR_FEEDFORWARD), st[keep], cdr.encode_joint_state(
            st[keep], 'stewart_base', names, v[keep] * 40, v[keep] * 80, v[keep] / 40))
    res = compare_bags(a, b, 0.0, 0.0, chunk_records=97)
    assert res.n_missing_in_b == 0 and res.mismatches == 0
    assert res.problems == [
        f'motors/feedforward: 1 stamp(s) missing in B, first {format_ns(int(st[50]))}'
    ]
    assert res.one_sided == {'motors/effort_command': 'A', 'motors/current_command': 'A'}
    # a bag without motor outputs: they are not compared and not a mismatch
    res = compare_bags(a, write_motors(tmp_path / 'e', st, v, cur, motors=False))
    assert res.ok and res.compared == ['legs/effort_command'] and len(res.one_sided) == 3
    assert 'not compared (in one bag only): motors/feedforward (a)' in format_compare(
        res, 'a', 'e', 1e-6, 1e-9)
