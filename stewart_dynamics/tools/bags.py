"""Reading and writing rosbag2 MCAP bags without rclpy (``mcap`` + ``mcap-ros2-support``).

Two layers:

* **I/O** (:class:`BagWriter`, :func:`bag_topics`, :func:`read_messages`): a bag is either a rosbag2
  directory (``metadata.yaml``, format version 9 as written by ROS 2 Jazzy, plus one ``.mcap``) or a bare
  ``.mcap`` file. Messages are CDR-encoded with embedded ``ros2msg`` schemas (the concatenated
  ``MSG: pkg/Type`` text), so any rosbag2/MCAP reader can decode them without the message packages. Writing
  is atomic: everything goes to a temporary sibling first and is renamed into place by
  :meth:`BagWriter.close`; on error nothing is left behind. Every problem with an input bag raises
  :class:`BagError` with a one-line message naming the path and the problem.
* **Pure conversions** between messages and arrays (:func:`setpoint_messages`, :func:`multidof_messages`,
  :func:`pair_setpoints`, :func:`feedforward_messages`, :func:`feedforward_arrays`). Stamps are integer
  nanoseconds since the epoch everywhere; ``builtin_interfaces/Time`` is ``sec * 10^9 + nanosec``.

Frames and units follow the node: setpoints are in the base frame R_b (``header.frame_id``), SI units;
``/legs/feedforward`` is ``sensor_msgs/JointState`` with ``position`` = leg lengths l_i [m], ``velocity`` =
dl_i/dt [m/s], ``effort`` = actuator forces Gamma_i [N] (Gamma_i > 0 extends leg i); ``/legs/effort_command``
is ``std_msgs/Float64MultiArray`` with the six forces [N].
"""

from __future__ import annotations

import copy
import dataclasses
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

import numpy as np

from stewart_dynamics.tools.trajectory import SetpointSeries

__all__ = [
    'BagError',
    'BagMessage',
    'BagWriter',
    'MSGDEFS',
    'TYPE_HASHES',
    'POSE_TOPIC',
    'TWIST_TOPIC',
    'ACCEL_TOPIC',
    'TRAJECTORY_TOPIC',
    'FEEDFORWARD_TOPIC',
    'EFFORT_TOPIC',
    'POSE_TYPE',
    'TWIST_TYPE',
    'ACCEL_TYPE',
    'TRAJECTORY_TYPE',
    'JOINT_STATE_TYPE',
    'FLOAT64_ARRAY_TYPE',
    'SETPOINT_TOPICS',
    'OUTPUT_TOPICS',
    'ns_to_time',
    'time_to_ns',
    'resolve_mcap',
    'bag_topics',
    'read_messages',
    'write_bag',
    'setpoint_messages',
    'multidof_messages',
    'RawSetpoints',
    'read_setpoints',
    'pair_setpoints',
    'unpack_trajectories',
    'feedforward_messages',
    'FeedforwardSeries',
    'feedforward_arrays',
    'read_feedforward',
]

POSE_TOPIC = '/platform/pose_setpoint'
TWIST_TOPIC = '/platform/twist_setpoint'
ACCEL_TOPIC = '/platform/accel_setpoint'
TRAJECTORY_TOPIC = '/platform/trajectory_setpoint'
FEEDFORWARD_TOPIC = '/legs/feedforward'
EFFORT_TOPIC = '/legs/effort_command'

POSE_TYPE = 'geometry_msgs/msg/PoseStamped'
TWIST_TYPE = 'geometry_msgs/msg/TwistStamped'
ACCEL_TYPE = 'geometry_msgs/msg/AccelStamped'
TRAJECTORY_TYPE = 'trajectory_msgs/msg/MultiDOFJointTrajectory'
JOINT_STATE_TYPE = 'sensor_msgs/msg/JointState'
FLOAT64_ARRAY_TYPE = 'std_msgs/msg/Float64MultiArray'

SETPOINT_TOPICS = {POSE_TOPIC: POSE_TYPE, TWIST_TOPIC: TWIST_TYPE, ACCEL_TOPIC: ACCEL_TYPE}
OUTPUT_TOPICS = {FEEDFORWARD_TOPIC: JOINT_STATE_TYPE, EFFORT_TOPIC: FLOAT64_ARRAY_TYPE}

_NS = 1_000_000_000
_SEP = '=' * 80 + '\n'

