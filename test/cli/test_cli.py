"""
The stewart-dynamics command, offline parts: trajectory, replay, compare, plot, bad input.

Every bag the commands write is opened with rosbags (AnyReader) and mcap_ros2.reader. The replay is
the node's pipeline fed with the bag's log time: bad setpoints inside a bag are counted by reason
(exit 0), bad files are bad input (exit 2, one line, no output).
"""

import argparse
from collections import Counter
import io
import os
from pathlib import Path
import subprocess
import sys
import types
import warnings

from bad_setpoints import (
    assert_sizing_rows,
    bad_setpoint_bag,
    EXPECTED_COUNTS,
    nonzero,
    printed_counts,
)
from bag_messages import (
    feedforward_messages,
    multidof_messages,
    resolve_mcap,
    setpoint_messages,
    write_bag,
)
import numpy as np
import pytest

from stewart_dynamics import bags, cli
from stewart_dynamics.cli import common
from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.feedforward.setpoints import SetpointBatch
from stewart_dynamics.model.model import PlatformModel
from stewart_dynamics.offline.replay import replay_bag, replay_messages
from stewart_dynamics.progress import Progress
from stewart_dynamics.trajectories.paper import paper_trajectory

with warnings.catch_warnings():
    warnings.simplefilter('ignore', DeprecationWarning)
    from mcap_ros2.reader import read_ros2_messages

REPO = Path(__file__).resolve().parents[2]
PARAMS = REPO / 'config' / 'stewart_platform.yaml'
TRAJECTORY_BAG = REPO / 'bags' / 'paper_trajectory'
GOLDEN_BAG = REPO / 'bags' / 'paper_feedforward'
SETPOINT_TOPICS = bags.topic_map(topics.SETPOINT_PARTS)
OUTPUT_TOPICS = bags.topic_map(topics.OUTPUTS)
POSE, TWIST, ACCEL, TRAJECTORY, FEEDFORWARD, EFFORT = (
    topics.absolute(t) for t in topics.INPUTS + topics.OUTPUTS
)


def run(*argv):
    return cli.main([str(a) for a in argv])


def both_readers(path):
    """Return (rosbags messages, mcap_ros2 messages) as [(topic, decoded)], of the same count."""
    from rosbags.highlevel import AnyReader

    with AnyReader([Path(path)]) as r:
        a = [(c.topic, r.deserialize(raw, c.msgtype)) for c, _, raw in r.messages()]
    b = [(m.channel.topic, m.ros_msg) for m in read_ros2_messages(str(resolve_mcap(path)))]
    assert len(a) == len(b) > 0
    return a, b


def first_chunk_offset(bag):
    """Return the byte offset of the first MCAP chunk of a bag this package wrote."""
    from mcap.reader import make_reader

    with open(resolve_mcap(bag), 'rb') as fh:
        summary = make_reader(fh).get_summary()
    return min(c.chunk_start_offset for c in summary.chunk_indexes)


def core(model, batch):
    return model.inverse_dynamics(*batch.model_inputs())


@pytest.fixture(scope='module')
def model():
    return PlatformModel.from_yaml(PARAMS, 'stewart_feedforward')


@pytest.fixture(scope='module')
def config():
    return load_config(PARAMS)


@pytest.fixture()
def small_bag(tmp_path):
    return write_bag(
        tmp_path / 'small', SETPOINT_TOPICS, setpoint_messages(paper_trajectory(200.0, 1.0))
    )


@pytest.mark.parametrize(
    'sub',
    ['trajectory', 'replay', 'simulate', 'identify', 'play', 'compare', 'plot', 'demo', 'golden'],
)
def test_help_of_every_subcommand(sub, capsys):
    with pytest.raises(SystemExit) as e:
        cli.main([sub, '--help'])
    assert e.value.code == 0
    assert f'usage: stewart-dynamics {sub}' in capsys.readouterr().out


