"""
The stewart-dynamics command, live parts (DDS): play through the node, parity, demo, bounded waits.

The DDS domain is unique per pytest session (test/conftest.py); the nodes these tests start run in
namespaces unique to the session, with localhost discovery, so that two sessions (or the node
tests' own node) never answer each other's setpoints. Every wait is bounded (the player's
discovery timeout and grace, subprocess timeouts).
"""

import os
from pathlib import Path
import re
import subprocess
import sys

from bad_setpoints import (
    assert_sizing_rows,
    bad_setpoint_bag,
    EXPECTED_COUNTS,
    nonzero,
    printed_counts,
    printed_events,
)
from bag_messages import multidof_messages, setpoint_messages, write_bag
import numpy as np
import pytest

from stewart_dynamics import bags, cli
from stewart_dynamics.feedforward import topics
from stewart_dynamics.live.processes import NodeProcess
from stewart_dynamics.offline.compare import compare_bags, format_compare
from stewart_dynamics.trajectories.paper import paper_trajectory

REPO = Path(__file__).resolve().parents[2]
PARAMS = REPO / 'config' / 'stewart_platform.yaml'
TRAJECTORY_BAG = REPO / 'bags' / 'paper_trajectory'
GOLDEN_BAG = REPO / 'bags' / 'paper_feedforward'
#: Namespace of this module's nodes: under the session's namespace (test/conftest.py, when it sets
#: one), not the node tests' own, so that their node and these never answer each other.
NAMESPACE = os.environ.get('STEWART_TEST_NAMESPACE', f'/stewart_test_{os.getpid()}') + '_cli'


@pytest.fixture(scope='module', autouse=True)
def localhost_discovery():
    """Discover on this machine only, in the player (this process) and in the nodes it starts."""
    old = os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    yield
    if old is None:
        os.environ.pop('ROS_AUTOMATIC_DISCOVERY_RANGE', None)
    else:
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = old


@pytest.fixture(scope='module')
def node(localhost_discovery, tmp_path_factory):
    proc = NodeProcess(
        PARAMS, tmp_path_factory.mktemp('node') / 'node.log', os.environ, namespace=NAMESPACE
    )
    yield proc
    code = proc.stop()
    assert code == 0, f'the node did not stop cleanly at SIGINT (exit {code}): {proc.log_tail(20)}'


@pytest.mark.regression
def test_play_the_paper_trajectory_matches_the_golden_bag(node, tmp_path, capsys):
    """
    Regression test: the paper trajectory played through the live node gives the golden bag.

    bags/paper_feedforward is the package's own output, so the comparison detects a change, not an
    error; test_physics_reference.py checks a sample of the golden bag against the reference model.
    """
    from stewart_dynamics.live.player import play

    out = tmp_path / 'live'
    report = play(
        TRAJECTORY_BAG,
        out,
        discovery_timeout=30.0,
        grace=10.0,
        namespace=NAMESPACE,
        node_process=node.proc,
    )
    n = len(bags.read_setpoints(TRAJECTORY_BAG))
    assert report.unanswered == [] and report.unexpected == [] and report.duplicates == []
    assert report.received == len(report.sent) == n and report.lost == 0 and report.settled
    assert report.totals.published == n and nonzero(report.totals.counts) == {}
    assert report.latencies_ns.size == n and (report.latencies_ns > 0).all()
    assert cli.main(['compare', str(out), str(GOLDEN_BAG)]) == 0
    assert 'compare: OK' in capsys.readouterr().out
    from rosbags.highlevel import AnyReader  # the recording opens with both readers

    with AnyReader([out]) as r:
        assert r.message_count == 2 * n
    assert len(bags.read_feedforward(out)) == n


def test_play_command_with_trajectory_messages_equals_offline_replay(node, tmp_path, capsys):
    # stamps in the past: the node's clock (wall time) is past every point, nothing is held
    series = paper_trajectory(500.0, 0.4, start_ns=1_700_000_000 * 10**9)
    inp = write_bag(
        tmp_path / 'md.mcap',
        bags.topic_map((topics.TRAJECTORY,)),
        multidof_messages(series, 20),
    )
    argv = ['play', str(inp), '--output', str(tmp_path / 'live.mcap'), '--rate-factor', '2']
    assert cli.main(argv + ['--timeout', '30', '--namespace', NAMESPACE, '--strict']) == 0
    text = capsys.readouterr().out
    assert f'{len(series)} setpoints (' in text
    assert 'unanswered (refused, dropped or lost): 0' in text
    off = tmp_path / 'off'
    assert cli.main(['replay', str(inp), '--params', str(PARAMS), '--output', str(off)]) == 0
    argv = ['compare', str(tmp_path / 'live.mcap'), str(off), '--rtol', '1e-12', '--atol', '1e-12']
    assert cli.main(argv) == 0