_DEF = {
    'std_msgs/Header': 'builtin_interfaces/Time stamp\nstring frame_id\n',
    'builtin_interfaces/Time': 'int32 sec\nuint32 nanosec\n',
    'builtin_interfaces/Duration': 'int32 sec\nuint32 nanosec\n',
    'geometry_msgs/Pose': 'geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n',
    'geometry_msgs/Point': 'float64 x\nfloat64 y\nfloat64 z\n',
    'geometry_msgs/Quaternion': 'float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n',
    'geometry_msgs/Vector3': 'float64 x\nfloat64 y\nfloat64 z\n',
    'geometry_msgs/Twist': 'geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n',
    'geometry_msgs/Accel': 'geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n',
    'geometry_msgs/Transform': 'geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n',
    'trajectory_msgs/MultiDOFJointTrajectoryPoint': (
        'geometry_msgs/Transform[] transforms\ngeometry_msgs/Twist[] velocities\n'
        'geometry_msgs/Twist[] accelerations\nbuiltin_interfaces/Duration time_from_start\n'
    ),
    'std_msgs/MultiArrayLayout': 'std_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n',
    'std_msgs/MultiArrayDimension': 'string label\nuint32 size\nuint32 stride\n',
}


def _msgdef(top: str, deps: Sequence[str]) -> str:
    return top + ''.join(f'{_SEP}MSG: {d}\n{_DEF[d]}' for d in deps)


#: ros2msg schema text (top-level definition followed by every dependency, the rosbag2 format).
MSGDEFS: dict[str, str] = {
    POSE_TYPE: _msgdef(
        'std_msgs/Header header\ngeometry_msgs/Pose pose\n',
        [
            'std_msgs/Header',
            'builtin_interfaces/Time',
            'geometry_msgs/Pose',
            'geometry_msgs/Point',
            'geometry_msgs/Quaternion',
        ],
    ),
    TWIST_TYPE: _msgdef(
        'std_msgs/Header header\ngeometry_msgs/Twist twist\n',
        [
            'std_msgs/Header',
            'builtin_interfaces/Time',
            'geometry_msgs/Twist',
            'geometry_msgs/Vector3',
        ],
    ),
    ACCEL_TYPE: _msgdef(
        'std_msgs/Header header\ngeometry_msgs/Accel accel\n',
        [
            'std_msgs/Header',
            'builtin_interfaces/Time',
            'geometry_msgs/Accel',
            'geometry_msgs/Vector3',
        ],
    ),
    TRAJECTORY_TYPE: _msgdef(
        'std_msgs/Header header\nstring[] joint_names\ntrajectory_msgs/MultiDOFJointTrajectoryPoint[] points\n',
        [
            'std_msgs/Header',
            'builtin_interfaces/Time',
            'trajectory_msgs/MultiDOFJointTrajectoryPoint',
            'geometry_msgs/Transform',
            'geometry_msgs/Vector3',
            'geometry_msgs/Quaternion',
            'geometry_msgs/Twist',
            'builtin_interfaces/Duration',
        ],
    ),
    JOINT_STATE_TYPE: _msgdef(
        'std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n',
        ['std_msgs/Header', 'builtin_interfaces/Time'],
    ),
    FLOAT64_ARRAY_TYPE: _msgdef(
        'std_msgs/MultiArrayLayout layout\nfloat64[] data\n',
        ['std_msgs/MultiArrayLayout', 'std_msgs/MultiArrayDimension'],
    ),
}

#: RIHS01 type hashes of the Jazzy definitions (metadata.yaml ``type_description_hash``; rosbags checks
#: them against the embedded schemas, and test_bags checks them against rosbags' Jazzy type store).
TYPE_HASHES: dict[str, str] = {
    POSE_TYPE: 'RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8',
    TWIST_TYPE: 'RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64',
    ACCEL_TYPE: 'RIHS01_ef1df9eabae0a708cc049a061ebcddc4e2a5f745730100ba680e086a9698b165',
    TRAJECTORY_TYPE: 'RIHS01_3a18fd095292a65cfde8833c72985a30af981f3ec44494655c6267262b443a4a',
    JOINT_STATE_TYPE: 'RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e',
    FLOAT64_ARRAY_TYPE: 'RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f',
}

#: QoS recorded in metadata.yaml for every topic (reliable, volatile, keep_last 1000 -- what the node uses
#: is up to the node; this is only what a recorder would have offered).
_QOS = [
    {
        'history': 'keep_last',
        'depth': 1000,
        'reliability': 'reliable',
        'durability': 'volatile',
        'deadline': {'sec': 9223372036, 'nsec': 854775807},
        'lifespan': {'sec': 9223372036, 'nsec': 854775807},
        'liveliness': 'automatic',
        'liveliness_lease_duration': {'sec': 9223372036, 'nsec': 854775807},
        'avoid_ros_namespace_conventions': False,
    }
]


