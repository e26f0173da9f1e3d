"""
Replay at the speed of the disk (issue 9): every bag shape, the namespace, the safety rule, memory.

* Every shape of test/support/bag_shapes.py (rosbag2 mcap and sqlite3, split, bare .mcap with zstd,
  lz4 or no compression, message-compressed) replays to the same outputs, bit for bit, as the bag
  this package writes; an unfinished .mcap replays what it holds and warns (exit 0).
* ``--namespace NS`` reads ``NS/platform/...`` only and writes ``NS/legs/...``.
* The streaming replay (chunks, the batched feed) equals the per-message replay on the bag of bad
  setpoints: stamps, values, counts by reason.
* An output that is the input, inside it or containing it is refused (exit 2), the input
  untouched; a closed stdout ends the command quietly.
* Peak RSS of a replay does not grow with the bag's length (subprocesses, bounded in time).
* ``motor_feedforward=True`` writes /motors/feedforward from the core's motor fields.
"""

import hashlib
import os
from pathlib import Path
import subprocess
import sys

from bad_setpoints import bad_setpoint_bag, printed_counts
from bag_messages import setpoint_messages, write_bag
from bag_shapes import (
    as_series,
    make_shape,
    records,
    SHAPES,
    three_topics,
    write_bagwriter,
    write_mcap,
)
import numpy as np
import pytest

from stewart_dynamics import bags, cli
from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.offline.replay import replay_bag, replay_messages
from stewart_dynamics.trajectories.paper import paper_trajectory

REPO = Path(__file__).resolve().parents[2]
PARAMS = REPO / 'config' / 'stewart_platform.yaml'
EXE = Path(sys.executable).parent / 'stewart-dynamics'


def run(*argv):
    return cli.main([str(a) for a in argv])


@pytest.fixture(scope='module')
def trajectory():
    return paper_trajectory(500.0, 4.0)  # 2001 setpoints: several chunks of every kind


@pytest.fixture(scope='module')
def config():
    return load_config(PARAMS)


