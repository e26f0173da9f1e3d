"""
Test the stewart-dynamics command, live parts (DDS).

Covers play through a running node, demo and bounded waits. The DDS domain is isolated per pytest
session by test/conftest.py. Every wait is bounded (play's --timeout/--grace, subprocess timeouts).
"""

import os
from pathlib import Path
import re
import subprocess
import sys

import numpy as np
import pytest

from stewart_dynamics.tools import bags, cli
from stewart_dynamics.tools.trajectory import paper_trajectory

REPO = Path(__file__).resolve().parent.parent
PARAMS = REPO / 'config' / 'stewart_platform.yaml'
TRAJECTORY_BAG = REPO / 'bags' / 'paper_trajectory'
GOLDEN_BAG = REPO / 'bags' / 'paper_feedforward'


@pytest.fixture(scope='module')
def node(tmp_path_factory):
    log = tmp_path_factory.mktemp('node') / 'node.log'
    proc = cli.NodeProcess(PARAMS, log, dict(os.environ))
    yield proc
    code = proc.stop()
    assert code is not None, 'the node did not stop'


@pytest.mark.regression
def test_play_the_paper_trajectory_matches_the_golden_bag(node, tmp_path, capsys):
    """
    Regression test: the paper trajectory played through the live node gives the golden bag.

    bags/paper_feedforward is the package's own output, so the comparison detects a change, not an
    error; test_physics_reference.py checks a sample of the golden bag against the reference model.
    """
    out = tmp_path / 'live'
    report = cli.play(
        TRAJECTORY_BAG, out, discovery_timeout=30.0, grace=5.0, node_process=node.proc
    )
    assert report.lost == [] and report.unexpected == []
    assert report.received == report.sent == len(bags.read_setpoints(TRAJECTORY_BAG))
    assert report.latencies_ns.size == report.sent and (report.latencies_ns > 0).all()
    assert cli.main(['compare', str(out), str(GOLDEN_BAG)]) == 0
    assert 'compare: OK' in capsys.readouterr().out
    # the recording opens with both readers
    from rosbags.highlevel import AnyReader

    with AnyReader([out]) as r:
        assert r.message_count == 2 * report.sent
    assert len(bags.read_feedforward(out)) == report.sent


def test_play_command_with_trajectory_messages_equals_offline_replay(node, tmp_path, capsys):
    series = paper_trajectory(500.0, 0.4, start_ns=1_800_000_000 * 10**9)
    inp = bags.write_bag(
        tmp_path / 'md.mcap',
        {bags.TRAJECTORY_TOPIC: bags.TRAJECTORY_TYPE},
        bags.multidof_messages(series, 20),
    )
    assert (
        cli.main(
            [
                'play',
                str(inp),
                '--output',
                str(tmp_path / 'live.mcap'),
                '--rate-factor',
                '2',
                '--timeout',
                '30',
                '--strict',
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert f'{len(series)} setpoints sent' in text and 'lost (no output for the stamp): 0' in text
    assert (
        cli.main(['replay', str(inp), '--params', str(PARAMS), '--output', str(tmp_path / 'off')])
        == 0
    )
    assert (
        cli.main(
            [
                'compare',
                str(tmp_path / 'live.mcap'),
                str(tmp_path / 'off'),
                '--rtol',
                '1e-12',
                '--atol',
                '1e-12',
            ]
        )
        == 0
    )


def test_play_without_a_node_fails_within_its_timeout(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(
        'ROS_DOMAIN_ID', str((int(os.environ.get('ROS_DOMAIN_ID', '0')) + 50) % 200 + 1)
    )
    small = bags.write_bag(
        tmp_path / 's', bags.SETPOINT_TOPICS, bags.setpoint_messages(paper_trajectory(10.0, 0.5))
    )
    assert cli.main(['play', str(small), '--output', str(tmp_path / 'o'), '--timeout', '1']) == 2
    err = capsys.readouterr().err
    assert 'no stewart_feedforward node answered within 1 s' in err
    assert not (tmp_path / 'o').exists()


@pytest.mark.regression
def test_demo_end_to_end(tmp_path):
    """
    Run `stewart-dynamics demo` end to end (regression test).

    Its comparison of the live recording with the golden bag (the package's own output) is a
    regression check.
    """
    exe = Path(sys.executable).parent / 'stewart-dynamics'
    cmd = [str(exe)] if exe.exists() else [sys.executable, '-m', 'stewart_dynamics.tools.cli']
    # its own DDS domain: the module's node fixture is still running in the session's domain
    env = dict(
        os.environ, ROS_DOMAIN_ID=str((int(os.environ.get('ROS_DOMAIN_ID', '0')) + 25) % 200 + 1)
    )
    p = subprocess.run(
        cmd + ['demo', '--workdir', str(tmp_path / 'demo')],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    assert 'demo: OK' in p.stdout
    assert (
        p.stdout.count('compare: OK') == 2
    )  # against the offline replay and against the golden bag
    assert re.search(r'leg\s+length min\.\.max', p.stdout)
    pid = int(re.search(r'started stewart_feedforward \(pid (\d+)', p.stdout).group(1))
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)  # the node it started is gone
    png = tmp_path / 'demo' / 'paper_figures.png'
    assert png.read_bytes()[:4] == b'\x89PNG'
    live = bags.read_feedforward(tmp_path / 'demo' / 'paper_feedforward_live')
    golden = bags.read_feedforward(GOLDEN_BAG)
    np.testing.assert_array_equal(live.stamps, golden.stamps)