def test_parity_of_replay_and_play_with_bad_setpoints(tmp_path, capsys):
    """
    The same bag with one of each bad setpoint, replayed offline and played through the node.

    Both exit 0, answer exactly the same stamps once each, with the same values, and report the
    same counts by reason (the /diagnostics keys); the node is this test's own.
    """
    bag, answered = bad_setpoint_bag(tmp_path / 'bad')
    offline = tmp_path / 'offline'
    capsys.readouterr()
    assert cli.main(['replay', str(bag), '--params', str(PARAMS), '--output', str(offline)]) == 0
    offline_text = capsys.readouterr().out
    namespace = f'{NAMESPACE}_parity'
    node = NodeProcess(PARAMS, tmp_path / 'node.log', os.environ, namespace=namespace)
    live = tmp_path / 'live'
    try:
        argv = ['play', str(bag), '--output', str(live), '--namespace', namespace]
        code = cli.main(argv + ['--timeout', '30', '--grace', '10'])
    finally:
        stopped = node.stop()
    assert stopped == 0, f'the node did not stop cleanly (exit {stopped}): {node.log_tail(20)}'
    live_text = capsys.readouterr().out
    assert code == 0, live_text + node.log_tail(20)
    assert 'did not settle' not in live_text, live_text
    assert printed_counts(live_text) == printed_counts(offline_text) == EXPECTED_COUNTS, (
        live_text + offline_text
    )
    # the trajectory's points, stamped in the past, are due on arrival both live and offline
    assert printed_events(live_text) == printed_events(offline_text) == {'late_points': 11}, (
        live_text + offline_text)  # every point of the message, the 2 malformed ones included
    live_ff, offline_ff = bags.read_feedforward(live), bags.read_feedforward(offline)
    assert len(set(live_ff.stamps.tolist())) == len(live_ff)  # each answered once
    assert sorted(live_ff.stamps.tolist()) == offline_ff.stamps.tolist() == answered
    result = compare_bags(live, offline, rtol=1e-12, atol=1e-15)
    assert result.ok, format_compare(result, 'live', 'offline', 1e-12, 1e-15)
    np.testing.assert_array_equal(live_ff.effort_commands.shape, offline_ff.effort_commands.shape)


def test_play_without_a_node_fails_within_its_timeout(tmp_path, capsys):
    small = write_bag(
        tmp_path / 's',
        bags.topic_map(topics.SETPOINT_PARTS),
        setpoint_messages(paper_trajectory(10.0, 0.5)),
    )
    argv = ['play', str(small), '--output', str(tmp_path / 'o'), '--timeout', '1']
    assert cli.main(argv + ['--namespace', f'{NAMESPACE}_nobody']) == 2
    err = capsys.readouterr().err
    assert 'no stewart_feedforward node answered within 1 s' in err
    assert not (tmp_path / 'o').exists()


#: The trajectory of test_golden_and_demo_end_to_end: the paper's first second at 500 Hz.
SHORT_RATE_HZ, SHORT_DURATION_S = 500.0, 1.0


def _console(*argv, timeout=300):
    """Run ``stewart-dynamics argv`` as a user does (the console script), localhost discovery."""
    exe = Path(sys.executable).parent / 'stewart-dynamics'
    cmd = [str(exe)] if exe.exists() else [sys.executable, '-m', 'stewart_dynamics.cli']
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    return subprocess.run(cmd + [str(a) for a in argv], capture_output=True, text=True,
                          timeout=timeout, env=env)


