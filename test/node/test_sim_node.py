"""
``stewart_sim_node`` over DDS: it follows ``motors/feedforward`` and publishes the plant.

The node runs as a subprocess in the session's namespace (test/conftest.py isolates DDS). The test
publishes the model's motor feedforward of the paper trajectory (PlatformModel: the numbers the
feedforward node publishes on ``motors/feedforward``) and checks ``motors/joint_states``,
``legs/joint_states``, ``platform/pose`` and ``/clock``: names, stamps, frame ids, and values.

* lock-step (``clock:=feedforward``): every message steps the plant to its stamp; the outputs
  carry the setpoint stamps and equal the offline ``simulate`` of the same setpoints (the same
  loop), and the closed loop tracks (RMS leg error below 1 um; 0.34 um on the full 4 s run).
* real time (``clock:=wall``): a steady timer steps the plant at ``rate_hz``; with a constant
  reference at the start pose the platform stays there (the drives hold it against gravity).
"""

import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

from node_helpers import NAMESPACE, REPO, STARTUP_TIMEOUT_S, WAIT_TIMEOUT_S
import numpy as np
import pytest

from stewart_dynamics.feedforward import stamps
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.model.kinematics import bryan_quaternions
from stewart_dynamics.model.model import PlatformModel
from stewart_dynamics.paths import default_params
from stewart_dynamics.simulation.simulate import simulate
from stewart_dynamics.trajectories.paper import HOME_POSITION, PAPER_ANGLES_DEG, paper_trajectory
from stewart_dynamics.trajectories.rotating import rotating_trajectory

PARAMS = load_config(default_params()).params


class SimProcess:
    """The sim node as a subprocess (log to a temp file), stopped with SIGINT."""

    def __init__(self, *overrides: str):
        self.logfile = tempfile.NamedTemporaryFile(prefix='stewart_sim_', suffix='.log',
                                                   delete=False)
        cmd = [sys.executable, '-m', 'stewart_dynamics.node.sim_node', '--ros-args',
               '-r', f'__ns:={NAMESPACE}']
        for o in overrides:
            cmd += ['-p', o]
        self.proc = subprocess.Popen(
            cmd, stdout=self.logfile, stderr=subprocess.STDOUT, cwd=str(REPO),
            env=dict(os.environ, PYTHONUNBUFFERED='1', RCUTILS_LOGGING_BUFFERED_STREAM='0'),
        )

    def log(self) -> str:
        return Path(self.logfile.name).read_text(errors='replace')

    def stop(self) -> int:
        """Stop the node (SIGINT); its whole log stays readable as :attr:`final_log`."""
        try:
            if self.proc.poll() is None:
                self.proc.send_signal(signal.SIGINT)
            code = self.proc.wait(timeout=WAIT_TIMEOUT_S)
            self.final_log = self.log()
            return code
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=5)
            raise AssertionError(f'sim node did not exit on SIGINT:\n{self.log()}')
        finally:
            self.logfile.close()
            os.unlink(self.logfile.name)


class Client:
    """Publisher of motors/feedforward, subscribers of the plant's topics (own rclpy context)."""

    def __init__(self):
        from geometry_msgs.msg import PoseStamped
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState

        self.rclpy = rclpy
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('stewart_sim_test', context=self.context,
                                      namespace=NAMESPACE)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.JointState = JointState
        self.pub = self.node.create_publisher(JointState, 'motors/feedforward', 1000)
        self.got = {'motors': [], 'legs': [], 'pose': [], 'clock': []}
        self.node.create_subscription(JointState, 'motors/joint_states',
                                      self.got['motors'].append, 1000)
        self.node.create_subscription(JointState, 'legs/joint_states',
                                      self.got['legs'].append, 1000)
        self.node.create_subscription(PoseStamped, 'platform/pose', self.got['pose'].append, 1000)
        self.node.create_subscription(Clock, '/clock', self.got['clock'].append, 1000)

    def wait_for(self, predicate, timeout, what, log=lambda: ''):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            self.executor.spin_once(timeout_sec=0.02)
        if not predicate():
            raise AssertionError(f'timed out after {timeout} s waiting for {what}:\n{log()}')

    def publish(self, stamp_ns, theta, omega, tau):
        from builtin_interfaces.msg import Time

        m = self.JointState()
        sec, nsec = divmod(int(stamp_ns), 10**9)
        m.header.stamp = Time(sec=sec, nanosec=nsec)
        m.header.frame_id = PARAMS.base_frame
        m.name = list(PARAMS.actuator_joint_names)
        m.position, m.velocity, m.effort = (list(map(float, v)) for v in (theta, omega, tau))
        self.pub.publish(m)

    def close(self):
        try:
            self.node.destroy_node()
        finally:
            self.rclpy.try_shutdown(context=self.context)