class BagError(Exception):
    """A problem with a bag (missing, corrupt, wrong topics or types, unpaired stamps). One-line message."""


# --------------------------------------------------------------------------------------------- stamps


def ns_to_time(ns: int) -> dict[str, int]:
    """``builtin_interfaces/Time`` dict of an integer stamp [ns since the epoch] (``ns >= 0``)."""
    ns = int(ns)
    if ns < 0:
        raise ValueError(f'negative stamp {ns} ns')
    return {'sec': ns // _NS, 'nanosec': ns % _NS}


def time_to_ns(t: Any) -> int:
    """Integer nanoseconds of a decoded ``Time``/``Duration`` (attributes ``sec``, ``nanosec``)."""
    return int(t.sec) * _NS + int(t.nanosec)


def _fmt_stamp(ns: int) -> str:
    return f'{ns // _NS}.{ns % _NS:09d} s'


# ------------------------------------------------------------------------------------------------ I/O


@dataclass(frozen=True)
class BagMessage:
    """One message: topic, ROS type (``pkg/msg/Type``), log time [ns], the decoded object and the raw CDR
    bytes (``data``, as stored; empty when built by hand)."""

    topic: str
    msgtype: str
    log_time: int
    msg: Any
    data: bytes = b''


def resolve_mcap(path: str | os.PathLike) -> Path:
    """The ``.mcap`` file of a bag: ``path`` itself, or the one file listed in a rosbag2 directory's
    ``metadata.yaml``. Raises :class:`BagError` for a missing path or a malformed directory."""
    p = Path(path)
    if not p.exists():
        raise BagError(f'{p}: no such file or directory')
    if p.is_file():
        with open(p, 'rb') as f:
            magic = f.read(8)
        if magic != b'\x89MCAP0\r\n':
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


def _corrupt(path: Path, exc: BaseException) -> BagError:
    detail = str(exc).splitlines()[0] if str(exc) else ''
    return BagError(
        f'{path}: corrupt or truncated MCAP file ({type(exc).__name__}'
        f'{": " + detail if detail else ""})'
    )


def bag_topics(path: str | os.PathLike) -> dict[str, str]:
    """``{topic: ros_type}`` of every channel of a bag, from the MCAP summary (schemas must be ros2msg)."""
    from mcap.reader import make_reader

    f = resolve_mcap(path)
    try:
        with open(f, 'rb') as fh:
            summary = make_reader(fh).get_summary()
    except Exception as exc:  # noqa: BLE001 - mcap raises many types for damaged files
        raise _corrupt(f, exc) from None
    if summary is None:
        raise BagError(f'{f}: MCAP file has no summary section (truncated or still being written)')
    out = {}
    for ch in summary.channels.values():
        schema = summary.schemas.get(ch.schema_id)
        out[ch.topic] = schema.name if schema is not None else ''
    return out


def read_messages(
    path: str | os.PathLike, topics: Iterable[str] | None = None
) -> Iterator[BagMessage]:
    """Decoded messages of ``topics`` (all when None) in log-time order.

    CRCs are validated; a damaged file raises :class:`BagError` (possibly after some messages were
    yielded: collect before acting on them).
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    f = resolve_mcap(path)
    topics = None if topics is None else list(topics)
    try:
        with open(f, 'rb') as fh:
            reader = make_reader(fh, validate_crcs=True, decoder_factories=[DecoderFactory()])
            if reader.get_summary() is None:
                raise BagError(
                    f'{f}: MCAP file has no summary section (truncated or still being written)'
                )
            for schema, channel, message, decoded in reader.iter_decoded_messages(topics=topics):
                yield BagMessage(
                    channel.topic,
                    schema.name if schema else '',
                    message.log_time,
                    decoded,
                    message.data,
                )
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001
        raise _corrupt(f, exc) from None


class BagWriter:
    """Write a bag atomically: a rosbag2 directory, or a bare MCAP file when ``path`` ends in ``.mcap``.

    ``topics`` maps topic names to ROS types (keys of :data:`MSGDEFS`); every topic gets a channel and a
    metadata.yaml entry even if no message is written to it. Use as a context manager: on a clean exit the
    temporary output is renamed to ``path`` (replacing an existing bag there), on an exception it is
    deleted. Messages are dicts (or objects) with the message's fields; ``log_time`` in ns.
    """

    def __init__(
        self, path: str | os.PathLike, topics: Mapping[str, str], *, compress: bool = True
    ):
        import yaml
        from mcap.writer import CompressionType, Writer

        # mcap_ros2's own Writer cannot attach channel metadata; rosbag2 (and rosbags, which matches the
        # QoS of metadata.yaml against it) needs ``offered_qos_profiles`` there. So: the plain mcap writer,
        # with the CDR encoders mcap_ros2.writer.Writer itself uses.
        from mcap_ros2 import __version__ as mcap_ros2_version
        from mcap_ros2._dynamic import serialize_dynamic

        self.path = Path(path)
        self.bare = self.path.suffix == '.mcap'
        parent = self.path.parent if str(self.path.parent) else Path('.')
        if not parent.is_dir():
            raise BagError(f'{self.path}: output directory {parent} does not exist')
        unknown = [t for t in topics.values() if t not in MSGDEFS]
        if unknown:
            raise ValueError(f'no message definition for {unknown}')
        self.topics = dict(topics)
        self._tmp = Path(tempfile.mkdtemp(prefix=f'.{self.path.name}.', suffix='.tmp', dir=parent))
        try:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(self._tmp, 0o777 & ~umask)
            self._mcap_name = self.path.name if self.bare else f'{self.path.name}_0.mcap'
            self._fh = open(self._tmp / self._mcap_name, 'wb')
            self._writer = Writer(
                self._fh, compression=CompressionType.ZSTD if compress else CompressionType.NONE
            )
            self._writer.start(
                profile='ros2',
                library=f'stewart_dynamics.bags (mcap-ros2-support {mcap_ros2_version})',
            )
        except BaseException:
            shutil.rmtree(self._tmp, ignore_errors=True)
            raise
        qos_text = yaml.safe_dump(_QOS, sort_keys=False)
        self._channels: dict[str, int] = {}
        self._encoders: dict[str, Any] = {}
        schema_ids: dict[str, int] = {}
        for topic, msgtype in self.topics.items():
            if msgtype not in schema_ids:
                schema_ids[msgtype] = self._writer.register_schema(
                    msgtype, 'ros2msg', MSGDEFS[msgtype].encode()
                )
                self._encoders[msgtype] = serialize_dynamic(msgtype, MSGDEFS[msgtype])[msgtype]
            self._channels[topic] = self._writer.register_channel(
                topic=topic,
                message_encoding='cdr',
                schema_id=schema_ids[msgtype],
                metadata={
                    'offered_qos_profiles': qos_text,
                    'topic_type_hash': TYPE_HASHES[msgtype],
                },
            )
        self._counts = {t: 0 for t in self.topics}
        self._t_min: int | None = None
        self._t_max: int | None = None
        self._done = False

    def write(self, topic: str, log_time: int, msg: Any) -> None:
        """Encode and write one message of ``topic`` at ``log_time`` [ns]."""
        log_time = int(log_time)
        data = self._encoders[self.topics[topic]](msg)
        self._writer.add_message(
            channel_id=self._channels[topic],
            log_time=log_time,
            data=data,
            publish_time=log_time,
            sequence=self._counts[topic],
        )
        self._counts[topic] += 1
        self._t_min = log_time if self._t_min is None else min(self._t_min, log_time)
        self._t_max = log_time if self._t_max is None else max(self._t_max, log_time)

    def write_raw(self, topic: str, log_time: int, data: bytes) -> None:
        """Write one already CDR-serialised message (e.g. as received from DDS) of ``topic``."""
        log_time = int(log_time)
        self._writer.add_message(
            channel_id=self._channels[topic],
            log_time=log_time,
            data=bytes(data),
            publish_time=log_time,
            sequence=self._counts[topic],
        )
        self._counts[topic] += 1
        self._t_min = log_time if self._t_min is None else min(self._t_min, log_time)
        self._t_max = log_time if self._t_max is None else max(self._t_max, log_time)

    def _metadata(self) -> dict:
        n = sum(self._counts.values())
        start = self._t_min or 0
        duration = (self._t_max - self._t_min) if n else 0
        return {
            'rosbag2_bagfile_information': {
                'version': 9,
                'storage_identifier': 'mcap',
                'duration': {'nanoseconds': duration},
                'starting_time': {'nanoseconds_since_epoch': start},
                'message_count': n,
                'topics_with_message_count': [
                    {
                        'topic_metadata': {
                            'name': t,
                            'type': ty,
                            'serialization_format': 'cdr',
                            'offered_qos_profiles': copy.deepcopy(_QOS),
                            'type_description_hash': TYPE_HASHES[ty],
                        },
                        'message_count': self._counts[t],
                    }
                    for t, ty in self.topics.items()
                ],
                'compression_format': '',
                'compression_mode': '',
                'relative_file_paths': [self._mcap_name],
                'files': [
                    {
                        'path': self._mcap_name,
                        'starting_time': {'nanoseconds_since_epoch': start},
                        'duration': {'nanoseconds': duration},
                        'message_count': n,
                    }
                ],
                'custom_data': {'writer': 'stewart_dynamics.bags'},
                'ros_distro': 'jazzy',
            }
        }

    def close(self) -> Path:
        """Finish the MCAP file, write metadata.yaml (directory bags) and move the bag into place."""
        if self._done:
            return self.path
        try:
            return self._finish_and_move()
        except BaseException:
            self.abort()  # no temporary and no partial output left behind
            raise

    def _finish_and_move(self) -> Path:
        import yaml

        self._writer.finish()
        self._fh.close()
        if not self.bare:
            (self._tmp / 'metadata.yaml').write_text(
                yaml.safe_dump(self._metadata(), sort_keys=False)
            )
        src = self._tmp / self._mcap_name if self.bare else self._tmp
        old = None
        if self.path.is_dir() and not self.path.is_symlink():
            old = self.path.with_name(f'.{self.path.name}.old.{os.getpid()}')
            os.rename(self.path, old)
        try:
            os.replace(src, self.path)
        except BaseException:
            if old is not None:
                os.rename(old, self.path)
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        if self.bare:
            shutil.rmtree(self._tmp, ignore_errors=True)
        self._done = True
        return self.path

    def abort(self) -> None:
        """Discard everything written; ``path`` is left untouched."""
        if self._done:
            return
        try:
            self._fh.close()
        finally:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._done = True

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return dict(self._counts)


def write_bag(
    path: str | os.PathLike, topics: Mapping[str, str], messages: Iterable[tuple[str, int, Any]]
) -> Path:
    """Write ``(topic, log_time_ns, msg)`` triples to a new bag at ``path`` atomically; returns the path."""
    with BagWriter(path, topics) as w:
        for topic, t, msg in messages:
            w.write(topic, t, msg)
    return w.path


# ------------------------------------------------------------------------- pure message conversions


def _vec(v: np.ndarray) -> dict[str, float]:
    return {'x': float(v[0]), 'y': float(v[1]), 'z': float(v[2])}


def _quat(q: np.ndarray) -> dict[str, float]:
    return {'x': float(q[0]), 'y': float(q[1]), 'z': float(q[2]), 'w': float(q[3])}


def setpoint_messages(series: SetpointSeries) -> Iterator[tuple[str, int, dict]]:
    """``(topic, log_time, msg)`` for the three setpoint topics, one stamp per setpoint (log time = stamp)."""
    for k in range(len(series)):
        stamp = int(series.stamps[k])
        header = {'stamp': ns_to_time(stamp), 'frame_id': series.frame_id}
        yield (
            POSE_TOPIC,
            stamp,
            {
                'header': header,
                'pose': {
                    'position': _vec(series.position[k]),
                    'orientation': _quat(series.orientation[k]),
                },
            },
        )
        yield (
            TWIST_TOPIC,
            stamp,
            {
                'header': header,
                'twist': {
                    'linear': _vec(series.linear_velocity[k]),
                    'angular': _vec(series.angular_velocity[k]),
                },
            },
        )
        yield (
            ACCEL_TOPIC,
            stamp,
            {
                'header': header,
                'accel': {
                    'linear': _vec(series.linear_acceleration[k]),
                    'angular': _vec(series.angular_acceleration[k]),
                },
            },
        )


def multidof_messages(
    series: SetpointSeries, points_per_message: int = 100, joint_name: str = 'platform'
) -> Iterator[tuple[str, int, dict]]:
    """The setpoints as ``/platform/trajectory_setpoint`` MultiDOFJointTrajectory messages.

    Each message carries ``points_per_message`` consecutive setpoints; its header.stamp is the first one's
    stamp and each point's ``time_from_start`` the offset of its own stamp (so stamp = header.stamp +
    time_from_start, exactly, in ns).
    """
    n = len(series)
    for start in range(0, n, points_per_message):
        t0 = int(series.stamps[start])
        points = []
        for k in range(start, min(n, start + points_per_message)):
            points.append(
                {
                    'transforms': [
                        {
                            'translation': _vec(series.position[k]),
                            'rotation': _quat(series.orientation[k]),
                        }
                    ],
                    'velocities': [
                        {
                            'linear': _vec(series.linear_velocity[k]),
                            'angular': _vec(series.angular_velocity[k]),
                        }
                    ],
                    'accelerations': [
                        {
                            'linear': _vec(series.linear_acceleration[k]),
                            'angular': _vec(series.angular_acceleration[k]),
                        }
                    ],
                    'time_from_start': ns_to_time(int(series.stamps[k]) - t0),
                }
            )
        yield (
            TRAJECTORY_TOPIC,
            t0,
            {
                'header': {'stamp': ns_to_time(t0), 'frame_id': series.frame_id},
                'joint_names': [joint_name],
                'points': points,
            },
        )


@dataclass(frozen=True, eq=False)
class RawSetpoints:
    """Setpoints as read from a bag, before any check, sorted by stamp.

    Arrays as in :class:`SetpointSeries` (they may hold non-finite or non-unit values): ``stamps`` (N,)
    int64 [ns], ``position`` (N, 3) [m], ``orientation`` (N, 4) (x, y, z, w), velocities (N, 3) [m/s,
    rad/s], accelerations (N, 3) [m/s^2, rad/s^2], all in R_b. ``arrival`` (N,) int64: log time [ns] at
    which the setpoint was complete (the latest of its three parts, or its trajectory message).
    ``frame_ids``: per setpoint the header frame ids it came from ((pose, twist, accel), or the one trajectory
    header). ``malformed``: ``(stamp, arrival, detail)`` of trajectory points that are not one platform
    setpoint (rejected as ``malformed`` by the node too). ``source``: "three_topics" or "trajectory".
    """

    stamps: np.ndarray
    position: np.ndarray
    orientation: np.ndarray
    linear_velocity: np.ndarray
    angular_velocity: np.ndarray
    linear_acceleration: np.ndarray
    angular_acceleration: np.ndarray
    arrival: np.ndarray
    frame_ids: list
    source: str
    malformed: list = dataclasses.field(default_factory=list)

    def __len__(self) -> int:
        return int(self.stamps.shape[0])


def _xyz(v: Any) -> tuple[float, float, float]:
    return (float(v.x), float(v.y), float(v.z))


def _xyzw(q: Any) -> tuple[float, float, float, float]:
    return (float(q.x), float(q.y), float(q.z), float(q.w))


def _raw(rows: dict[int, tuple], source: str, malformed: list | None = None) -> RawSetpoints:
    """rows: stamp -> (position, orientation, v, w, a, alpha, arrival, frame_ids)."""
    stamps = sorted(rows)

    def col(i: int, w: int) -> np.ndarray:
        return np.array([rows[s][i] for s in stamps], dtype=float).reshape(-1, w)

    return RawSetpoints(
        stamps=np.array(stamps, dtype=np.int64),
        position=col(0, 3),
        orientation=col(1, 4),
        linear_velocity=col(2, 3),
        angular_velocity=col(3, 3),
        linear_acceleration=col(4, 3),
        angular_acceleration=col(5, 3),
        arrival=np.array([rows[s][6] for s in stamps], dtype=np.int64),
        frame_ids=[rows[s][7] for s in stamps],
        source=source,
        malformed=list(malformed or []),
    )


def pair_setpoints(
    poses: Sequence[BagMessage], twists: Sequence[BagMessage], accels: Sequence[BagMessage]
) -> RawSetpoints:
    """Pair PoseStamped / TwistStamped / AccelStamped bag messages by ``header.stamp``.

    Every stamp must occur exactly once on each topic; otherwise :class:`BagError` names the first
    duplicate or unpaired stamp (and how many there are).
    """
    tables = []
    for name, msgs in (('pose', poses), ('twist', twists), ('accel', accels)):
        table: dict[int, BagMessage] = {}
        for m in msgs:
            s = time_to_ns(m.msg.header.stamp)
            if s in table:
                raise BagError(f'duplicate {name} setpoint at stamp {_fmt_stamp(s)}')
            table[s] = m
        tables.append(table)
    all_stamps = set().union(*tables)
    unpaired = sorted(s for s in all_stamps if not all(s in t for t in tables))
    if unpaired:
        s = unpaired[0]
        have = [n for n, t in zip(('pose', 'twist', 'accel'), tables) if s in t]
        missing = [n for n, t in zip(('pose', 'twist', 'accel'), tables) if s not in t]
        raise BagError(
            f'{len(unpaired)} unpaired setpoint stamp(s); first at {_fmt_stamp(s)} has '
            f'{"+".join(have)} but no {"+".join(missing)}'
        )
    P, T, A = tables
    rows = {}
    for s in all_stamps:
        p, t, a = P[s].msg, T[s].msg, A[s].msg
        rows[s] = (
            _xyz(p.pose.position),
            _xyzw(p.pose.orientation),
            _xyz(t.twist.linear),
            _xyz(t.twist.angular),
            _xyz(a.accel.linear),
            _xyz(a.accel.angular),
            max(P[s].log_time, T[s].log_time, A[s].log_time),
            (p.header.frame_id, t.header.frame_id, a.header.frame_id),
        )
    return _raw(rows, 'three_topics')


def unpack_trajectories(msgs: Sequence[BagMessage]) -> RawSetpoints:
    """Flatten MultiDOFJointTrajectory bag messages into setpoints, as the node does: point k is the
    setpoint at ``header.stamp + time_from_start`` [ns] and must hold exactly one transform, one velocity and
    one acceleration (and the message at most one joint name); other points are listed in ``malformed``.
    Two points at one stamp raise :class:`BagError`."""
    rows: dict[int, tuple] = {}
    malformed = []
    for bm in msgs:
        m = bm.msg
        t0 = time_to_ns(m.header.stamp)
        for k, pt in enumerate(m.points):
            s = t0 + int(pt.time_from_start.sec) * _NS + int(pt.time_from_start.nanosec)
            if s in rows:
                raise BagError(f'duplicate trajectory setpoint at stamp {_fmt_stamp(s)}')
            shape = (len(pt.transforms), len(pt.velocities), len(pt.accelerations))
            if len(m.joint_names) > 1 or shape != (1, 1, 1):
                malformed.append(
                    (
                        s,
                        bm.log_time,
                        f'trajectory point {k} has (transforms, velocities, '
                        f'accelerations) = {shape} for {len(m.joint_names)} joint name(s)',
                    )
                )
                continue
            tr, v, a = pt.transforms[0], pt.velocities[0], pt.accelerations[0]
            rows[s] = (
                _xyz(tr.translation),
                _xyzw(tr.rotation),
                _xyz(v.linear),
                _xyz(v.angular),
                _xyz(a.linear),
                _xyz(a.angular),
                bm.log_time,
                (m.header.frame_id,),
            )
    return _raw(rows, 'trajectory', malformed)


def read_setpoints(path: str | os.PathLike) -> RawSetpoints:
    """Read the setpoints of a bag: the three setpoint topics (paired by stamp) or, if the bag has none of
    them, ``/platform/trajectory_setpoint``. Raises :class:`BagError` for a missing or damaged bag, a bag
    without setpoint topics, a topic of the wrong type, unpaired or duplicate stamps, or no setpoints."""
    topics = bag_topics(path)
    have3 = [t for t in SETPOINT_TOPICS if t in topics]
    if have3:
        if len(have3) < 3:
            missing = [t for t in SETPOINT_TOPICS if t not in topics]
            raise BagError(
                f'{path}: setpoint topic(s) {", ".join(missing)} missing (bag has '
                f'{", ".join(have3)})'
            )
        wanted = dict(SETPOINT_TOPICS)
    elif TRAJECTORY_TOPIC in topics:
        wanted = {TRAJECTORY_TOPIC: TRAJECTORY_TYPE}
    else:
        raise BagError(
            f'{path}: no setpoint topics (need {", ".join(SETPOINT_TOPICS)} or {TRAJECTORY_TOPIC}; '
            f'bag has {", ".join(sorted(topics)) or "no topics"})'
        )
    for t, ty in wanted.items():
        if topics[t] != ty:
            raise BagError(
                f'{path}: topic {t} has type {topics[t] or "<no schema>"}, expected {ty}'
            )
    by_topic: dict[str, list] = {t: [] for t in wanted}
    for m in read_messages(path, wanted):
        by_topic[m.topic].append(m)
    raw = (
        pair_setpoints(by_topic[POSE_TOPIC], by_topic[TWIST_TOPIC], by_topic[ACCEL_TOPIC])
        if TRAJECTORY_TOPIC not in wanted
        else unpack_trajectories(by_topic[TRAJECTORY_TOPIC])
    )
    if len(raw) == 0 and not raw.malformed:
        raise BagError(f'{path}: the setpoint topics hold no messages')
    return raw


def feedforward_messages(
    stamps: np.ndarray,
    lengths: np.ndarray,
    rates: np.ndarray,
    forces: np.ndarray,
    joint_names: Sequence[str],
    frame_id: str,
) -> Iterator[tuple[str, int, dict]]:
    """``/legs/feedforward`` JointState and ``/legs/effort_command`` Float64MultiArray per setpoint, as the
    node publishes them: header.stamp = setpoint stamp, frame_id = base frame, name = joint names,
    position = l_i [m], velocity = dl_i/dt [m/s], effort = Gamma_i [N]; the array holds the six forces
    (one layout dimension "legs", size 6). Log time = setpoint stamp."""
    names = list(joint_names)
    for k in range(len(stamps)):
        s = int(stamps[k])
        f = [float(x) for x in forces[k]]
        yield (
            FEEDFORWARD_TOPIC,
            s,
            {
                'header': {'stamp': ns_to_time(s), 'frame_id': frame_id},
                'name': names,
                'position': [float(x) for x in lengths[k]],
                'velocity': [float(x) for x in rates[k]],
                'effort': f,
            },
        )
        yield (
            EFFORT_TOPIC,
            s,
            {
                'layout': {'dim': [{'label': 'legs', 'size': 6, 'stride': 6}], 'data_offset': 0},
                'data': f,
            },
        )


@dataclass(frozen=True, eq=False)
class FeedforwardSeries:
    """``/legs/feedforward`` as arrays: ``stamps`` (N,) int64 [ns], ``lengths``/``rates``/``forces``
    (N, 6) [m, m/s, N], ``names`` and ``frame_ids`` per message, and the ``/legs/effort_command`` data
    (M, 6) in message order with their log times (M,) [ns]."""

    stamps: np.ndarray
    lengths: np.ndarray
    rates: np.ndarray
    forces: np.ndarray
    names: list
    frame_ids: list
    log_times: np.ndarray
    effort_commands: np.ndarray
    effort_log_times: np.ndarray

    def __len__(self) -> int:
        return int(self.stamps.shape[0])


def _six(values: Any, what: str, stamp: int) -> list[float]:
    v = [float(x) for x in values]
    if len(v) != 6:
        raise BagError(f'{what} at stamp {_fmt_stamp(stamp)} has {len(v)} values, expected 6')
    return v


def feedforward_arrays(
    joint_states: Sequence[BagMessage], efforts: Sequence[BagMessage]
) -> FeedforwardSeries:
    """Convert decoded output messages to a :class:`FeedforwardSeries` (JointStates in log-time order;
    a JointState without six positions, velocities and efforts raises :class:`BagError`)."""
    stamps, L, V, F, names, frames, logs = [], [], [], [], [], [], []
    for bm in joint_states:
        m = bm.msg
        s = time_to_ns(m.header.stamp)
        stamps.append(s)
        L.append(_six(m.position, 'JointState.position', s))
        V.append(_six(m.velocity, 'JointState.velocity', s))
        F.append(_six(m.effort, 'JointState.effort', s))
        names.append(tuple(m.name))
        frames.append(m.header.frame_id)
        logs.append(bm.log_time)
    E = [_six(bm.msg.data, 'effort_command', bm.log_time) for bm in efforts]
    return FeedforwardSeries(
        stamps=np.array(stamps, dtype=np.int64),
        lengths=np.array(L, dtype=float).reshape(-1, 6),
        rates=np.array(V, dtype=float).reshape(-1, 6),
        forces=np.array(F, dtype=float).reshape(-1, 6),
        names=names,
        frame_ids=frames,
        log_times=np.array(logs, dtype=np.int64),
        effort_commands=np.array(E, dtype=float).reshape(-1, 6),
        effort_log_times=np.array([bm.log_time for bm in efforts], dtype=np.int64),
    )


def read_feedforward(path: str | os.PathLike) -> FeedforwardSeries:
    """Read ``/legs/feedforward`` (required) and ``/legs/effort_command`` (optional) of an output bag."""
    topics = bag_topics(path)
    if FEEDFORWARD_TOPIC not in topics:
        raise BagError(
            f'{path}: no {FEEDFORWARD_TOPIC} topic (bag has {", ".join(sorted(topics)) or "no topics"})'
        )
    wanted = {FEEDFORWARD_TOPIC: JOINT_STATE_TYPE}
    if EFFORT_TOPIC in topics:
        wanted[EFFORT_TOPIC] = FLOAT64_ARRAY_TYPE
    for t, ty in wanted.items():
        if topics[t] != ty:
            raise BagError(
                f'{path}: topic {t} has type {topics[t] or "<no schema>"}, expected {ty}'
            )
    js, ef = [], []
    for m in read_messages(path, wanted):
        (js if m.topic == FEEDFORWARD_TOPIC else ef).append(m)
    return feedforward_arrays(js, ef)