@pytest.mark.regression
def test_golden_and_demo_end_to_end(tmp_path):
    """
    ``golden`` records a short trajectory's golden bag; ``demo`` runs end to end against it.

    golden: through its own live node, checked against the offline replay, written (the replay's
    stamps and values, 1e-9). demo (regression test): the live recording equals the replay and
    that golden bag, every node it started is gone, the figures, both live closed loops carry
    every setpoint and equal the offline simulate, the feedforward gains at least 10x, the sizing
    rows. The full paper trajectory through the node is test_play_the_paper_trajectory_...
    """
    traj, golden = tmp_path / 'short', tmp_path / 'golden'
    assert cli.main(['trajectory', '--rate', str(SHORT_RATE_HZ), '--duration',
                     str(SHORT_DURATION_S), '--output', str(traj)]) == 0
    n = round(SHORT_RATE_HZ * SHORT_DURATION_S) + 1
    g = _console('golden', '--trajectory', traj, '--golden', golden,
                 '--namespace', f'{NAMESPACE}_golden')
    assert g.returncode == 0, g.stdout + g.stderr
    assert f'stewart-dynamics golden: wrote {golden}' in g.stdout
    assert cli.main(['replay', str(traj), '--params', str(PARAMS), '--output',
                     str(tmp_path / 'replay')]) == 0
    recorded = bags.read_feedforward(golden)
    assert len(recorded) == n
    result = compare_bags(golden, tmp_path / 'replay', rtol=1e-9, atol=1e-12)
    assert result.ok, format_compare(result, 'golden', 'replay', 1e-9, 1e-12)

    p = _console('demo', '--workdir', tmp_path / 'demo', '--trajectory', traj, '--golden', golden,
                 '--namespace', f'{NAMESPACE}_demo')
    assert p.returncode == 0, p.stdout + p.stderr
    assert 'demo: OK' in p.stdout
    assert p.stdout.count('compare: OK') == 2  # against the offline replay and the golden bag
    pids = [int(n) for n in re.findall(r'\(pid (\d+)[,)]', p.stdout)]
    assert len(pids) == 5  # the node; the feedforward and the plant node of each closed loop
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)  # every node it started is gone
    for name in ('paper_figures.png', 'tracking_error.png', 'closed_loop_live.png'):
        assert (tmp_path / 'demo' / name).read_bytes()[:4] == b'\x89PNG'
    # the live closed loop: every setpoint through both nodes, equal to the offline simulate
    loops = re.findall(
        r'(PD alone|PD \+ feedforward) *: (\d+) plant cycles, leg error RMS ([0-9.]+) um.*'
        r'missing (\d+); live - offline ([0-9.e+-]+) m', p.stdout)
    assert [(c, int(k), int(m)) for c, k, _, m, _ in loops] == [
        ('PD alone', n, 0), ('PD + feedforward', n, 0)]
    assert all(float(gap) <= 1e-9 for *_, gap in loops)  # round-off, not a lost command
    assert float(loops[0][2]) > 10 * float(loops[1][2])
    for tag in ('pd', 'ff'):
        assert bags.bag_topics(tmp_path / 'demo' / f'closed_loop_{tag}')
    live = bags.read_feedforward(tmp_path / 'demo' / 'paper_feedforward_live')
    np.testing.assert_array_equal(live.stamps, recorded.stamps)
    # the sizing summary: all six rows against per-leg values of the live recording
    sizing = p.stdout[p.stdout.index('actuator sizing (live node)'):]
    assert_sizing_rows(sizing, live.lengths, live.rates, live.forces)


def test_a_bag_played_twice_is_a_new_stream_or_a_failure(node, tmp_path, capsys):
    """
    Play a bag twice to one node: beyond sync.restart_threshold, a new stream; else play fails.

    A 2 s bag: the second play goes back 2 s (> 1 s): a stream restart, every setpoint answered. A
    0.3 s bag: the second play goes back 0.3 s: every setpoint is ``stamp_backwards``, and play
    exits 1 because the node answered none of them.
    """
    for name, duration, second_code in (('long', 2.0, 0), ('short', 0.3, 1)):
        start_ns = (1_600_000_000 + int(duration * 1000)) * 10**9  # a stamp range per bag
        series = paper_trajectory(100.0, duration, start_ns=start_ns)
        bag = write_bag(
            tmp_path / f'{name}.mcap',
            bags.topic_map(topics.SETPOINT_PARTS),
            setpoint_messages(series),
        )
        codes = []
        for k in range(2):
            argv = ['play', str(bag), '--output', str(tmp_path / f'{name}{k}.mcap')]
            codes.append(cli.main(argv + ['--timeout', '30', '--namespace', NAMESPACE]))
        text = capsys.readouterr().out
        assert codes == [0, second_code], text
        assert ('FAILED: the node answered none' in text) == bool(second_code), text