@pytest.fixture()
def client():
    c = Client()
    try:
        yield c
    finally:
        c.close()


def _start(client, *overrides):
    sim = SimProcess(*overrides)
    client.wait_for(
        lambda: client.pub.get_subscription_count() >= 1
        and all(client.node.count_publishers(f'{NAMESPACE}/{t}') >= 1
                for t in ('motors/joint_states', 'legs/joint_states', 'platform/pose')),
        STARTUP_TIMEOUT_S, 'discovery of the sim node', sim.log,
    )
    return sim


def test_default_start_pose_is_the_paper_trajectory_start():
    sp = paper_trajectory(1000.0, 0.01)
    np.testing.assert_allclose(sp.position[0], HOME_POSITION, rtol=0, atol=1e-15)
    a = np.radians(PAPER_ANGLES_DEG)
    q = bryan_quaternions(a[:1], a[1:2], a[2:])[0]
    np.testing.assert_allclose(np.abs(q @ sp.orientation[0]), 1.0, rtol=0, atol=1e-14)


def _arrays(msgs):
    return (np.array([stamps.to_ns(m.header.stamp) for m in msgs], dtype=np.int64),
            np.array([m.position for m in msgs]), np.array([m.velocity for m in msgs]),
            np.array([m.effort for m in msgs]))


def test_lockstep_closed_loop_equals_simulate_and_tracks(client):
    """clock:=feedforward: one output per command, stamped with it; equal to simulate()."""
    setpoints = paper_trajectory(1000.0, 4.0).select(slice(0, 400))  # its first 0.4 s
    ff = PlatformModel(PARAMS).inverse_dynamics(*setpoints.model_inputs())
    sim = _start(client, 'clock:=feedforward', 'publish_clock:=true')
    try:
        n = len(setpoints)
        for k in range(n):
            client.publish(setpoints.stamps[k], ff.motor_positions[k], ff.motor_velocities[k],
                           ff.motor_torques[k])
            if k % 50 == 49 or k == n - 1:  # stay within the node's queue
                client.wait_for(lambda: len(client.got['pose']) >= k + 1, WAIT_TIMEOUT_S,
                                f'{k + 1} plant outputs', sim.log)
        client.wait_for(lambda: len(client.got['clock']) >= n, WAIT_TIMEOUT_S, '/clock')
    finally:
        assert sim.stop() == 0
    got = client.got
    assert len(got['motors']) == len(got['legs']) == len(got['pose']) == n
    m_stamps, theta, omega, tau = _arrays(got['motors'])
    l_stamps, length, rate, force = _arrays(got['legs'])
    np.testing.assert_array_equal(m_stamps, setpoints.stamps)
    np.testing.assert_array_equal(l_stamps, setpoints.stamps)
    assert [stamps.to_ns(p.header.stamp) for p in got['pose']] == setpoints.stamps.tolist()
    assert [stamps.to_ns(c.clock) for c in got['clock']] == setpoints.stamps.tolist()
    assert {tuple(m.name) for m in got['motors']} == {tuple(PARAMS.actuator_joint_names)}
    assert {tuple(m.name) for m in got['legs']} == {tuple(PARAMS.joint_names)}
    assert {m.header.frame_id for m in got['motors'] + got['legs'] + got['pose']} == {
        PARAMS.base_frame}
    r = simulate(setpoints, PARAMS)
    np.testing.assert_allclose(theta, r.motor_positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(omega, r.motor_velocities, rtol=0, atol=1e-9)
    np.testing.assert_allclose(tau, r.applied_torques, rtol=0, atol=1e-9)
    np.testing.assert_allclose(length, r.leg_lengths, rtol=0, atol=1e-14)
    np.testing.assert_allclose(force, r.leg_forces, rtol=1e-12, atol=1e-9)
    # the loop tracks: legs and platform pose against the references
    e_leg = length - ff.lengths
    assert float(np.sqrt(np.mean(e_leg ** 2))) < 1e-6  # 0.70 um (0.4 s; 4.3 um platform max)
    pos = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                    for p in got['pose']])
    assert np.abs(pos - setpoints.position).max() < 5e-6


