"""
The pipeline's batched feed (add_parts) decides exactly as one add_part per message.

Streams of part messages, clean and damaged in every way the synchroniser and the stamp order
care about (a part missing, repeated, late, out of order, a stamp going back, setpoints
interleaved, a pause longer than sync.timeout, a wrong frame, non-finite numbers), are fed once
message by message and once through ``add_parts`` in chunks of random sizes; the outputs (stamps
and every model field, bit for bit), the counts by reason and the refusals (reason, detail,
stamp, in order) must be the same. The bag of bad setpoints of test_cli.py is one of the streams.
"""

from pathlib import Path

from bad_setpoints import bad_setpoint_bag
import numpy as np
import pytest

from stewart_dynamics import bags
from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.batching import regular_runs, regular_triples
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.feedforward.pipeline import FeedforwardPipeline
from stewart_dynamics.feedforward.setpoints import PART_SLICES, part_values, PARTS, Setpoint
from stewart_dynamics.trajectories.paper import paper_trajectory

PARAMS = Path(__file__).resolve().parents[2] / 'config' / 'stewart_platform.yaml'
MS = 1_000_000


@pytest.fixture(scope='module')
def config():
    return load_config(PARAMS)


def part_stream(batch, frame='stewart_base'):
    """Return the part messages of a batch as lists: [part, stamp, frame, values(7), now]."""
    out = []
    for s, v in zip(batch.stamps.tolist(), batch.values):
        for p, part in enumerate(PARTS):
            sl = PART_SLICES[part]
            row = np.zeros(7)
            row[:sl.stop - sl.start] = v[sl]
            out.append([p, s, frame, row, s])
    return out


def run_single(config, msgs):
    pipe = FeedforwardPipeline(config)
    outs = []
    for k, (p, s, f, v, now) in enumerate(msgs):
        part = PARTS[p]
        width = PART_SLICES[part].stop - PART_SLICES[part].start
        pipe.add_part(part, s, f, tuple(v[:width].tolist()), now)
        if k % 50 == 49:
            outs.append(pipe.compute())
    outs.append(pipe.compute())
    return pipe, outs


def feed_parts(pipe, chunk):
    """Feed the part messages ``chunk`` (as :func:`part_stream` gives them) in one add_parts."""
    pipe.add_parts(
        np.array([m[0] for m in chunk]),
        np.array([m[1] for m in chunk], dtype=np.int64),
        [m[2] for m in chunk],
        np.array([m[3] for m in chunk]).reshape(-1, 7),
        np.array([m[4] for m in chunk], dtype=np.int64),
    )


def run_batched(config, msgs, rng):
    pipe = FeedforwardPipeline(config)
    add_block = pipe._add_block
    pipe.blocks = 0

    def counting(*args):
        pipe.blocks += 1
        add_block(*args)

    pipe._add_block = counting
    outs = []
    i = 0
    while i < len(msgs):
        k = int(rng.integers(1, 400))
        chunk = msgs[i:i + k]
        feed_parts(pipe, chunk)
        outs.append(pipe.compute())
        i += k
    return pipe, outs


def joined(outs):
    outs = [o for o in outs if len(o)]
    if not outs:
        return np.zeros(0, dtype=np.int64), {}
    fields = {
        name: np.concatenate([getattr(o.result, name) for o in outs])
        for name in outs[0].result.__dataclass_fields__
        if getattr(outs[0].result, name) is not None  # not requested by the configuration
    }
    return np.concatenate([o.stamps for o in outs]), fields


def by_reason(refusals):
    out = {}
    for r in refusals:
        out.setdefault((r.dropped, r.reason), []).append(r)
    return out


def assert_same(config, msgs, seed=0):
    single, a = run_single(config, msgs)
    batched, b = run_batched(config, msgs, np.random.default_rng(seed))
    sa, fa = joined(a)
    sb, fb = joined(b)
    np.testing.assert_array_equal(sa, sb)
    assert fa.keys() == fb.keys()
    for name in fa:  # bit for bit (NaN included)
        np.testing.assert_array_equal(fa[name].view(np.uint8), fb[name].view(np.uint8))
    assert single.statistics.counts() == batched.statistics.counts()
    # compute() runs at other points in the two streams, so refusals of the synchroniser and of
    # the checks interleave differently; per reason they come in the same order
    assert by_reason(single.take_refusals()) == by_reason(batched.take_refusals())
    assert single.pending_count == batched.pending_count
    assert batched.blocks > 0  # the batched path was taken, not only the per-message one
    return sa, single.statistics.counts()


