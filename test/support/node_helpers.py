"""
Helpers of the DDS tests of the feedforward node (test/test_node_*.py).

* :class:`NodeProcess` - the node started as a subprocess (``python -m stewart_dynamics.node.node
  --ros-args --params-file config/stewart_platform.yaml ...``), log captured to a file, stopped
  with SIGINT.
* :class:`TestClient` - an rclpy node in the test process, in its OWN rclpy Context: publishers
  of the four setpoint topics, subscribers of the outputs and /diagnostics, parameter service
  clients. Every wait is bounded (:meth:`TestClient.wait_for`).
* :func:`make_setpoint` - deterministic, non-trivial setpoints (the feedforward layer's
  :class:`~stewart_dynamics.feedforward.setpoints.Setpoint`); :class:`StampClock` - strictly
  increasing stamps shared by the tests of one module (the node refuses stamps going backwards).

DDS isolation (test/conftest.py): a domain id per pytest session, discovery limited to localhost,
and the session's namespace :data:`NAMESPACE` for every node and client (inherited by the
subprocesses through the environment).
"""

from __future__ import annotations

import contextlib
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np

REPO = Path(__file__).resolve().parents[2]
PARAMS_FILE = REPO / 'config' / 'stewart_platform.yaml'
NODE_NAME = 'stewart_feedforward'

#: Bound of every wait in the DDS tests [s].
WAIT_TIMEOUT_S = 10.0
#: Time to start the node (imports, numba warm-up from cache, discovery) [s].
STARTUP_TIMEOUT_S = 30.0
#: Namespace of the node under test and of the test client: unique per pytest session
#: (test/conftest.py), so that even two sessions that drew the same ROS_DOMAIN_ID do not talk to
#: each other's node (and remapping is exercised).
NAMESPACE = os.environ.get('STEWART_TEST_NAMESPACE', f'/stewart_test_{os.getpid()}')
#: Outputs must equal the core to this absolute tolerance [m, m/s, N].
CORE_MATCH_TOL = 1e-12

HOME = np.array([0.0, 0.0, 0.78])


def node_command(
    *extra: str,
    params_file: Optional[Path] = PARAMS_FILE,
    namespace: str = NAMESPACE,
    module: str = 'stewart_dynamics.node.node',
) -> List[str]:
    """Return the node's command line: the module run by this interpreter (venv and colcon)."""
    cmd = [
        sys.executable,
        '-m',
        module,
        '--ros-args',
        '-r',
        f'__ns:={namespace}',
    ]
    if params_file is not None:
        cmd += ['--params-file', str(params_file)]
    for e in extra:
        cmd += ['-p', e]
    return cmd


def _namespaced_params(path: Path) -> Path:
    """
    Copy a parameter file, its node section ``stewart_feedforward:`` keyed ``/**/...``.

    rcl matches a plain key against ``/stewart_feedforward`` only, not inside a namespace; the copy
    is keyed ``/**/stewart_feedforward``.
    """
    import yaml

    doc = yaml.safe_load(Path(path).read_text())
    if isinstance(doc, dict) and NODE_NAME in doc:
        doc = {(f'/**/{NODE_NAME}' if k == NODE_NAME else k): v for k, v in doc.items()}
    fd, name = tempfile.mkstemp(prefix='stewart_params_', suffix='.yaml')
    with os.fdopen(fd, 'w') as f:
        yaml.safe_dump(doc, f)
    return Path(name)


def _interrupt_when_parent_dies() -> None:
    """Ask for SIGINT when the test process dies (Linux), so a killed pytest leaves no node."""
    if sys.platform.startswith('linux'):
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGINT)


