"""
The one setpoint vocabulary: a setpoint record, a batch of them, and reading them from messages.

A platform setpoint is the desired state of the moving platform at one stamp, everything in the
base frame R_b, SI units, 19 numbers in this order (:data:`LAYOUT`):

==================== ===== =====================================================
field                width meaning
==================== ===== =====================================================
position             3     p_C, the platform origin C [m]
orientation          4     quaternion (x, y, z, w) of R_p in R_b
linear_velocity      3     v_C = dp_C/dt [m/s]
angular_velocity     3     omega_p [rad/s]
linear_acceleration  3     a_C = dv_C/dt [m/s^2]
angular_acceleration 3     alpha_p = domega_p/dt [rad/s^2]
==================== ===== =====================================================

:class:`Setpoint` is one of them (a stamp [ns], the 19 numbers as a tuple, the frame ids of the
messages it came from); :class:`SetpointBatch` is N of them as arrays, batch axis first. The
message readers (:func:`part_values`, :func:`trajectory_setpoints`) take any object shaped like the
ROS message (an rclpy message, or a message decoded from a bag by ``rosbags`` or ``mcap_ros2``):
attribute access only, no ROS import, so that the node and the bag tools read setpoints with the
same code.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, Iterator, List, NamedTuple, Sequence, Tuple, Union

import numpy as np

from stewart_dynamics.feedforward import stamps
from stewart_dynamics.feedforward.reasons import REJECT_MALFORMED, SetpointRejected

__all__ = [
    'LAYOUT',
    'WIDTH',
    'PARTS',
    'PART_SLICES',
    'Setpoint',
    'SetpointBatch',
    'part_values',
    'trajectory_setpoints',
]

#: (field, width) of the 19 numbers of a setpoint, in order.
LAYOUT: Tuple[Tuple[str, int], ...] = (
    ('position', 3),
    ('orientation', 4),
    ('linear_velocity', 3),
    ('angular_velocity', 3),
    ('linear_acceleration', 3),
    ('angular_acceleration', 3),
)
#: Numbers per setpoint.
WIDTH = 19
_SLICES: Dict[str, slice] = {}
_start = 0
for _name, _width in LAYOUT:
    _SLICES[_name] = slice(_start, _start + _width)
    _start += _width
#: The three messages of a three-topic setpoint, in order.
PARTS: Tuple[str, ...] = ('pose', 'twist', 'accel')
#: Which of the 19 numbers each part carries: pose 0:7, twist 7:13, accel 13:19.
PART_SLICES: Dict[str, slice] = {
    'pose': slice(0, 7),
    'twist': slice(7, 13),
    'accel': slice(13, 19),
}


class Setpoint(NamedTuple):
    """
    One platform setpoint: a stamp, the 19 numbers of :data:`LAYOUT`, the frame ids.

    ``stamp_ns`` [ns]; ``values`` in R_b, SI units.

    ``frame_ids`` are the header frame ids of the message(s) it came from ((pose, twist, accel), or
    the one trajectory header); the input checks compare them with ``base_frame``. A tuple, not
    arrays: the node builds one per setpoint at 1 kHz and the pipeline turns many into one array at
    once.
    """

    stamp_ns: int
    values: Tuple[float, ...]
    frame_ids: Tuple[str, ...] = ()

    @classmethod
    def from_vectors(
        cls,
        stamp_ns: int,
        position: Sequence[float],
        orientation: Sequence[float],
        linear_velocity: Sequence[float],
        angular_velocity: Sequence[float],
        linear_acceleration: Sequence[float],
        angular_acceleration: Sequence[float],
        frame_ids: Tuple[str, ...] = (),
    ) -> 'Setpoint':
        """Build a setpoint from its six vectors (shapes (3,), (4,), (3,) x 4; R_b, SI)."""
        vectors = (position, orientation, linear_velocity, angular_velocity, linear_acceleration,
                   angular_acceleration)
        values = np.concatenate(
            [np.asarray(v, dtype=float).reshape(w) for v, (_, w) in zip(vectors, LAYOUT)]
        )
        return cls(int(stamp_ns), tuple(values.tolist()), tuple(frame_ids))

    def vector(self, name: str) -> np.ndarray:
        """Return one of the six vectors of :data:`LAYOUT` (e.g. ``position``) as an array."""
        return np.asarray(self.values[_SLICES[name]], dtype=float)


@dataclass(frozen=True, eq=False)
class SetpointBatch:
    """
    N platform setpoints: ``stamps`` (N,) int64 [ns] and ``values`` (N, 19) in R_b, SI units.

    Columns as in :data:`LAYOUT`; the six vectors are views (``batch.position`` (N, 3), ...).
    ``frame_id`` is the base frame id the setpoints are expressed in (the header frame id written
    to bags). Stamps need not be increasing (a bag may hold anything); generated trajectories are.
    """

    stamps: np.ndarray
    values: np.ndarray
    frame_id: str = ''

    def __post_init__(self) -> None:
        stamps_ = np.asarray(self.stamps)
        values = np.asarray(self.values, dtype=float)
        if stamps_.ndim != 1 or not (
            np.issubdtype(stamps_.dtype, np.integer) or stamps_.size == 0
        ):
            raise ValueError('stamps must be a 1-D integer array of nanoseconds')
        if values.shape != (stamps_.shape[0], WIDTH):
            raise ValueError(
                f'values must have shape ({stamps_.shape[0]}, {WIDTH}), got {values.shape}'
            )
        object.__setattr__(self, 'stamps', stamps_.astype(np.int64, copy=False))
        object.__setattr__(self, 'values', values)

    @classmethod
    def from_vectors(
        cls,
        stamps: Sequence[int],
        position: np.ndarray,
        orientation: np.ndarray,
        linear_velocity: np.ndarray,
        angular_velocity: np.ndarray,
        linear_acceleration: np.ndarray,
        angular_acceleration: np.ndarray,
        frame_id: str = '',
    ) -> 'SetpointBatch':
        """Build a batch from its six (N, width) arrays (R_b, SI; widths as in :data:`LAYOUT`)."""
        stamps_ = np.asarray(stamps, dtype=np.int64).reshape(-1)
        n = stamps_.shape[0]
        columns = []
        for v, (name, w) in zip(
            (
                position, orientation, linear_velocity, angular_velocity, linear_acceleration,
                angular_acceleration,
            ),
            LAYOUT,
        ):
            a = np.asarray(v, dtype=float)
            if a.shape != (n, w):
                raise ValueError(f'{name} must have shape ({n}, {w}), got {a.shape}')
            columns.append(a)
        return cls(stamps_, np.hstack(columns) if n else np.zeros((0, WIDTH)), frame_id)

    @classmethod
    def from_setpoints(cls, setpoints: Sequence[Setpoint], frame_id: str = '') -> 'SetpointBatch':
        """Stack setpoint records into a batch (one array conversion)."""
        if not setpoints:
            return cls(np.zeros(0, dtype=np.int64), np.zeros((0, WIDTH)), frame_id)
        return cls(
            np.fromiter((s.stamp_ns for s in setpoints), dtype=np.int64, count=len(setpoints)),
            np.array([s.values for s in setpoints], dtype=float),
            frame_id,
        )

    def __len__(self) -> int:
        return int(self.stamps.shape[0])

    def column(self, name: str) -> np.ndarray:
        """Return the (N, width) view of one of the six vectors of :data:`LAYOUT`."""
        return self.values[:, _SLICES[name]]

    position = property(lambda self: self.column('position'), doc='(N, 3) p_C in R_b [m].')
    orientation = property(
        lambda self: self.column('orientation'), doc='(N, 4) quaternion (x, y, z, w) of R_p.'
    )
    linear_velocity = property(
        lambda self: self.column('linear_velocity'), doc='(N, 3) v_C in R_b [m/s].'
    )
    angular_velocity = property(
        lambda self: self.column('angular_velocity'), doc='(N, 3) omega_p in R_b [rad/s].'
    )
    linear_acceleration = property(
        lambda self: self.column('linear_acceleration'), doc='(N, 3) a_C in R_b [m/s^2].'
    )
    angular_acceleration = property(
        lambda self: self.column('angular_acceleration'), doc='(N, 3) alpha_p in R_b [rad/s^2].'
    )

    def model_inputs(self) -> Tuple[np.ndarray, ...]:
        """Return the six vectors in ``PlatformModel.inverse_dynamics`` argument order."""
        return tuple(self.column(name) for name, _ in LAYOUT)

    @property
    def times(self) -> np.ndarray:
        """Return seconds since the first stamp, (N,) (exact integer difference, then scaled)."""
        if not len(self):
            return np.zeros(0)
        return (self.stamps - self.stamps[0]).astype(float) / stamps.NS_PER_S

    def select(self, index: Any) -> 'SetpointBatch':
        """Return the setpoints at ``index`` (a boolean mask or integer indices)."""
        return SetpointBatch(self.stamps[index], self.values[index], self.frame_id)

    def __iter__(self) -> Iterator[Setpoint]:
        """Iterate as :class:`Setpoint` records (frame ids: ``(frame_id,)``)."""
        frame_ids = (self.frame_id,)
        for stamp_ns, row in zip(self.stamps.tolist(), self.values.tolist()):
            yield Setpoint(stamp_ns, tuple(row), frame_ids)


# --- reading setpoints from messages (duck-typed: rclpy or decoded bag messages)
# ---------------------


def _pose_values(msg: Any) -> Tuple[float, ...]:
    p = msg.pose.position
    q = msg.pose.orientation
    return (p.x, p.y, p.z, q.x, q.y, q.z, q.w)


def _twist_values(msg: Any) -> Tuple[float, ...]:
    v = msg.twist.linear
    w = msg.twist.angular
    return (v.x, v.y, v.z, w.x, w.y, w.z)


def _accel_values(msg: Any) -> Tuple[float, ...]:
    a = msg.accel.linear
    al = msg.accel.angular
    return (a.x, a.y, a.z, al.x, al.y, al.z)


_PART_READERS = {'pose': _pose_values, 'twist': _twist_values, 'accel': _accel_values}


def part_values(part: str, msg: Any) -> Tuple[float, ...]:
    """
    Return the numbers one part message carries, in :data:`LAYOUT` order.

    ``pose`` (PoseStamped): p_C, q (7); ``twist`` (TwistStamped): v_C, omega_p (6); ``accel``
    (AccelStamped): a_C, alpha_p (6); all in R_b. The caller reads the stamp and frame id of the
    header.
    """
    return _PART_READERS[part](msg)


def trajectory_setpoints(
    msg: Any, start_ns: int
) -> List[Tuple[int, Union[Setpoint, SetpointRejected]]]:
    """
    Return the points of a MultiDOFJointTrajectory of the single platform DOF as setpoints.

    Point k is the setpoint at stamp ``start_ns + time_from_start`` [ns]; ``start_ns`` is the
    header stamp (the caller substitutes "now" for a zero stamp, the trajectory_msgs convention).
    Each point must carry exactly one transform (translation = C [m], rotation = q), one velocity
    twist and one acceleration twist (the platform DOF), in the frame ``msg.header.frame_id``;
    ``joint_names`` may be empty or hold the one platform DOF name. A point that does not have this
    shape, or whose stamp does not fit a builtin_interfaces/Time, gives a ``malformed`` rejection
    instead of a setpoint (no velocity or acceleration is assumed to be zero). Returns
    ``[(stamp_ns, setpoint or rejection), ...]`` in message order.
    """
    out: List[Tuple[int, Union[Setpoint, SetpointRejected]]] = []
    n_joints = len(msg.joint_names)
    frame_ids = (msg.header.frame_id,)
    for k, point in enumerate(msg.points):
        stamp_ns = int(start_ns) + stamps.to_ns(point.time_from_start)
        if not stamps.representable(stamp_ns):
            out.append(
                (
                    stamp_ns,
                    SetpointRejected(
                        REJECT_MALFORMED,
                        f'trajectory point {k}: stamp header.stamp + time_from_start = '
                        f'{stamp_ns} ns '
                        'is outside the range of builtin_interfaces/Time',
                    ),
                )
            )
            continue
        shape = (len(point.transforms), len(point.velocities), len(point.accelerations))
        if n_joints > 1 or shape != (1, 1, 1):
            out.append(
                (
                    stamp_ns,
                    SetpointRejected(
                        REJECT_MALFORMED,
                        f'trajectory point {k} has (transforms, velocities, accelerations) = '
                        f'{shape} '
                        f'for {n_joints} joint name(s); exactly one of each (the platform DOF) is '
                        'required',
                    ),
                )
            )
            continue
        t, v, a = point.transforms[0], point.velocities[0], point.accelerations[0]
        p, q = t.translation, t.rotation
        vl, va, al, aa = v.linear, v.angular, a.linear, a.angular
        values = (
            p.x, p.y, p.z, q.x, q.y, q.z, q.w,
            vl.x, vl.y, vl.z, va.x, va.y, va.z,
            al.x, al.y, al.z, aa.x, aa.y, aa.z,
        )  # fmt: skip
        out.append((stamp_ns, Setpoint(stamp_ns, values, frame_ids)))
    return out