def test_a_clean_stream_goes_through_blocks(config):
    msgs = part_stream(paper_trajectory(500.0, 2.0))
    stamps_, counts = assert_same(config, msgs)
    assert len(stamps_) == len(msgs) // 3
    assert not any(n for k, n in counts.items() if k.startswith(('rejected.', 'dropped.')))
    parts = np.array([m[0] for m in msgs])
    st = np.array([m[1] for m in msgs])
    runs = regular_runs(parts, st, st, config.sync_timeout_ns)
    assert runs[0] == len(msgs) // 3  # one run covers the whole stream


def damaged(rng, base, n_events=40):
    """Return a stream of parts with random damage of every kind the synchroniser and order see."""
    msgs = part_stream(base)
    for _ in range(n_events):
        kind = rng.integers(0, 10)
        i = int(rng.integers(0, len(msgs) - 6))
        if kind == 0:  # a part missing
            del msgs[i]
        elif kind == 1:  # a part repeated
            msgs.insert(i + 1, [*msgs[i][:4], msgs[i][4] + 1])
        elif kind == 2:  # two neighbours swapped (order inside or across setpoints)
            msgs[i], msgs[i + 1] = msgs[i + 1], msgs[i]
        elif kind == 3:  # a stamp going back (a copy of an older setpoint's part)
            old = msgs[max(0, i - int(rng.integers(3, 30)))]
            msgs.insert(i, [old[0], old[1], old[2], old[3], msgs[i][4]])
        elif kind == 4:  # a pause longer than sync.timeout before this message
            for m in msgs[i:]:
                m[4] += 600 * MS
        elif kind == 5:  # a wrong frame
            msgs[i][2] = 'world'
        elif kind == 6:  # non-finite numbers
            msgs[i][3] = msgs[i][3].copy()
            msgs[i][3][0] = np.nan
        elif kind == 7:  # the same stamp twice in a row, whole setpoint
            msgs[i + 3:i + 3] = [[*m[:4], m[4] + 1] for m in msgs[i:i + 3]]
        elif kind == 8:  # a part arriving 0.4 s late (inside the timeout), others go on
            late = msgs.pop(i)
            j = min(len(msgs), i + 6)
            msgs.insert(j, [*late[:4], msgs[j - 1][4]])
        else:  # interleaved setpoints: pose of the next before the accel of this one
            msgs[i + 2], msgs[i + 3] = msgs[i + 3], msgs[i + 2]
    return msgs


@pytest.mark.parametrize('seed', range(8))
def test_damaged_streams_decide_the_same(config, seed):
    rng = np.random.default_rng(seed)
    msgs = damaged(rng, paper_trajectory(200.0, 1.5, start_ns=(1 + seed) * 10**18))
    _, counts = assert_same(config, msgs, seed)
    assert any(n for k, n in counts.items() if k.startswith(('rejected.', 'dropped.')))


def test_small_capacity_and_timeout(config):
    import dataclasses

    small = dataclasses.replace(config, sync_capacity=1, sync_timeout_ns=3 * MS)
    rng = np.random.default_rng(42)
    msgs = damaged(rng, paper_trajectory(500.0, 1.0))
    for m in msgs[100:]:  # parts of one setpoint 2 ms apart: some wait longer than 3 ms
        m[4] += 2 * MS * (m[0])
    assert_same(small, msgs)


def test_the_bag_of_bad_setpoints_decides_the_same(tmp_path, config):
    bag, _ = bad_setpoint_bag(tmp_path / 'bad')
    index = {topics.absolute(t): p for p, t in enumerate(topics.SETPOINT_PARTS)}
    msgs = []
    for m in bags.read_messages(bag):
        if m.topic not in index:
            continue
        p = index[m.topic]
        part = PARTS[p]
        v = np.zeros(7)
        vals = part_values(part, m.msg)
        v[:len(vals)] = vals
        s = m.msg.header.stamp.sec * 10**9 + m.msg.header.stamp.nanosec
        msgs.append([p, s, m.msg.header.frame_id, v, m.log_time])
    _, counts = assert_same(config, msgs)
    assert counts['rejected.duplicate_stamp'] == 4


@pytest.mark.parametrize('back', [1, 2])
def test_a_run_that_starts_at_or_before_the_last_stamp_decides_as_add_part(config, back):
    """
    A stream that repeats its last ``back`` setpoints (a resent batch) and goes on.

    The repeated run of triples starts at the last completed stamp (or before it): a duplicate
    or an old stamp, not a block; add_parts must refuse what add_part refuses.
    """
    msgs = part_stream(paper_trajectory(500.0, 0.4))
    cut = 3 * 100
    resent = msgs[:cut] + [list(m) for m in msgs[cut - 3 * back:cut]] + msgs[cut:]
    _, counts = assert_same(config, resent)
    assert counts['rejected.duplicate_stamp'] + counts['rejected.stamp_backwards'] == 3 * back