def test_trajectory_command_writes_a_readable_bag(tmp_path):
    out = tmp_path / 'traj'
    assert run('trajectory', '--output', out, '--rate', 500, '--duration', 2) == 0
    a, b = both_readers(out)
    assert len(a) == 3 * 1001
    assert Counter(t for t, _ in a) == {t: 1001 for t in SETPOINT_TOPICS}
    got = bags.read_setpoints(out)
    ref = paper_trajectory(500.0, 2.0)
    np.testing.assert_array_equal(got.stamps, ref.stamps)
    np.testing.assert_array_equal(got.values, ref.values)
    argv = ('trajectory', '--output', tmp_path / 't.mcap', '--message', 'trajectory')
    assert run(*argv, '--duration', 1) == 0
    a, _ = both_readers(tmp_path / 't.mcap')
    assert {t for t, _ in a} == {TRAJECTORY}


def test_repo_trajectory_bag_is_the_documented_profile():
    got = bags.read_setpoints(TRAJECTORY_BAG)
    ref = paper_trajectory()
    np.testing.assert_array_equal(got.stamps, ref.stamps)
    # the tracked bag was written on another CPU: numpy's sin/cos may round the last bit otherwise
    np.testing.assert_allclose(got.values, ref.values, rtol=1e-12, atol=1e-15)
    size = sum(f.stat().st_size for f in TRAJECTORY_BAG.iterdir())
    assert size < 3_000_000


def test_replay_matches_the_core_and_the_node_fields(tmp_path, small_bag, model, capsys):
    out = tmp_path / 'ff'
    assert run('replay', small_bag, '--params', PARAMS, '--output', out) == 0
    text = capsys.readouterr().out
    a, b = both_readers(out)
    for msgs in (a, b):
        js = [m for t, m in msgs if t == FEEDFORWARD]
        ef = [m for t, m in msgs if t == EFFORT]
        assert len(js) == len(ef) == 201
        assert {m.header.frame_id for m in js} == {'stewart_base'}
        assert list(js[0].name) == [f'leg_{i}' for i in range(1, 7)]
    ref = paper_trajectory(200.0, 1.0)
    r = core(model, ref)
    ff = bags.read_feedforward(out)
    np.testing.assert_array_equal(ff.stamps, ref.stamps)
    np.testing.assert_array_equal(ff.log_times, ref.stamps)  # log time = setpoint stamp
    np.testing.assert_allclose(ff.lengths, r.lengths, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ff.rates, r.rates, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ff.forces, r.forces, rtol=1e-12, atol=1e-9)
    np.testing.assert_array_equal(ff.effort_commands, ff.forces)
    assert 'replay: 201 setpoints (603 messages), 201 published, 0 rejected, 0 dropped' in text
    assert printed_counts(text) == {}
    # the sizing report: every row against per-leg values computed here (a swap of two legs fails)
    assert_sizing_rows(text, r.lengths, r.rates, r.forces)


def test_replay_bare_mcap_in_and_out_and_trajectory_topic(tmp_path, small_bag):
    out = tmp_path / 'a.mcap'
    assert run('replay', resolve_mcap(small_bag), '--params', PARAMS, '--output', out) == 0
    both_readers(out)
    traj = write_bag(
        tmp_path / 'md.mcap',
        bags.topic_map((topics.TRAJECTORY,)),
        multidof_messages(paper_trajectory(200.0, 1.0), 17),
    )
    assert run('replay', traj, '--params', PARAMS, '--output', tmp_path / 'b') == 0
    assert run('compare', out, tmp_path / 'b', '--rtol', 0, '--atol', 0) == 0


@pytest.mark.regression
def test_replay_of_the_repo_bag_equals_the_golden_bag(tmp_path, capsys):
    """
    Regression test: the offline replay of bags/paper_trajectory equals the golden bag.

    bags/paper_feedforward is the package's own output (recorded through the node by
    `stewart-dynamics golden`), so this detects a change of the output, not an error in it. The
    golden bag itself is checked against the independent reference model by
    test_physics_reference.py::test_golden_bag_matches_the_reference_model.
    """
    if not GOLDEN_BAG.exists():
        pytest.fail('bags/paper_feedforward is missing: record it with `stewart-dynamics golden`')
    out = tmp_path / 'replay'
    assert run('replay', TRAJECTORY_BAG, '--params', PARAMS, '--output', out) == 0
    both_readers(GOLDEN_BAG)
    assert run('compare', out, GOLDEN_BAG) == 0
    assert 'compare: OK' in capsys.readouterr().out


