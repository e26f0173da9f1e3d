"""
DDS tests of the node's start-up and shutdown.

Invalid parameter files exit non-zero naming the parameter; integers where doubles are declared
are accepted; SIGINT and SIGTERM exit 0 without a traceback; ``--help`` prints and starts
nothing. Every wait is bounded, but no test
asserts how long start-up or shutdown takes (the machine's load decides that, not the node).
"""

import signal
import subprocess
import sys

from node_helpers import (
    assert_matches_core,
    core_result,
    make_setpoint,
    NAMESPACE,
    NODE_NAME,
    NodeProcess,
    PARAMS_FILE,
    REPO,
    StampClock,
    TestClient,
)
import pytest
import yaml

#: Bound of the wait for the exit after a signal [s]: a hung node fails, a slow one does not.
EXIT_WAIT_S = 60.0


def write_params(tmp_path, edit):
    doc = yaml.safe_load(PARAMS_FILE.read_text())
    edit(doc[f'/**/{NODE_NAME}']['ros__parameters'])
    path = tmp_path / 'params.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


def _set(tree, dotted, value):
    *parents, leaf = dotted.split('.')
    for p in parents:
        tree = tree.setdefault(p, {})
    tree[leaf] = value


@pytest.mark.parametrize(
    'name,value',
    [
        ('piston.mass', -1.0),
        ('platform.inertia', [0.1, 0.2]),
        ('joint_names', 'leg_1'),
        ('leg_length_limits', [1.2, 0.6]),
        ('sync.queue_size', 1.5),
    ],
)
def test_invalid_parameter_file_exits_nonzero_naming_parameter(tmp_path, name, value):
    path = write_params(tmp_path, lambda p: _set(p, name, value))
    node = NodeProcess(params_file=path)
    try:
        code = node.wait_exit(timeout=EXIT_WAIT_S)
        log = node.log()
    finally:
        node.stop()
    assert code != 0, log
    assert f"'{name}'" in log, log


def test_integers_for_doubles_and_sigint(tmp_path):
    def edit(p):
        p['piston']['mass'] = 1  # YAML integer where a double is declared
        p['platform']['com'] = [0, 0, 0]
        p['cylinder']['com'] = 0

    path = write_params(tmp_path, edit)
    node = NodeProcess(params_file=path)
    client = None
    try:
        node.wait_ready()
        client = TestClient('stewart_startup_test_client')
        client.node_log = node.log
        client.wait_connected()
        (s,) = StampClock().take(1)
        sp = make_setpoint(s)
        client.publish_parts(sp)
        (msg,) = client.wait_joint_states([s])
        from stewart_dynamics import PlatformModel, PlatformParameters

        model = PlatformModel(PlatformParameters.from_yaml(path, NODE_NAME))
        assert model.params.cylinder_com == 0.0
        assert_matches_core(msg, core_result(model, sp), model.params.joint_names)
        node.proc.send_signal(signal.SIGINT)
        code = node.wait_exit(timeout=EXIT_WAIT_S)
        assert code == 0, node.log()
        assert 'Traceback' not in node.log(), node.log()
    finally:
        if client is not None:
            client.close()
        node.stop()


def test_sigterm_exits_zero():
    node = NodeProcess()
    try:
        node.wait_ready()
        node.proc.send_signal(signal.SIGTERM)
        code = node.wait_exit(timeout=EXIT_WAIT_S)
        assert code == 0, node.log()
        assert 'Traceback' not in node.log(), node.log()
    finally:
        node.stop()


def test_main_treats_an_rcl_error_after_shutdown_as_a_clean_exit(monkeypatch):
    """
    Exit 0 when the context was shut down under the executor (RCLError), raise otherwise.

    rclpy's signal handler can shut the context down while the executor builds a wait set; rcl then
    raises RCLError (a RuntimeError), not ExternalShutdownException. main() must exit 0 for that
    race, and must still raise a RuntimeError that happens while the context is alive.
    """
    import rclpy

    from stewart_dynamics.node import node as feedforward_node, runner

    def spin_shutdown_race(node):
        rclpy.shutdown()  # what the SIGTERM handler does
        raise RuntimeError('failed to initialize wait set: the given context is not valid')

    monkeypatch.setattr(runner.rclpy, 'spin', spin_shutdown_race)  # the runner every node uses
    assert feedforward_node.main(['--ros-args', '-r', f'__ns:={NAMESPACE}_main']) == 0

    def spin_real_failure(node):
        raise RuntimeError('a real failure')

    monkeypatch.setattr(runner.rclpy, 'spin', spin_real_failure)
    with pytest.raises(RuntimeError, match='a real failure'):
        feedforward_node.main(['--ros-args', '-r', f'__ns:={NAMESPACE}_main'])
    assert not rclpy.ok()  # the finally clause shut down in both cases


@pytest.mark.parametrize('module', ['stewart_dynamics.node.node',
                                    'stewart_dynamics.node.lifecycle_node'])
def test_help_prints_the_docstring_and_starts_no_node(module):
    p = subprocess.run([sys.executable, '-m', module, '--help'], capture_output=True, text=True,
                       timeout=60, cwd=str(REPO))
    assert p.returncode == 0, p.stderr
    assert 'stewart_feedforward' in p.stdout and '--ros-args' in p.stdout
    assert 'ready:' not in p.stdout + p.stderr
