"""
Test the stewart-dynamics command, offline parts.

Covers trajectory, replay, compare, plot and bad input handling. Every bag the commands write is
opened with rosbags (AnyReader) and mcap_ros2.reader.
"""

from collections import Counter
import os
from pathlib import Path
import subprocess
import sys
import warnings

import numpy as np
import pytest

from stewart_dynamics.core.model import PlatformModel
from stewart_dynamics.tools import bags, cli
from stewart_dynamics.tools.trajectory import paper_trajectory

with warnings.catch_warnings():
    warnings.simplefilter('ignore', DeprecationWarning)
    from mcap_ros2.reader import read_ros2_messages

REPO = Path(__file__).resolve().parent.parent
PARAMS = REPO / 'config' / 'stewart_platform.yaml'
TRAJECTORY_BAG = REPO / 'bags' / 'paper_trajectory'
GOLDEN_BAG = REPO / 'bags' / 'paper_feedforward'


def run(*argv):
    return cli.main([str(a) for a in argv])


def both_readers(path):
    """Read a bag with rosbags and mcap_ros2: two lists of (topic, decoded), of the same length."""
    from rosbags.highlevel import AnyReader

    with AnyReader([Path(path)]) as r:
        a = [(c.topic, r.deserialize(raw, c.msgtype)) for c, _, raw in r.messages()]
    b = [(m.channel.topic, m.ros_msg) for m in read_ros2_messages(str(bags.resolve_mcap(path)))]
    assert len(a) == len(b) > 0
    return a, b


@pytest.fixture(scope='module')
def model():
    return PlatformModel.from_yaml(PARAMS)


@pytest.fixture()
def small_bag(tmp_path):
    return bags.write_bag(
        tmp_path / 'small',
        bags.SETPOINT_TOPICS,
        bags.setpoint_messages(paper_trajectory(200.0, 1.0)),
    )