def test_replay_of_a_bag_with_bad_setpoints_counts_them_by_reason(tmp_path, model, capsys):
    """Each kind of bad setpoint is refused or dropped with its /diagnostics key; exit 0."""
    bag, answered = bad_setpoint_bag(tmp_path / 'bad')
    out = tmp_path / 'ff'
    capsys.readouterr()
    assert run('replay', bag, '--params', PARAMS, '--output', out) == 0
    text = capsys.readouterr().out
    assert printed_counts(text) == EXPECTED_COUNTS, text
    rejected = sum(n for k, n in EXPECTED_COUNTS.items() if k.startswith('rejected.'))
    dropped = sum(EXPECTED_COUNTS.values()) - rejected
    assert f'{len(answered)} published, {rejected} rejected, {dropped} dropped' in text
    ff = bags.read_feedforward(out)
    assert ff.stamps.tolist() == answered  # each answered once, in stamp order
    # the values are the core's on the setpoints as they are in the bag
    setpoints = {sp.stamp_ns: sp for sp in _bag_setpoints(bag)}
    batch = SetpointBatch.from_setpoints([setpoints[s] for s in answered])
    r = core(model, batch)
    np.testing.assert_allclose(ff.forces, r.forces, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ff.lengths, r.lengths, rtol=1e-12, atol=0)
    assert_sizing_rows(text, r.lengths, r.rates, r.forces)


def _bag_setpoints(bag):
    """Every complete, well-formed setpoint of a bag, last copy per stamp (pure readers)."""
    from stewart_dynamics.feedforward.setpoints import part_values, Setpoint, trajectory_setpoints
    from stewart_dynamics.feedforward.stamps import to_ns

    parts, out = {}, []
    for m in bags.read_messages(bag):
        if m.topic == TRAJECTORY:
            out += [
                sp for _, sp in trajectory_setpoints(m.msg, to_ns(m.msg.header.stamp))
                if isinstance(sp, Setpoint)
            ]  # fmt: skip
            continue
        part = bags.input_topics(bag)[m.topic].part
        parts.setdefault(to_ns(m.msg.header.stamp), {})[part] = part_values(part, m.msg)
    for s, p in parts.items():
        if len(p) == 3:
            out.append(Setpoint(s, p['pose'] + p['twist'] + p['accel']))
    return out


class _Msg(types.SimpleNamespace):
    """A decoded-message stand-in: attribute access only, as the pipeline's readers need."""