@pytest.fixture(scope='module')
def reference(tmp_path_factory, trajectory, config):
    """Return the outputs of the bag this package writes (BagWriter, zstd), checked on the core."""
    tmp = tmp_path_factory.mktemp('ref')
    bag = write_bagwriter(tmp / 'in', records(as_series(trajectory)), three_topics())
    summary = replay_bag(bag, config, tmp / 'out')
    ff = bags.read_feedforward(tmp / 'out')
    r = config.model.inverse_dynamics(*trajectory.model_inputs())
    np.testing.assert_array_equal(ff.stamps, trajectory.stamps)
    np.testing.assert_allclose(ff.forces, r.forces, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(ff.lengths, r.lengths, rtol=0, atol=1e-12)
    assert summary.published == len(trajectory) and summary.warnings == []
    return ff


def assert_same_outputs(ff, ref):
    np.testing.assert_array_equal(ff.stamps, ref.stamps)
    for name in ('lengths', 'rates', 'forces', 'effort_commands'):
        np.testing.assert_array_equal(getattr(ff, name), getattr(ref, name))
    assert ff.names == ref.names and ff.frame_ids == ref.frame_ids


@pytest.mark.parametrize('shape', SHAPES)
def test_every_shape_replays_to_the_same_outputs(tmp_path, trajectory, config, reference, shape):
    bag = make_shape(shape, tmp_path, records(as_series(trajectory)), three_topics())
    out = tmp_path / 'out.mcap'
    summary = replay_bag(bag, config, out, keep_outputs=False)
    assert summary.warnings == [] and summary.published == len(trajectory)
    assert summary.setpoints == len(trajectory) and summary.messages == 3 * len(trajectory)
    assert summary.stamps.size == 0  # not kept
    assert_same_outputs(bags.read_feedforward(out), reference)


def test_an_unfinished_mcap_replays_what_it_holds_and_warns(
    tmp_path, trajectory, reference, capsys
):
    full = write_mcap(
        tmp_path / 'full.mcap', records(as_series(trajectory)), three_topics(), 'zstd', 16 * 1024
    )
    cut = tmp_path / 'cut.mcap'
    data = full.read_bytes()
    cut.write_bytes(data[:int(len(data) * 0.6)])  # a recorder killed: no summary, a cut chunk
    capsys.readouterr()
    assert run('replay', cut, '--params', PARAMS, '--output', tmp_path / 'out') == 0
    cap = capsys.readouterr()
    warning = [line for line in cap.err.splitlines() if 'warning' in line]
    assert len(warning) == 1 and 'unfinished MCAP file' in warning[0]
    assert 'recovered' in warning[0] and 'stopped at byte' in warning[0]
    ff = bags.read_feedforward(tmp_path / 'out')
    n = len(ff)
    assert 0 < n < len(trajectory)
    np.testing.assert_array_equal(ff.stamps, reference.stamps[:n])  # a prefix, same values
    np.testing.assert_array_equal(ff.forces, reference.forces[:n])


def test_namespace_reads_its_topics_and_writes_under_it(tmp_path, trajectory, reference):
    mine = as_series(trajectory)
    other = as_series(paper_trajectory(500.0, 1.0, start_ns=trajectory.stamps[0] + 7))
    recs = records(mine, '/hexapod') + records(other) + records(other, '/other')
    recs.sort(key=lambda r: r[1])
    names = {**three_topics('/hexapod'), **three_topics(), **three_topics('/other')}
    bag = write_bagwriter(tmp_path / 'ns', recs, names)
    out = tmp_path / 'out'
    argv = ['replay', bag, '--params', PARAMS, '--output', out, '--namespace', 'hexapod/']
    assert run(*argv) == 0
    assert set(bags.bag_topics(out)) == {
        '/hexapod/legs/feedforward', '/hexapod/legs/effort_command'
    }
    assert_same_outputs(bags.read_feedforward(out, '/hexapod'), reference)
    # compare and plot read the same names
    assert run('compare', out, out, '--namespace', '/hexapod') == 0
    assert run('compare', out, out) == 2  # no /legs/feedforward at the root


def _digest(path):
    path = Path(path)
    files = sorted(p for p in path.rglob('*') if p.is_file()) if path.is_dir() else [path]
    h = hashlib.sha256()
    for f in files:
        h.update(str(f.relative_to(path.parent)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def test_an_output_that_is_or_holds_the_input_is_refused(tmp_path, capsys):
    (tmp_path / 'bags').mkdir()
    d = write_bag(
        tmp_path / 'bags' / 'in',
        bags.topic_map(topics.SETPOINT_PARTS),
        setpoint_messages(paper_trajectory(100.0, 0.5)),
    )
    bare = write_bag(
        tmp_path / 'bare.mcap',
        bags.topic_map(topics.SETPOINT_PARTS),
        setpoint_messages(paper_trajectory(100.0, 0.5)),
    )
    os.symlink(bare, tmp_path / 'link.mcap')
    os.link(bare, tmp_path / 'hard.mcap')
    before = {p: _digest(p) for p in (d, bare)}
    cases = [
        (d, d),  # the input directory itself
        (d, d / 'in_0.mcap'),  # a file inside it
        (d, d / 'sub' / 'out'),  # deeper inside
        (d, tmp_path / 'bags'),  # a directory that contains it
        (d / 'in_0.mcap', d),  # the bag's own .mcap as input, its directory as output
        (bare, bare),
        (bare, tmp_path / 'link.mcap'),  # a symbolic link to the input
        (bare, tmp_path / 'hard.mcap'),  # a hard link to it
        (tmp_path / 'link.mcap', bare),
    ]
    for inp, out in cases:
        capsys.readouterr()
        assert run('replay', inp, '--params', PARAMS, '--output', out) == 2, (inp, out)
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and 'refused (input untouched)' in err, err
        assert {p: _digest(p) for p in (d, bare)} == before
    assert sorted(os.listdir(tmp_path / 'bags')) == ['in']  # no temporary left behind
    assert run('plot', bare, '--output', bare) == 2
    assert {p: _digest(p) for p in (d, bare)} == before


def test_a_closed_stdout_ends_the_command_quietly(tmp_path):
    bag = write_bag(
        tmp_path / 'in',
        bags.topic_map(topics.SETPOINT_PARTS),
        setpoint_messages(paper_trajectory(100.0, 0.5)),
    )
    cmd = [str(EXE), 'replay', str(bag), '--params', str(PARAMS), '--output', str(tmp_path / 'o')]
    r, w = os.pipe()
    os.close(r)  # the reader is gone before the first line
    p = subprocess.run(cmd, stdout=w, stderr=subprocess.PIPE, text=True, timeout=120)
    os.close(w)
    assert p.returncode == 141 and p.stderr == '', p.stderr
    assert (tmp_path / 'o').is_dir()  # the work was done; only the report had nowhere to go


def test_streaming_equals_the_per_message_replay_on_bad_setpoints(tmp_path, config):
    bag, answered = bad_setpoint_bag(tmp_path / 'bad')
    streamed = replay_bag(bag, config, tmp_path / 'ff', chunk_records=37)
    per_message = replay_messages(bags.read_messages(bag), config)
    assert streamed.counts == per_message.counts
    assert streamed.text() == per_message.text()
    assert streamed.stamps.tolist() == per_message.stamps.tolist() == answered
    for name in ('lengths', 'rates', 'accelerations', 'forces', 'condition'):
        np.testing.assert_array_equal(getattr(streamed, name), getattr(per_message, name))
    ff = bags.read_feedforward(tmp_path / 'ff')
    assert ff.stamps.tolist() == answered
    np.testing.assert_array_equal(ff.forces, streamed.forces)
    assert printed_counts(streamed.text()) == {
        k: n for k, n in streamed.counts.items() if n
    }


def test_motor_feedforward(tmp_path, config):
    s = paper_trajectory(200.0, 0.5)
    bag = write_bag(
        tmp_path / 'in', bags.topic_map(topics.SETPOINT_PARTS), setpoint_messages(s)
    )
    replay_bag(bag, config, tmp_path / 'plain')
    assert '/motors/feedforward' not in bags.bag_topics(tmp_path / 'plain')
    replay_bag(bag, config, tmp_path / 'out', motor_feedforward=True)
    msgs = [m for m in bags.read_messages(tmp_path / 'out') if m.topic == '/motors/feedforward']
    legs = bags.read_feedforward(tmp_path / 'out')
    r = config.model.inverse_dynamics(*s.model_inputs())
    assert len(msgs) == len(s)
    assert [tuple(m.msg.name) for m in msgs] == [config.params.actuator_joint_names] * len(s)
    assert [m.msg.header.stamp.sec * 10**9 + m.msg.header.stamp.nanosec for m in msgs] == (
        legs.stamps.tolist()
    )
    for field, attr in (
        ('position', 'motor_positions'),
        ('velocity', 'motor_velocities'),
        ('effort', 'motor_torques'),
    ):
        got = np.array([getattr(m.msg, field) for m in msgs])
        np.testing.assert_allclose(got, getattr(r, attr), rtol=1e-12, atol=1e-12)


RSS = (
    'import resource, sys\n'
    'from stewart_dynamics import cli\n'
    'code = cli.main(sys.argv[1:])\n'
    'print("RSS", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)\n'
    'sys.exit(code)\n'
)


def rss_bag(path, seconds):
    """Write a 1 kHz three-topic bag of valid setpoints block by block."""
    from stewart_dynamics.bags import cdr

    names = [topics.absolute(t) for t in topics.SETPOINT_PARTS]
    rng = np.random.default_rng(0)
    with bags.BagWriter(path, bags.topic_map(topics.SETPOINT_PARTS)) as w:
        for start in range(0, seconds * 1000, 10_000):
            st = 10**18 + 10**6 * np.arange(start, start + 10_000, dtype=np.int64)
            p = np.array([0.0, 0.0, 0.78]) + 0.01 * rng.normal(size=(10_000, 3))
            q = np.tile([0.0, 0.0, 0.0, 1.0], (10_000, 1))
            z = np.zeros((10_000, 3))
            w.write_rows(
                st,
                [
                    (names[0], cdr.encode_pose_stamped(st, 'stewart_base', p, q)),
                    (names[1], cdr.encode_twist_stamped(st, 'stewart_base', z, z)),
                    (names[2], cdr.encode_accel_stamped(st, 'stewart_base', z, z)),
                ],
            )
    return path


def test_replay_memory_is_flat_with_the_bag_length(tmp_path):
    peaks = {}
    for seconds in (20, 120):
        bag = rss_bag(tmp_path / f'in{seconds}', seconds)
        argv = ['replay', str(bag), '--params', str(PARAMS), '--output', str(tmp_path / 'o')]
        p = subprocess.run(
            [sys.executable, '-c', RSS] + argv, capture_output=True, text=True, timeout=300
        )
        assert p.returncode == 0, p.stderr
        assert f'{seconds * 1000} published' in p.stdout
        peaks[seconds] = int(p.stdout.split('RSS')[-1])
    growth = peaks[120] - peaks[20]
    print(f'peak RSS 20 s: {peaks[20] / 2**20:.1f} MiB, 120 s: {peaks[120] / 2**20:.1f} MiB')
    assert growth < 24 * 2**20, f'peak RSS grew by {growth / 2**20:.1f} MiB for 6x the setpoints'


def test_the_trajectory_command_streams_both_message_forms(tmp_path):
    three, traj = tmp_path / 'three', tmp_path / 'traj.mcap'
    assert run('trajectory', '--output', three, '--rate', 1000, '--duration', 25) == 0
    argv = ['--rate', 1000, '--duration', 25, '--message', 'trajectory']
    assert run('trajectory', '--output', traj, *argv, '--points-per-message', 30) == 0
    ref = paper_trajectory(1000.0, 25.0)
    for bag in (three, traj):  # blocks of 10 000 setpoints: three blocks, joined exactly
        got = bags.read_setpoints(bag)
        np.testing.assert_array_equal(got.stamps, ref.stamps)
        np.testing.assert_array_equal(got.values, ref.values)
    for bag, out in ((three, tmp_path / 'o3'), (traj, tmp_path / 'ot')):
        assert run('replay', bag, '--params', PARAMS, '--output', out) == 0
    assert run('compare', tmp_path / 'ot', tmp_path / 'o3', '--rtol', 0, '--atol', 0) == 0


def test_feed_chunk_ignores_other_topics_in_a_chunk(config):
    from stewart_dynamics.offline.replay import StreamReplay

    s = paper_trajectory(100.0, 0.3)
    recs = records(as_series(s))
    recs = [
        x for k, r in enumerate(recs) for x in ([r, ('/chatter', r[1], b'x')] if k % 2 else [r])
    ]
    names = tuple(three_topics()) + ('/chatter',)
    index = {n: k for k, n in enumerate(names)}
    chunk = bags.RecordChunk(
        names,
        tuple(three_topics().values()) + ('std_msgs/msg/String',),
        np.array([index[t] for t, _, _ in recs], dtype=np.int32),
        np.array([t for _, t, _ in recs], dtype=np.int64),
        [d for _, _, d in recs],
    )
    fast = StreamReplay(config)
    fast.feed_chunk(chunk)
    out = fast.finish()
    assert fast.messages == 3 * len(s) and fast.setpoints == len(s)
    np.testing.assert_array_equal(out.stamps, s.stamps)