class NodeProcess:
    """The node as a subprocess; ``log()`` returns its stdout+stderr so far."""

    def __init__(
        self,
        *overrides: str,
        params_file: Optional[Path] = PARAMS_FILE,
        rekey: bool = True,
        module: str = 'stewart_dynamics.node.node',
    ):
        self._logfile = tempfile.NamedTemporaryFile(
            prefix='stewart_node_', suffix='.log', delete=False
        )
        self._params_copy = None
        if (
            params_file is not None and rekey
        ):  # the file's "stewart_feedforward:" key must also match in NAMESPACE
            params_file = self._params_copy = _namespaced_params(params_file)
        env = dict(os.environ, PYTHONUNBUFFERED='1', RCUTILS_LOGGING_BUFFERED_STREAM='0')
        self.proc = subprocess.Popen(
            node_command(*overrides, params_file=params_file, module=module),
            stdout=self._logfile,
            stderr=subprocess.STDOUT,
            env=env,
            cwd=str(REPO),
            preexec_fn=_interrupt_when_parent_dies,
        )

    def log(self) -> str:
        return Path(self._logfile.name).read_text(errors='replace')

    def wait_ready(self, timeout: float = STARTUP_TIMEOUT_S) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if 'ready:' in self.log():
                return
            if self.proc.poll() is not None:
                raise AssertionError(f'node exited with {self.proc.returncode}:\n{self.log()}')
            time.sleep(0.05)
        raise AssertionError(f'node not ready after {timeout} s:\n{self.log()}')

    def wait_exit(self, timeout: float = WAIT_TIMEOUT_S) -> int:
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=5)
            raise AssertionError(f'node did not exit within {timeout} s:\n{self.log()}')

    def interrupt(self, timeout: float = WAIT_TIMEOUT_S) -> int:
        """SIGINT, then wait (bounded) for the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        return self.wait_exit(timeout)

    def stop(self) -> None:
        """Best-effort teardown: SIGINT, then SIGKILL; removes the log file."""
        try:
            if self.proc.poll() is None:
                self.interrupt()
        except AssertionError:
            pass
        finally:
            self._logfile.close()
            os.unlink(self._logfile.name)
            if self._params_copy is not None:
                os.unlink(self._params_copy)


class StampClock:
    """Strictly increasing stamps [ns] for one module's tests (1 ms apart, from a fixed epoch)."""

    def __init__(self, start_ns: int = 1_700_000_000 * 10**9, step_ns: int = 1_000_000):
        self._next = start_ns
        self.step_ns = step_ns

    def take(self, n: int = 1) -> List[int]:
        out = [self._next + k * self.step_ns for k in range(n)]
        self._next += (n + 1) * self.step_ns
        return out


def quaternion_from_rotvec(r: Sequence[float]) -> np.ndarray:
    """Return the unit quaternion (x, y, z, w) of the rotation vector r [rad]."""
    r = np.asarray(r, dtype=float)
    angle = float(np.linalg.norm(r))
    if angle == 0.0:
        return np.array([0.0, 0.0, 0.0, 1.0])
    axis = r / angle
    return np.concatenate([axis * math.sin(angle / 2), [math.cos(angle / 2)]])


def make_setpoint(stamp_ns: int, k: float = 0.0, frame: str = 'stewart_base', **overrides):
    """
    Return a deterministic setpoint near the home pose.

    ``overrides`` replace some of its six vectors (``position=...``, names of
    :data:`~stewart_dynamics.feedforward.setpoints.LAYOUT`); ``frame`` is its one frame id.
    """
    from stewart_dynamics.feedforward.setpoints import Setpoint

    vectors = {
        'position': HOME + 0.02 * np.array([math.sin(k), math.cos(k), 0.5 * math.sin(2 * k)]),
        'orientation': quaternion_from_rotvec([0.05 * math.sin(k), 0.04 * math.cos(k), 0.03]),
        'linear_velocity': np.array([0.1 * math.cos(k), -0.05, 0.02]),
        'angular_velocity': np.array([0.2, -0.1 * math.sin(k), 0.05]),
        'linear_acceleration': np.array([0.5, 0.3 * math.cos(k), -0.4]),
        'angular_acceleration': np.array([-0.3, 0.6, 0.2 * math.sin(k)]),
    }
    unknown = set(overrides) - set(vectors)
    assert not unknown, f'not a setpoint vector: {unknown}'
    vectors.update(overrides)
    return Setpoint.from_vectors(stamp_ns, frame_ids=(frame,), **vectors)


def core_result(model, setpoint):
    """Return the core's inverse dynamics of one setpoint (the quaternion as sent)."""
    from stewart_dynamics.feedforward.setpoints import SetpointBatch

    return model.inverse_dynamics(*SetpointBatch.from_setpoints([setpoint]).model_inputs())