def test_wall_clock_holds_the_start_pose(client):
    """clock:=wall: the timer steps in real time; a constant reference at the start is held."""
    sp = paper_trajectory(1000.0, 0.01).select(slice(0, 1))
    ff = PlatformModel(PARAMS).inverse_dynamics(*sp.model_inputs())
    sim = _start(client, 'rate_hz:=500.0')
    try:
        client.publish(0, ff.motor_positions[0], np.zeros(6), ff.motor_torques[0])
        t0 = time.monotonic()
        client.wait_for(lambda: len(client.got['pose']) >= 300, 20.0, '300 outputs', sim.log)
        elapsed = time.monotonic() - t0
    finally:
        assert sim.stop() == 0
    got = client.got
    s = np.array([stamps.to_ns(p.header.stamp) for p in got['pose']])
    assert (np.diff(s) > 0).all()
    assert elapsed > 300 / 500.0 * 0.5  # no faster than real time (x 2 for discovery slack)
    assert {tuple(m.name) for m in got['motors']} == {tuple(PARAMS.actuator_joint_names)}
    pos = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                    for p in got['pose'][-50:]])
    np.testing.assert_allclose(pos, np.broadcast_to(sp.position[0], pos.shape), rtol=0,
                               atol=20e-6)


def test_lockstep_gaps_refusals_typos_and_a_far_first_command_are_said(client):
    """
    What a hand-built graph gets wrong is logged: a typo, a far start, a gap, a replayed stamp.

    ``rate_hz:=500`` (an integer for a double) is accepted; ``clok`` is named as not this node's;
    the first command is 0.3 s into the trajectory, millimetres from the start pose; a command is
    skipped (a 2 ms step among 1 ms steps); a stamp is sent again. The summary at the stop counts
    them.
    """
    sp = paper_trajectory(1000.0, 0.4).select(slice(300, 306))
    ff = PlatformModel(PARAMS).inverse_dynamics(*sp.model_inputs())
    sim = _start(client, 'clock:=feedforward', 'start:=pose', 'rate_hz:=500', 'clok:=wall')
    try:
        for k in (0, 1, 2, 4, 3, 5):  # 4 after 2: a gap; 3 after 4: not later than the last
            client.publish(sp.stamps[k], ff.motor_positions[k], ff.motor_velocities[k],
                           ff.motor_torques[k])
        client.wait_for(lambda: len(client.got['pose']) >= 5, WAIT_TIMEOUT_S, '5 outputs',
                        sim.log)
    finally:
        assert sim.stop() == 0
    log = sim.final_log
    assert "ignoring 1 parameter(s) that are not this node's (a typo?): clok" in log, log
    assert "mm of leg length from the plant's start pose" in log, log
    assert 'lock-step gap: 2 ms' in log and 'the commands come every 1 ms' in log, log
    assert 'refused: not later than the last' in log and 'restart it for the next' in log, log
    assert 'plant stopped: 5 commands followed, 1 refused, 1 lock-step gaps' in log, log
    assert len(client.got['pose']) == 5