def test_a_run_that_starts_at_a_released_point_stamp_decides_as_add_part(config):
    """
    Plan points stamped exactly as setpoints of the stream, due before their parts arrive.

    Received 1 ms after their stamps, the parts of setpoint k come after the plan point of the
    same stamp was released: the run of triples from k starts at the last accepted stamp (a
    duplicate), so it is no block; add_parts must refuse setpoint k as add_part does.
    """
    from test_pipeline import trajectory

    batch = paper_trajectory(500.0, 0.3)
    msgs = part_stream(batch)
    for m in msgs:
        m[4] += MS
    st = batch.stamps
    held = [Setpoint(int(st[k]), tuple(batch.values[k].tolist()), ('stewart_base',) * 3)
            for k in (20, 90)]
    start = int(st[0]) - 10 * MS
    single, a = _feed_with_a_held_plan(config, msgs, trajectory(held, start), start, False)
    batched, b = _feed_with_a_held_plan(config, msgs, trajectory(held, start), start, True,
                                        rng=np.random.default_rng(4))
    np.testing.assert_array_equal(joined(b)[0], joined(a)[0])
    assert batched.statistics.counts() == single.statistics.counts()
    assert single.statistics.counts()['rejected.duplicate_stamp'] == 2  # setpoints 20, 90


def _feed_with_a_held_plan(config, msgs, plan_msg, start_ns, batched, rng=None):
    """
    Hold ``plan_msg`` at ``start_ns``, then feed ``msgs`` (now = log time).

    Per message: release the points due first, then add_part (the caller's contract); batched:
    add_parts in random chunks. One compute() per 40 messages and at the end.
    """
    pipe = FeedforwardPipeline(config)
    pipe.add_trajectory(plan_msg, start_ns, now_ns=start_ns)
    outs, i = [], 0
    while i < len(msgs):
        k = int(rng.integers(1, 120)) if batched else 1
        chunk = msgs[i:i + k]
        if batched:
            feed_parts(pipe, chunk)
        else:
            p, st, fr, v, now = chunk[0]
            pipe.release(now)
            width = PART_SLICES[PARTS[p]].stop - PART_SLICES[PARTS[p]].start
            pipe.add_part(PARTS[p], st, fr, tuple(v[:width].tolist()), now)
        i += k
        if batched or i % 40 == 0:
            outs.append(pipe.compute())
    pipe.release_all()
    outs.append(pipe.compute())
    return pipe, outs


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_held_trajectory_points_due_mid_batch_decide_as_add_part(config, seed):
    """
    Nine plan points due between the parts' stamps, inside add_parts' chunks and blocks.

    add_parts must release each point before the first part received after it is due, exactly as
    one add_part per message after a release: same outputs, bit for bit, and no refusal.
    """
    from test_pipeline import trajectory

    batch = paper_trajectory(500.0, 0.5)
    msgs = part_stream(batch)
    for m in msgs:
        m[4] -= MS  # received 1 ms before their stamps (2 ms apart)
    st = batch.stamps
    # runs of points, mid-run and near the end; each due exactly when setpoint k's parts arrive
    # (1 ms before it) or 0.5 ms before that, between them
    where = [3, 40, 41, 42, 117, 118, 180, 230, 248]
    held = [Setpoint(int(st[k]) - MS - (MS // 2) * (j % 2), tuple(batch.values[k].tolist()),
                     ('stewart_base',) * 3) for j, k in enumerate(where)]
    start = int(st[0]) - 10 * MS
    plan_msg = trajectory(held, start)
    single, a = _feed_with_a_held_plan(config, msgs, plan_msg, start, batched=False)
    batched, b = _feed_with_a_held_plan(config, msgs, plan_msg, start, batched=True,
                                        rng=np.random.default_rng(seed))
    sa, fa = joined(a)
    sb, fb = joined(b)
    assert len(sa) == len(batch) + 9 and set(sa.tolist()) >= {h.stamp_ns for h in held}
    np.testing.assert_array_equal(sb, sa)
    for name in fa:
        np.testing.assert_array_equal(fb[name].view(np.uint8), fa[name].view(np.uint8))
    assert single.take_refusals() == [] and batched.take_refusals() == []
    assert batched.statistics.counts() == single.statistics.counts()


def test_regular_triples_needs_the_three_parts_of_one_stamp_in_time():
    parts = np.array([0, 1, 2, 2, 1, 0, 0, 0, 1, 2])
    st = np.array([1, 1, 1, 2, 2, 2, 3, 3, 3, 3])
    now = np.array([0, 0, 0, 0, 0, 10, 20, 20, 20, 20])
    got = regular_triples(parts, st, now, timeout_ns=5)
    assert got.tolist() == [1, 0, 0, 0, 0, 0, 0, 1, 0, 0]
    assert regular_triples(parts, st, now, timeout_ns=10)[3]
