"""
Bags built from message dicts for the tests: the builders, ``write_bag`` and ``resolve_mcap``.

The package writes its bags with the vectorised codec (:mod:`stewart_dynamics.bags.cdr`); these
helpers build the same messages one by one as plain dicts, encoded by ``mcap_ros2``'s own
encoders through :meth:`~stewart_dynamics.bags.BagWriter.write`, so that a test checks the codec
against an independent path. Each builder yields ``(topic, log_time_ns, message dict)`` triples;
topics are the absolute names of the topic table in ``namespace`` (``''``: the root namespace),
stamps go through the one stamp codec, and frames and units follow the node: setpoints in the
base frame R_b, SI units; ``legs/feedforward`` a ``sensor_msgs/JointState`` with ``position`` =
leg lengths l_i [m], ``velocity`` = dl_i/dt [m/s], ``effort`` = actuator forces Gamma_i [N];
``legs/effort_command`` a ``std_msgs/Float64MultiArray`` with the six forces [N].
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, Iterable, Iterator, Mapping, Sequence, Tuple

import numpy as np
from stewart_dynamics.bags import BagError, BagWriter, time_dict
from stewart_dynamics.bags.base import PathLike
from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.setpoints import SetpointBatch

#: One message for a writer: (absolute topic, log time [ns], message as a dict).
Entry = Tuple[str, int, dict]
_MAGIC = b'\x89MCAP0\r\n'


def _vec(v: Sequence[float]) -> Dict[str, float]:
    return {'x': float(v[0]), 'y': float(v[1]), 'z': float(v[2])}


def _quat(q: Sequence[float]) -> Dict[str, float]:
    return {'x': float(q[0]), 'y': float(q[1]), 'z': float(q[2]), 'w': float(q[3])}


def _pair(a: Sequence[float], b: Sequence[float]) -> Dict[str, dict]:
    return {'linear': _vec(a), 'angular': _vec(b)}


def setpoint_messages(batch: SetpointBatch, namespace: str = '') -> Iterator[Entry]:
    """
    Yield the three setpoint messages (pose, twist, accel) of every setpoint, log time = stamp.

    PoseStamped, TwistStamped and AccelStamped with the same ``header.stamp`` and
    ``batch.frame_id``, in setpoint order.
    """
    pose, twist, accel = (topics.absolute(t, namespace) for t in topics.SETPOINT_PARTS)
    rows = batch.values.tolist()
    for stamp_ns, v in zip(batch.stamps.tolist(), rows):
        header = {'stamp': time_dict(stamp_ns), 'frame_id': batch.frame_id}
        yield (
            pose,
            stamp_ns,
            {'header': header, 'pose': {'position': _vec(v[0:3]), 'orientation': _quat(v[3:7])}},
        )
        yield twist, stamp_ns, {'header': header, 'twist': _pair(v[7:10], v[10:13])}
        yield accel, stamp_ns, {'header': header, 'accel': _pair(v[13:16], v[16:19])}


def multidof_messages(
    batch: SetpointBatch,
    points_per_message: int = 100,
    joint_name: str = 'platform',
    namespace: str = '',
) -> Iterator[Entry]:
    """
    Yield the setpoints as MultiDOFJointTrajectory messages of ``points_per_message`` points.

    A message's header.stamp (and log time) is the stamp of its first setpoint; each point's
    ``time_from_start`` is the offset of its own stamp, so that stamp = header.stamp +
    time_from_start exactly [ns]. Each point carries one transform, one velocity and one
    acceleration (the platform DOF ``joint_name``).
    """
    topic = topics.absolute(topics.TRAJECTORY, namespace)
    all_stamps = batch.stamps.tolist()
    rows = batch.values.tolist()
    n = len(all_stamps)
    for start in range(0, n, points_per_message):
        t0 = all_stamps[start]
        points = [
            {
                'transforms': [{'translation': _vec(v[0:3]), 'rotation': _quat(v[3:7])}],
                'velocities': [_pair(v[7:10], v[10:13])],
                'accelerations': [_pair(v[13:16], v[16:19])],
                'time_from_start': time_dict(s - t0),
            }
            for s, v in zip(
                all_stamps[start:start + points_per_message],
                rows[start:start + points_per_message],
            )
        ]
        yield (
            topic,
            t0,
            {
                'header': {'stamp': time_dict(t0), 'frame_id': batch.frame_id},
                'joint_names': [joint_name],
                'points': points,
            },
        )


def feedforward_messages(
    stamps_ns: np.ndarray,
    lengths: np.ndarray,
    rates: np.ndarray,
    forces: np.ndarray,
    joint_names: Sequence[str],
    frame_id: str,
    namespace: str = '',
    joint_state: bool = True,
    effort_command: bool = True,
) -> Iterator[Entry]:
    """
    Yield the node's outputs per setpoint: ``legs/feedforward`` and ``legs/effort_command``.

    JointState: header.stamp = setpoint stamp, frame_id = base frame, name = joint names, position
    = l_i [m], velocity = dl_i/dt [m/s], effort = Gamma_i [N]; the Float64MultiArray holds the six
    forces (one layout dimension ``legs``, size 6). Inputs (M,) [ns] and (M, 6). Log time = the
    setpoint stamp (0 for a negative stamp, which a log time cannot be). ``joint_state`` and
    ``effort_command`` select the outputs (the node's ``outputs.*`` switches).
    """
    js_topic = topics.absolute(topics.JOINT_STATE, namespace)
    ef_topic = topics.absolute(topics.EFFORT_COMMAND, namespace)
    names = list(joint_names)
    layout = {'dim': [{'label': 'legs', 'size': 6, 'stride': 6}], 'data_offset': 0}
    for s, length, rate, force in zip(
        np.asarray(stamps_ns).tolist(),
        np.asarray(lengths, dtype=float).tolist(),
        np.asarray(rates, dtype=float).tolist(),
        np.asarray(forces, dtype=float).tolist(),
    ):
        log_time = max(s, 0)
        if joint_state:
            yield (
                js_topic,
                log_time,
                {
                    'header': {'stamp': time_dict(s), 'frame_id': frame_id},
                    'name': names,
                    'position': length,
                    'velocity': rate,
                    'effort': force,
                },
            )
        if effort_command:
            yield ef_topic, log_time, {'layout': layout, 'data': force}


def write_bag(
    path: PathLike, topics: Mapping[str, str], messages: Iterable[Tuple[str, int, Any]]
) -> Path:
    """Write ``(topic, log_time_ns, msg)`` triples to a new bag at ``path`` atomically."""
    with BagWriter(path, topics) as w:
        for topic, t, msg in messages:
            w.write(topic, t, msg)
    return w.path


def resolve_mcap(path: PathLike) -> Path:
    """
    Return the ``.mcap`` file of a bag: ``path`` itself, or the one file of a rosbag2 directory.

    Raises :class:`BagError` for a missing path, a file that is not MCAP or a malformed directory.
    """
    p = Path(path)
    if not p.exists():
        raise BagError(f'{p}: no such file or directory')
    if p.is_file():
        with open(p, 'rb') as f:
            magic = f.read(8)
        if magic != _MAGIC:
            raise BagError(f'{p}: not an MCAP file (bad magic bytes)')
        return p
    meta = p / 'metadata.yaml'
    if not meta.is_file():
        raise BagError(f'{p}: not a rosbag2 directory (no metadata.yaml)')
    import yaml

    try:
        info = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
        storage = info.get('storage_identifier')
        files = list(info['relative_file_paths'])
    except Exception as exc:  # noqa: BLE001 - any malformation is the same user-facing problem
        raise BagError(
            f'{meta}: malformed rosbag2 metadata ({type(exc).__name__}: {exc})'
        ) from None
    if storage != 'mcap':
        raise BagError(f"{p}: storage '{storage}' is not supported (only mcap)")
    if len(files) != 1:
        raise BagError(f'{p}: expected one storage file, metadata.yaml lists {len(files)}')
    f = p / Path(files[0]).name
    if not f.is_file():
        raise BagError(f'{p}: storage file {f.name} listed in metadata.yaml is missing')
    return resolve_mcap(f)