class TestClient:
    """An rclpy node (own Context) that talks to the node under test; :meth:`close` it."""

    __test__ = False  # not a pytest class

    def __init__(self, name: str = 'stewart_test_client', depth: int = 1000):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray
        from trajectory_msgs.msg import MultiDOFJointTrajectory

        self.rclpy = rclpy
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context, namespace=NAMESPACE)
        self.node_log: Callable[[], str] = lambda: (
            ''
        )  # set to NodeProcess.log for timeout messages
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=depth,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        self.pub = {
            'pose': self.node.create_publisher(PoseStamped, 'platform/pose_setpoint', qos),
            'twist': self.node.create_publisher(TwistStamped, 'platform/twist_setpoint', qos),
            'accel': self.node.create_publisher(AccelStamped, 'platform/accel_setpoint', qos),
            'trajectory': self.node.create_publisher(
                MultiDOFJointTrajectory, 'platform/trajectory_setpoint', qos
            ),
        }
        self.joint_states: List = []
        self.efforts: List = []
        self.diagnostics: List = []
        self.node.create_subscription(
            JointState, 'legs/feedforward', self.joint_states.append, qos
        )
        self.node.create_subscription(
            Float64MultiArray, 'legs/effort_command', self.efforts.append, qos
        )
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.diagnostics.append, 10)

    # spinning
    # --------------------------------------------------------------------------------------
    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=min(0.02, max(0.0, deadline - time.monotonic())))

    def wait_for(
        self, predicate: Callable[[], bool], timeout: float = WAIT_TIMEOUT_S, what: str = ''
    ) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            self.executor.spin_once(timeout_sec=0.02)
        if predicate():
            return
        raise AssertionError(
            f'timed out after {timeout} s waiting for {what or predicate}; node log tail:\n'
            + self.node_log()[-3000:]
        )

    def subscribe_outputs(self, msg_type, topic_names: Sequence[str]) -> Dict[str, List]:
        """
        Subscribe to the node's outputs ``topic_names`` (relative); wait for their publishers.

        Returns ``{name: received messages}``, filled while the client spins.
        """
        got: Dict[str, List] = {name: [] for name in topic_names}
        for name in topic_names:
            self.node.create_subscription(msg_type, name, got[name].append, 1000)
        ns = self.node.get_namespace()
        self.wait_for(
            lambda: all(self.node.count_publishers(f'{ns}/{n}') >= 1 for n in topic_names),
            what=f'the publishers of {list(topic_names)}',
        )
        self.spin_for(0.3)
        return got

    def wait_connected(self, timeout: float = STARTUP_TIMEOUT_S) -> None:
        """Wait until the node's subscriptions match our publishers and its publishers ours."""

        def connected():
            return (
                all(p.get_subscription_count() >= 1 for p in self.pub.values())
                and self.node.count_publishers(f'{NAMESPACE}/legs/feedforward') >= 1
                and self.node.count_publishers(f'{NAMESPACE}/legs/effort_command') >= 1
                and self.node.count_publishers('/diagnostics') >= 1
            )

        self.wait_for(connected, timeout, "discovery of the node's topics")
        self.spin_for(0.3)  # let the reliable writer/reader handshakes finish

    # publishing
    # ------------------------------------------------------------------------------------
    def publish_parts(
        self,
        setpoint,
        order: Sequence[str] = ('pose', 'twist', 'accel'),
        gap_s: float = 0.0,
        frames: Optional[Dict[str, str]] = None,
    ) -> None:
        """
        Publish the parts of ``setpoint`` in ``order`` (a part may be left out), ``gap_s`` apart.

        It spins meanwhile, so that the node receives them in this order; ``frames`` overrides
        frame ids.
        """
        from stewart_dynamics.node.messages import setpoint_messages

        frame = setpoint.frame_ids[0] if setpoint.frame_ids else ''
        msgs = dict(zip(('pose', 'twist', 'accel'), setpoint_messages(setpoint, frame)))
        for part, f in (frames or {}).items():
            msgs[part].header.frame_id = f
        for part in order:
            self.pub[part].publish(msgs[part])
            if gap_s:
                self.spin_for(gap_s)

    def publish_trajectory(self, setpoints, start_ns: int, frame: str = 'stewart_base'):
        from stewart_dynamics.node.messages import trajectory_message

        msg = trajectory_message(setpoints, frame, start_ns)
        self.pub['trajectory'].publish(msg)
        return msg

    # outputs
    # ---------------------------------------------------------------------------------------
    def joint_state_for(self, stamp_ns: int):
        """Return the received JointState of that stamp, or None."""
        from stewart_dynamics.feedforward.stamps import to_ns

        for m in self.joint_states:
            if to_ns(m.header.stamp) == stamp_ns:
                return m
        return None

    def wait_joint_states(self, stamps: Sequence[int], timeout: float = WAIT_TIMEOUT_S) -> List:
        self.wait_for(
            lambda: all(self.joint_state_for(s) is not None for s in stamps),
            timeout,
            f'JointState for stamps {list(stamps)}',
        )
        return [self.joint_state_for(s) for s in stamps]

    def latest_diagnostics(self) -> Optional[Dict[str, str]]:
        """Key/values of the node's last DiagnosticStatus, plus ``_level`` and ``_message``."""
        for arr in reversed(self.diagnostics):
            for st in arr.status:
                if st.name.startswith(f'{NAMESPACE}/{NODE_NAME}:'):
                    d = {kv.key: kv.value for kv in st.values}
                    d['_level'] = st.level
                    d['_message'] = st.message
                    d['_hardware_id'] = st.hardware_id
                    return d
        return None

    def wait_diagnostics(
        self,
        predicate: Callable[[Dict[str, str]], bool],
        timeout: float = WAIT_TIMEOUT_S,
        what: str = '',
    ) -> Dict[str, str]:
        """Until a /diagnostics message satisfies ``predicate`` (messages come once a second)."""

        def ok():
            d = self.latest_diagnostics()
            return d is not None and predicate(d)

        self.wait_for(ok, timeout, what or 'diagnostics')
        return self.latest_diagnostics()

    def counter(self, key: str) -> int:
        d = self.latest_diagnostics()
        return int(d[key]) if d and key in d else 0

    # parameters
    # ------------------------------------------------------------------------------------
    def _call(self, srv_type, service: str, request, timeout: float = WAIT_TIMEOUT_S):
        client = self.node.create_client(srv_type, service)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise AssertionError(f'service {service} not available')
            future = client.call_async(request)
            self.wait_for(future.done, timeout, f'response of {service}')
            return future.result()
        finally:
            self.node.destroy_client(client)

    def set_parameters(self, values: Dict[str, object], atomically: bool = False):
        """Set parameters of the node; return the SetParametersResults (one if atomically)."""
        from rcl_interfaces.srv import SetParameters, SetParametersAtomically
        from rclpy.parameter import Parameter

        params = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        if atomically:
            req = SetParametersAtomically.Request(parameters=params)
            return [
                self._call(
                    SetParametersAtomically,
                    f'{NAMESPACE}/{NODE_NAME}/set_parameters_atomically',
                    req,
                ).result
            ]
        req = SetParameters.Request(parameters=params)
        return list(
            self._call(SetParameters, f'{NAMESPACE}/{NODE_NAME}/set_parameters', req).results
        )

    def get_parameters(self, names: Sequence[str]):
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        resp = self._call(
            GetParameters,
            f'{NAMESPACE}/{NODE_NAME}/get_parameters',
            GetParameters.Request(names=list(names)),
        )
        return [parameter_value_to_python(v) for v in resp.values]

    def describe_parameters(self, names: Sequence[str]):
        from rcl_interfaces.srv import DescribeParameters

        resp = self._call(
            DescribeParameters,
            f'{NAMESPACE}/{NODE_NAME}/describe_parameters',
            DescribeParameters.Request(names=list(names)),
        )
        return list(resp.descriptors)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def assert_matches_core(
    msg, result, joint_names, base_frame='stewart_base', tol=CORE_MATCH_TOL
) -> None:
    """Assert a JointState equals the core's result (lengths, rates, forces), names and frame."""
    assert list(msg.name) == list(joint_names)
    assert msg.header.frame_id == base_frame
    np.testing.assert_allclose(np.array(msg.position), result.lengths[0], rtol=0, atol=tol)
    np.testing.assert_allclose(np.array(msg.velocity), result.rates[0], rtol=0, atol=tol)
    np.testing.assert_allclose(np.array(msg.effort), result.forces[0], rtol=0, atol=tol)


@contextlib.contextmanager
def running_node(
    *node_args: str,
    client_name: str = 'stewart_test_client',
    params_file: Optional[Path] = PARAMS_FILE,
    rekey: bool = True,
):
    """
    Run a node subprocess (``NodeProcess(*node_args, ...)``) and a connected :class:`TestClient`.

    Both are torn down at exit; at a normal exit the node must still be alive (it never dies on
    what a test sent).
    """
    node = NodeProcess(*node_args, params_file=params_file, rekey=rekey)
    client = None
    try:
        node.wait_ready()
        client = TestClient(client_name)
        client.node_log = node.log
        client.wait_connected()
        yield node, client
        assert node.proc.poll() is None, 'the node died:\n' + node.log()
    finally:
        if client is not None:
            client.close()
        node.stop()