@pytest.mark.parametrize(
    'sub', ['trajectory', 'replay', 'play', 'compare', 'plot', 'demo', 'golden']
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
    assert Counter(t for t, _ in a) == {t: 1001 for t in bags.SETPOINT_TOPICS}
    raw = bags.read_setpoints(out)
    ref = paper_trajectory(500.0, 2.0)
    np.testing.assert_array_equal(raw.stamps, ref.stamps)
    np.testing.assert_array_equal(raw.linear_acceleration, ref.linear_acceleration)
    assert (
        run(
            'trajectory',
            '--output',
            tmp_path / 't.mcap',
            '--message',
            'trajectory',
            '--duration',
            1,
        )
        == 0
    )
    a, _ = both_readers(tmp_path / 't.mcap')
    assert {t for t, _ in a} == {bags.TRAJECTORY_TOPIC}


def test_repo_trajectory_bag_is_the_documented_profile():
    raw = bags.read_setpoints(TRAJECTORY_BAG)
    ref = paper_trajectory()
    np.testing.assert_array_equal(raw.stamps, ref.stamps)
    for name in ('position', 'orientation', 'linear_velocity', 'linear_acceleration'):
        np.testing.assert_array_equal(getattr(raw, name), getattr(ref, name))
    size = sum(f.stat().st_size for f in TRAJECTORY_BAG.iterdir())
    assert size < 3_000_000


def test_replay_matches_the_core_and_the_node_fields(tmp_path, small_bag, model, capsys):
    out = tmp_path / 'ff'
    assert run('replay', small_bag, '--params', PARAMS, '--output', out) == 0
    text = capsys.readouterr().out
    a, b = both_readers(out)
    for msgs in (a, b):
        js = [m for t, m in msgs if t == bags.FEEDFORWARD_TOPIC]
        ef = [m for t, m in msgs if t == bags.EFFORT_TOPIC]
        assert len(js) == len(ef) == 201
        assert {m.header.frame_id for m in js} == {'stewart_base'}
        assert list(js[0].name) == [f'leg_{i}' for i in range(1, 7)]
    ref = paper_trajectory(200.0, 1.0)
    r = model.inverse_dynamics(
        ref.position,
        ref.orientation,
        ref.linear_velocity,
        ref.angular_velocity,
        ref.linear_acceleration,
        ref.angular_acceleration,
    )
    ff = bags.read_feedforward(out)
    np.testing.assert_array_equal(ff.stamps, ref.stamps)
    np.testing.assert_allclose(ff.lengths, r.lengths, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ff.rates, r.rates, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ff.forces, r.forces, rtol=1e-12, atol=1e-9)
    np.testing.assert_array_equal(ff.effort_commands, ff.forces)
    # sizing summary: numbers computed independently here
    assert '201 setpoints, 201 published, 0 rejected' in text
    peak = np.abs(r.forces).max(axis=0)
    rms = np.sqrt((r.forces**2).mean(axis=0))
    power = np.abs(r.forces * r.rates).max(axis=0)
    line3 = next(x for x in text.splitlines() if x.strip().startswith('3 '))
    assert f'{peak[2]:.3f}' in line3 and f'{rms[2]:.3f}' in line3 and f'{power[2]:.4f}' in line3
    assert f'{r.lengths[:, 2].min():.4f}..{r.lengths[:, 2].max():.4f}' in line3


def test_replay_bare_mcap_in_and_out_and_trajectory_topic(tmp_path, small_bag):
    assert (
        run(
            'replay',
            bags.resolve_mcap(small_bag),
            '--params',
            PARAMS,
            '--output',
            tmp_path / 'a.mcap',
        )
        == 0
    )
    both_readers(tmp_path / 'a.mcap')
    traj = bags.write_bag(
        tmp_path / 'md.mcap',
        {bags.TRAJECTORY_TOPIC: bags.TRAJECTORY_TYPE},
        bags.multidof_messages(paper_trajectory(200.0, 1.0), 17),
    )
    assert run('replay', traj, '--params', PARAMS, '--output', tmp_path / 'b') == 0
    assert run('compare', tmp_path / 'a.mcap', tmp_path / 'b', '--rtol', 0, '--atol', 0) == 0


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


def test_replay_applies_the_node_checks(tmp_path, model):
    s = paper_trajectory(100.0, 0.5)
    n = len(s)
    q = s.orientation.copy()
    p = s.position.copy()
    q[3] *= 2.0  # bad quaternion
    p[5, 0] = np.nan  # non-finite
    q[7] *= 1.0 + 5e-4  # near-unit: normalised, accepted
    p[9, 2] = 0.2  # legs far too short: leg_length_limits
    msgs = list(
        bags.setpoint_messages(
            type(s)(
                s.stamps,
                p,
                q,
                s.linear_velocity,
                s.angular_velocity,
                s.linear_acceleration,
                s.angular_acceleration,
            )
        )
    )
    for i, (topic, t, m) in enumerate(msgs):  # stamp index 11: accel in another frame
        if topic == bags.ACCEL_TOPIC and t == s.stamps[11]:
            m['header'] = dict(m['header'], frame_id='world')
    bag = bags.write_bag(tmp_path / 'bad', bags.SETPOINT_TOPICS, msgs)
    raw = bags.read_setpoints(bag)
    from stewart_dynamics.feedforward.checks import OutputLimits

    res = cli.process_setpoints(raw, model, OutputLimits.from_parameters({}), 'stewart_base')
    assert res.total == n
    assert res.rejected == Counter(
        {'bad_quaternion': 1, 'non_finite': 1, 'leg_length_limits': 1, 'wrong_frame': 1}
    )
    assert sorted(set(s.stamps.tolist()) - set(res.stamps.tolist())) == [
        int(s.stamps[k]) for k in (3, 5, 9, 11)
    ]
    k7 = res.stamps.tolist().index(int(s.stamps[7]))
    r7 = model.inverse_dynamics(
        s.position[7:8],
        s.orientation[7:8],
        s.linear_velocity[7:8],
        s.angular_velocity[7:8],
        s.linear_acceleration[7:8],
        s.angular_acceleration[7:8],
    )
    np.testing.assert_allclose(res.forces[k7], r7.forces[0], rtol=1e-9)


def test_process_setpoints_refuses_stamps_going_backwards_in_arrival_order(model):
    from stewart_dynamics.feedforward.checks import OutputLimits

    s = paper_trajectory(100.0, 0.1)
    raw = bags.RawSetpoints(
        stamps=s.stamps,
        position=s.position,
        orientation=s.orientation,
        linear_velocity=s.linear_velocity,
        angular_velocity=s.angular_velocity,
        linear_acceleration=s.linear_acceleration,
        angular_acceleration=s.angular_acceleration,
        arrival=s.stamps.copy(),
        frame_ids=[('stewart_base',) * 3] * len(s),
        source='three_topics',
    )
    raw.arrival[2] = raw.arrival[6] + 1  # setpoint 2 completes after setpoint 6
    res = cli.process_setpoints(raw, model, OutputLimits.from_parameters({}), 'stewart_base')
    assert res.rejected == Counter({'stamp_backwards': 1})
    assert int(s.stamps[2]) not in res.stamps.tolist() and len(res.stamps) == len(s) - 1


def test_compare_detects_value_and_stamp_mismatches(tmp_path, capsys):
    stamps = np.arange(5, dtype=np.int64) + 10**18
    L = np.full((5, 6), 0.8)
    V = np.zeros((5, 6))
    F = np.arange(30, dtype=float).reshape(5, 6)
    names = [f'leg_{i}' for i in range(1, 7)]

    def write(name, stamps=stamps, F=F):
        return bags.write_bag(
            tmp_path / name,
            bags.OUTPUT_TOPICS,
            bags.feedforward_messages(stamps, L[: len(stamps)], V[: len(stamps)], F, names, 'b'),
        )

    a = write('a')
    assert run('compare', a, write('same')) == 0
    F2 = F.copy()
    F2[3, 4] += 1e-3
    capsys.readouterr()
    assert run('compare', a, write('b', F=F2)) == 1
    out = capsys.readouterr().out
    assert 'worst error: effort leg 5 at stamp 1000000000.000000003 s' in out and 'MISMATCH' in out
    assert run('compare', a, write('c', F=F2), '--atol', 2e-3) == 0
    assert run('compare', a, write('d', stamps=stamps[:4], F=F[:4])) == 1
    assert '1 stamp(s) missing in B' in capsys.readouterr().out


@pytest.mark.parametrize(
    'case',
    [
        'missing',
        'truncated',
        'corrupt',
        'no_topics',
        'wrong_types',
        'unpaired',
        'not_mcap',
        'bad_params',
    ],
)
def test_bad_input_exit_2_one_line_no_output(tmp_path, small_bag, case, capsys):
    data = bags.resolve_mcap(small_bag).read_bytes()
    inp = tmp_path / 'in.mcap'
    params = PARAMS
    if case == 'missing':
        inp = tmp_path / 'nope'
    elif case == 'truncated':
        inp.write_bytes(data[: int(len(data) * 0.7)])
    elif case == 'corrupt':
        b = bytearray(data)
        b[len(b) // 2:len(b) // 2 + 100] = b'\xff' * 100
        inp.write_bytes(bytes(b))
    elif case == 'no_topics':
        bags.write_bag(inp, bags.OUTPUT_TOPICS, [])
    elif case == 'wrong_types':
        bags.write_bag(
            inp,
            {
                bags.POSE_TOPIC: bags.JOINT_STATE_TYPE,
                bags.TWIST_TOPIC: bags.TWIST_TYPE,
                bags.ACCEL_TOPIC: bags.ACCEL_TYPE,
            },
            [],
        )
    elif case == 'unpaired':
        msgs = [
            m
            for m in bags.setpoint_messages(paper_trajectory(100.0, 0.2))
            if not (m[0] == bags.TWIST_TOPIC and m[1] % 30_000_000 == 0)
        ]
        bags.write_bag(inp, bags.SETPOINT_TOPICS, msgs)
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
        'unpaired': 'unpaired',
        'not_mcap': 'not an MCAP file',
        'bad_params': 'piston.mass',
    }[case]
    assert expected in err
    assert os.listdir(outdir) == []
    assert run('compare', inp, inp) == 2 or case == 'bad_params'


def test_console_script_exit_status_and_stderr(tmp_path):
    exe = Path(sys.executable).parent / 'stewart-dynamics'
    cmd = [str(exe)] if exe.exists() else [sys.executable, '-m', 'stewart_dynamics.tools.cli']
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


def test_plot_writes_a_png(tmp_path, small_bag, model):
    out = tmp_path / 'ff'
    assert run('replay', small_bag, '--params', PARAMS, '--output', out) == 0
    fig = tmp_path / 'fig.png'
    assert run('plot', small_bag, '--feedforward', out, '--output', fig) == 0
    assert fig.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and fig.stat().st_size > 20_000
    assert sorted(os.listdir(tmp_path)) == ['ff', 'fig.png', 'small']
    from stewart_dynamics.tools.plotting import figure_data

    d = figure_data(bags.read_setpoints(small_bag), bags.read_feedforward(out), model)
    ref = paper_trajectory(200.0, 1.0)
    r = model.inverse_dynamics(
        ref.position,
        ref.orientation,
        ref.linear_velocity,
        ref.angular_velocity,
        ref.linear_acceleration,
        ref.angular_acceleration,
    )
    np.testing.assert_allclose(d['accelerations'], r.accelerations, atol=1e-12)
    # a feedforward bag of other setpoints is refused
    other = tmp_path / 'other'
    bags.write_bag(
        other,
        bags.SETPOINT_TOPICS,
        bags.setpoint_messages(paper_trajectory(200.0, 1.0, start_ns=5)),
    )
    assert run('plot', other, '--feedforward', out, '--output', tmp_path / 'x.png') == 2
    assert not (tmp_path / 'x.png').exists()


def test_progress_only_on_a_tty():
    import io

    class Tty(io.StringIO):
        def isatty(self):
            return True

    plain, tty = io.StringIO(), Tty()
    for stream in (plain, tty):
        p = cli.Progress('x', 10, stream)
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
    assert f'{n} setpoints, 0 published, {n} rejected' in out and 'leg_length_limits' in out


def test_plot_of_a_bag_with_a_bad_setpoint_is_bad_input(tmp_path, capsys):
    s = paper_trajectory(100.0, 0.2)
    q = s.orientation.copy()
    q[4] = 0.0  # a zero quaternion: the core refuses it
    bag = bags.write_bag(
        tmp_path / 'bad',
        bags.SETPOINT_TOPICS,
        bags.setpoint_messages(
            type(s)(
                s.stamps,
                s.position,
                q,
                s.linear_velocity,
                s.angular_velocity,
                s.linear_acceleration,
                s.angular_acceleration,
            )
        ),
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


def test_a_failing_close_leaves_no_temporary_and_no_output(tmp_path, monkeypatch):
    w = bags.BagWriter(tmp_path / 'out', bags.OUTPUT_TOPICS)

    def refuse(src, dst):
        raise OSError('disk full')

    monkeypatch.setattr(bags.os, 'replace', refuse)
    with pytest.raises(OSError, match='disk full'):
        w.close()
    assert os.listdir(tmp_path) == []