def _part_messages(batch, arrival):
    """(topic, log_time, msg) of the three parts of each setpoint, at ``arrival[k]`` [ns]."""
    out = []
    for (topic, _, d) in setpoint_messages(batch):
        msg = _to_obj(d)
        k = batch.stamps.tolist().index(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
        out.append(types.SimpleNamespace(topic=topic, log_time=arrival[k], msg=msg))
    return out


def _to_obj(d):
    if isinstance(d, dict):
        return _Msg(**{k: _to_obj(v) for k, v in d.items()})
    if isinstance(d, list):
        return [_to_obj(v) for v in d]
    return d


def test_replay_is_the_pipeline_with_log_time_as_receive_time(config):
    """A setpoint whose last part is logged late: its partial is superseded, the part refused."""
    s = paper_trajectory(100.0, 0.1)
    arrival = s.stamps.copy()
    msgs = _part_messages(s, arrival)
    late = next(m for m in msgs if m.topic == ACCEL and m.log_time == s.stamps[2])
    msgs.remove(late)
    late.log_time = int(s.stamps[6]) + 1
    msgs.insert(next(i for i, m in enumerate(msgs) if m.log_time > late.log_time), late)
    summary = replay_messages(msgs, config)
    assert nonzero(summary.counts) == {'dropped.superseded': 1, 'rejected.stamp_backwards': 1}
    assert summary.stamps.tolist() == [x for k, x in enumerate(s.stamps.tolist()) if k != 2]
    # chunks do not change anything: stamp order and synchronisation are decided on arrival
    small = replay_messages(msgs, config, chunk=4)
    np.testing.assert_array_equal(small.stamps, summary.stamps)
    np.testing.assert_array_equal(small.forces, summary.forces)
    assert small.counts == summary.counts


def test_timeouts_run_on_log_time(config):
    """A lone pose, then more than sync.timeout of log time: dropped as timeout, not superseded."""
    s = paper_trajectory(100.0, 0.1)
    arrival = s.stamps.copy()
    arrival[4:] += config.sync_timeout_ns + 1
    msgs = [m for m in _part_messages(s, arrival) if not (
        m.topic != POSE and m.msg.header.stamp.nanosec == s.stamps[3] % 10**9
    )]  # fmt: skip
    summary = replay_messages(msgs, config)
    assert nonzero(summary.counts) == {'dropped.timeout': 1}
    gapless = [m for m in _part_messages(s, s.stamps) if not (
        m.topic != POSE and m.msg.header.stamp.nanosec == s.stamps[3] % 10**9
    )]  # fmt: skip
    assert nonzero(replay_messages(gapless, config).counts) == {'dropped.superseded': 1}


def test_a_zero_stamp_trajectory_starts_at_its_log_time(tmp_path, config):
    s = paper_trajectory(100.0, 0.05, start_ns=0)
    (topic, _, msg), = multidof_messages(s)
    log_time = 1_800_000_000 * 10**9
    bag = write_bag(
        tmp_path / 'zero.mcap', bags.topic_map((topics.TRAJECTORY,)), [(topic, log_time, msg)]
    )
    summary = replay_bag(bag, config, tmp_path / 'ff')
    assert summary.stamps.tolist() == (s.stamps + log_time).tolist()


def test_replay_writes_only_the_enabled_outputs(tmp_path, small_bag):
    params = tmp_path / 'p.yaml'
    params.write_text(
        'stewart_feedforward:\n  ros__parameters:\n    outputs:\n      effort_command: false\n'
    )
    assert run('replay', small_bag, '--params', params, '--output', tmp_path / 'ff') == 0
    ff = bags.read_feedforward(tmp_path / 'ff')
    assert len(ff) == 201 and len(ff.effort_commands) == 0


def test_an_unpaired_bag_replays_with_drops_and_plot_refuses_it(tmp_path, capsys):
    s = paper_trajectory(100.0, 0.2)
    msgs = [
        m for m in setpoint_messages(s) if not (m[0] == TWIST and m[1] % 30_000_000 == 0)
    ]
    bag = write_bag(tmp_path / 'unpaired', SETPOINT_TOPICS, msgs)
    capsys.readouterr()
    assert run('replay', bag, '--params', PARAMS, '--output', tmp_path / 'ff') == 0
    counts = printed_counts(capsys.readouterr().out)
    missing = sum(1 for t in s.stamps if t % 30_000_000 == 0)
    assert counts == {'dropped.superseded': missing}
    assert len(bags.read_feedforward(tmp_path / 'ff')) == len(s) - missing
    assert run('plot', bag, '--output', tmp_path / 'fig.png') == 2
    assert 'unpaired' in capsys.readouterr().err
    assert not (tmp_path / 'fig.png').exists()


def test_compare_detects_value_and_stamp_mismatches(tmp_path, capsys):
    stamps = np.arange(5, dtype=np.int64) + 10**18
    lengths = np.full((5, 6), 0.8)
    rates = np.zeros((5, 6))
    forces = np.arange(30, dtype=float).reshape(5, 6)
    names = [f'leg_{i}' for i in range(1, 7)]

    def write(name, stamps=stamps, forces=forces):
        n = len(stamps)
        return write_bag(
            tmp_path / name,
            OUTPUT_TOPICS,
            feedforward_messages(stamps, lengths[:n], rates[:n], forces, names, 'b'),
        )

    a = write('a')
    assert run('compare', a, write('same')) == 0
    f2 = forces.copy()
    f2[3, 4] += 1e-3
    capsys.readouterr()
    assert run('compare', a, write('b', forces=f2)) == 1
    out = capsys.readouterr().out
    assert 'worst error: effort leg 5 at stamp 1000000000.000000003 s' in out and 'MISMATCH' in out
    assert run('compare', a, write('c', forces=f2), '--atol', 2e-3) == 0
    assert run('compare', a, write('d', stamps=stamps[:4], forces=forces[:4])) == 1
    assert '1 stamp(s) missing in B' in capsys.readouterr().out


@pytest.mark.parametrize(
    'case',
    [
        'missing',
        'truncated',
        'corrupt',
        'no_topics',
        'wrong_types',
        'partial_topics',
        'no_messages',
        'not_mcap',
        'bad_params',
    ],
)
def test_bad_input_exit_2_one_line_no_output(tmp_path, small_bag, case, capsys):
    data = resolve_mcap(small_bag).read_bytes()
    inp = tmp_path / 'in.mcap'
    params = PARAMS
    if case == 'missing':
        inp = tmp_path / 'nope'
    elif case == 'truncated':  # cut inside the first chunk: nothing to recover (issue 9)
        inp.write_bytes(data[:first_chunk_offset(small_bag) + 100])
    elif case == 'corrupt':
        b = bytearray(data)
        b[len(b) // 2:len(b) // 2 + 100] = b'\xff' * 100
        inp.write_bytes(bytes(b))
    elif case == 'no_topics':
        write_bag(inp, OUTPUT_TOPICS, [])
    elif case == 'wrong_types':
        write_bag(inp, dict(SETPOINT_TOPICS, **{POSE: topics.JOINT_STATE.type}), [])
    elif case == 'partial_topics':
        write_bag(inp, {POSE: topics.POSE.type}, [])
    elif case == 'no_messages':
        write_bag(inp, SETPOINT_TOPICS, [])
    elif case == 'not_mcap':
        inp.write_bytes(b'hello world, not an mcap file')
    elif case == 'bad_params':
        inp = small_bag
        params = tmp_path / 'p.yaml'
        params.write_text(
            'stewart_feedforward:\n  ros__parameters:\n    piston:\n      mass: -1.0\n'
        )
    outdir = tmp_path / 'out'
    outdir.mkdir()
    capsys.readouterr()
    assert run('replay', inp, '--params', params, '--output', outdir / 'ff') == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith('stewart-dynamics replay: error: ')
    expected = {
        'missing': 'no such file',
        'truncated': 'MCAP',
        'corrupt': 'corrupt',
        'no_topics': 'no setpoint topics',
        'wrong_types': 'has type sensor_msgs/msg/JointState',
        'partial_topics': 'missing',
        'no_messages': 'hold no messages',
        'not_mcap': 'not an MCAP file',
        'bad_params': 'piston.mass',
    }[case]
    assert expected in err
    assert os.listdir(outdir) == []
    assert run('compare', inp, inp) == 2 or case == 'bad_params'


def test_console_script_exit_status_and_stderr(tmp_path):
    exe = Path(sys.executable).parent / 'stewart-dynamics'
    cmd = [str(exe)] if exe.exists() else [sys.executable, '-m', 'stewart_dynamics.cli']
    p = subprocess.run(
        cmd + ['replay', str(tmp_path / 'missing'), '--output', str(tmp_path / 'o')],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [
        f'stewart-dynamics replay: error: {tmp_path / "missing"}: no such file or directory'
    ]
    assert not (tmp_path / 'o').exists()
    m = subprocess.run(
        [sys.executable, '-m', 'stewart_dynamics.cli', 'compare', '--help'],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert m.returncode == 0 and 'usage: stewart-dynamics compare' in m.stdout


def test_plot_writes_a_png(tmp_path, small_bag, model):
    out = tmp_path / 'ff'
    assert run('replay', small_bag, '--params', PARAMS, '--output', out) == 0
    fig = tmp_path / 'fig.png'
    assert run('plot', small_bag, '--feedforward', out, '--output', fig) == 0
    assert fig.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and fig.stat().st_size > 20_000
    assert sorted(os.listdir(tmp_path)) == ['ff', 'fig.png', 'small']
    from stewart_dynamics.offline.plot import figure_data

    d = figure_data(small_bag, out, model)
    r = core(model, paper_trajectory(200.0, 1.0))
    np.testing.assert_allclose(d['accelerations'], r.accelerations, atol=1e-12)
    # a feedforward bag of other setpoints is refused
    other = tmp_path / 'other'
    write_bag(
        other, SETPOINT_TOPICS, setpoint_messages(paper_trajectory(200.0, 1.0, start_ns=5))
    )
    assert run('plot', other, '--feedforward', out, '--output', tmp_path / 'x.png') == 2
    assert not (tmp_path / 'x.png').exists()


def test_progress_only_on_a_tty():
    class Tty(io.StringIO):
        def isatty(self):
            return True

    plain, tty = io.StringIO(), Tty()
    for stream in (plain, tty):
        p = Progress('x', 10, stream)
        p.update(5)
        p.done()
    assert plain.getvalue() == '' and '5/10' in tty.getvalue()


def test_replay_reads_the_limits_under_the_namespace_key(tmp_path, small_bag, capsys):
    """
    Read the output limits under the namespace key, as the node does.

    `/**/stewart_feedforward:` is the key for a node in a namespace: with l_max below every leg,
    replay refuses every setpoint.
    """
    params = tmp_path / 'ns.yaml'
    params.write_text(
        '/**/stewart_feedforward:\n  ros__parameters:\n    leg_length_limits: [0.6, 0.7]\n'
    )
    capsys.readouterr()
    assert run('replay', small_bag, '--params', params, '--output', tmp_path / 'ff') == 0
    out = capsys.readouterr().out
    n = len(bags.read_setpoints(small_bag))
    assert f'{n} setpoints ({3 * n} messages), 0 published, {n} rejected' in out
    assert printed_counts(out) == {'rejected.leg_length_limits': n}


def test_plot_of_a_bag_with_a_bad_setpoint_is_bad_input(tmp_path, capsys):
    s = paper_trajectory(100.0, 0.2)
    values = s.values.copy()
    values[4, 3:7] = 0.0  # a zero quaternion: the core refuses it
    bag = write_bag(
        tmp_path / 'bad',
        SETPOINT_TOPICS,
        setpoint_messages(SetpointBatch(s.stamps, values, s.frame_id)),
    )
    capsys.readouterr()
    assert run('plot', bag, '--output', tmp_path / 'fig.png') == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'quaternion' in err
    assert not (tmp_path / 'fig.png').exists()


def test_points_per_message_must_be_positive(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(
            [
                'trajectory',
                '--output',
                str(tmp_path / 't'),
                '--message',
                'trajectory',
                '--points-per-message',
                '0',
            ]
        )
    assert e.value.code == 2 and 'must be a positive integer' in capsys.readouterr().err
    assert not (tmp_path / 't').exists()


@pytest.mark.parametrize(
    'parse, text, message',
    [
        (common.positive, 'nan', 'must be a positive number'),
        (common.positive, '0', 'must be a positive number'),
        (common.positive, 'x', 'is not a number'),
        (common.non_negative, '-1e-9', 'must be a non-negative number'),
        (common.non_negative, 'inf', 'must be a non-negative number'),
        (common.positive_int, '1.5', 'is not an integer'),
        (common.namespace_type, '/a//b', 'not a valid ROS namespace'),
    ],
)
def test_argument_types_are_written_once(parse, text, message):
    with pytest.raises(argparse.ArgumentTypeError, match=message):
        parse(text)
    assert common.positive('2.5') == 2.5 and common.positive_int('3') == 3
    assert common.non_negative('0') == 0.0 and common.namespace_type('hexapod/') == '/hexapod'


def test_a_failing_close_leaves_no_temporary_and_no_output(tmp_path, monkeypatch):
    from stewart_dynamics import paths

    w = bags.BagWriter(tmp_path / 'out', OUTPUT_TOPICS)

    def refuse(src, dst):
        raise OSError('disk full')

    monkeypatch.setattr(paths.os, 'replace', refuse)
    with pytest.raises(OSError, match='disk full'):
        w.close()
    assert os.listdir(tmp_path) == []


def test_trajectory_max_joint_angles_bound_the_excitation(tmp_path, capsys):
    """
    ``--max-joint-angles 20 30`` [deg]: the U joints reach 20 deg (binding), the S joints <= 30.

    The limits of --params (40 / 60 deg) would let the U joints go further; swapped limits would
    keep them below 20 deg.
    """
    out = tmp_path / 'ex'
    argv = ['trajectory', '--profile', 'excitation', '--duration', '5', '--rate', '100',
            '--max-joint-angles', '20', '30', '--output', str(out)]
    assert cli.main(argv) == 0
    assert 'joint angles up to 20.0 / ' in capsys.readouterr().out
    r = load_config(PARAMS).model.inverse_dynamics(*bags.read_setpoints(out).model_inputs())
    base = np.degrees(r.base_joint_angles.max())
    platform = np.degrees(r.platform_joint_angles.max())
    assert 19.99 <= base <= 20.0 + 1e-9 and platform <= 30.0