def test_lockstep_starts_in_the_first_commands_state(client):
    """
    start:=first_command (the default): a command mid-motion puts the plant in its state.

    The pose from the forward kinematics of the commanded leg lengths, the twist from the rates:
    the loop is the offline ``simulate`` started at the first setpoint's pose and twist, to the
    forward kinematics' accuracy, with no start-up transient.
    """
    sp = rotating_trajectory(1000.0, 1.0).select(slice(500, 560))
    assert np.abs(sp.values[0, 7:13]).max() > 0.05  # moving
    ff = PlatformModel(PARAMS).inverse_dynamics(*sp.model_inputs())
    sim = _start(client, 'clock:=feedforward')
    try:
        for k in range(len(sp)):
            client.publish(sp.stamps[k], ff.motor_positions[k], ff.motor_velocities[k],
                           ff.motor_torques[k])
        client.wait_for(lambda: len(client.got['legs']) >= len(sp), WAIT_TIMEOUT_S,
                        f'{len(sp)} outputs', sim.log)
    finally:
        assert sim.stop() == 0
    assert "from the plant's start pose" not in sim.final_log
    _, length, rate, _ = _arrays(client.got['legs'])
    r = simulate(sp, PARAMS)
    np.testing.assert_allclose(length, r.leg_lengths, rtol=0, atol=1e-10)
    np.testing.assert_allclose(rate, r.leg_rates, rtol=0, atol=1e-8)
    # not what a start at rest gives: that run is micrometres away (a start-up transient)
    at_rest = simulate(sp, PARAMS, start_at_rest=True)
    assert np.abs(length - at_rest.leg_lengths).max() > 1e-6


def test_start_pose_is_initial_position_and_orientation(client):
    """
    start:=pose: the plant starts at ``initial_position`` / ``initial_orientation``, at rest.

    A pose away from the default (0.2 rad about z, 3 cm off centre), held by its own command: the
    first output is that pose and the command is not "far from the plant's start".
    """
    half = 0.1
    q = np.array([0.0, 0.0, np.sin(half), np.cos(half)])
    p = np.array([0.03, -0.02, 0.76])
    z = np.zeros((1, 3))
    ff = PlatformModel(PARAMS).inverse_dynamics(p[None], q[None], z, z, z, z)
    sim = _start(client, 'clock:=feedforward', 'start:=pose',
                 f'initial_position:=[{", ".join(map(repr, p.tolist()))}]',
                 f'initial_orientation:=[{", ".join(map(repr, q.tolist()))}]')
    try:
        for k in range(3):
            client.publish(10**9 + k * 10**6, ff.motor_positions[0], np.zeros(6),
                           ff.motor_torques[0])
        client.wait_for(lambda: len(client.got['pose']) >= 3, WAIT_TIMEOUT_S, '3 outputs',
                        sim.log)
    finally:
        assert sim.stop() == 0
    assert "from the plant's start pose" not in sim.final_log
    first = client.got['pose'][0].pose
    o = first.orientation
    np.testing.assert_allclose([o.x, o.y, o.z, o.w], q, rtol=0, atol=1e-9)
    np.testing.assert_allclose([first.position.x, first.position.y, first.position.z], p,
                               rtol=0, atol=1e-9)
    _, length, _, _ = _arrays(client.got['legs'][:1])
    np.testing.assert_allclose(length[0], ff.lengths[0], rtol=0, atol=1e-9)


def test_help_prints_the_parameters_and_starts_nothing():
    p = subprocess.run([sys.executable, '-m', 'stewart_dynamics.node.sim_node', '--help'],
                       capture_output=True, text=True, timeout=STARTUP_TIMEOUT_S, cwd=str(REPO))
    assert p.returncode == 0, p.stderr
    for name in ('plant_file', 'model_file', 'kp', 'clock', 'queue_depth', 'publish_clock',
                 '--ros-args'):
        assert name in p.stdout
    assert 'plant ready' not in p.stdout + p.stderr


@pytest.mark.parametrize('override, message', [
    ('kp:=abc', "parameter 'kp': must be a number"),
    ('initial_position:=[0.0, 0.78]', "parameter 'initial_position': must have 3 numbers"),
    ('clock:=bogus', "parameter 'clock': must be one of 'wall', 'feedforward'"),
    ('plant_file:=/nonexistent/plant.yaml', 'no such file'),
    ('queue_depth:=0', "parameter 'queue_depth'"),
    ('rate_hz:=0.0', "parameter 'rate_hz': must be > 0"),
    # a drive 10^6 times too stiff for a 1 ms cycle: the plant diverges at the first ticks, and
    # the node says so in one FATAL line instead of a traceback
    ('kp:=1.0e6', 'the plant diverged'),
])
def test_bad_parameter_exits_1_with_the_reason(override, message):
    sim = SimProcess(override)
    try:
        code = sim.proc.wait(timeout=STARTUP_TIMEOUT_S)
        log = sim.log()
    finally:
        sim.stop()
    assert code == 1, log
    assert message in log, log
    assert 'Traceback' not in log, log
