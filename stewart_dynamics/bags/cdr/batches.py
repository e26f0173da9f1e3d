"""
The batch containers of the CDR codec: N messages of one type as arrays, batch first.

:class:`Ragged` holds rows of varying length (a ``float64[]`` field of N messages, the points of N
trajectories); one ``*Batch`` per message type holds the decoded fields. Pure NumPy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

__all__ = [
    'POSE_TYPE',
    'TWIST_TYPE',
    'ACCEL_TYPE',
    'JOINT_STATE_TYPE',
    'FLOAT64_ARRAY_TYPE',
    'TRAJECTORY_TYPE',
    'Ragged',
    'PoseStampedBatch',
    'TwistStampedBatch',
    'AccelStampedBatch',
    'JointStateBatch',
    'Float64MultiArrayBatch',
    'MultiDOFJointTrajectoryBatch',
]

POSE_TYPE = 'geometry_msgs/msg/PoseStamped'
TWIST_TYPE = 'geometry_msgs/msg/TwistStamped'
ACCEL_TYPE = 'geometry_msgs/msg/AccelStamped'
JOINT_STATE_TYPE = 'sensor_msgs/msg/JointState'
FLOAT64_ARRAY_TYPE = 'std_msgs/msg/Float64MultiArray'
TRAJECTORY_TYPE = 'trajectory_msgs/msg/MultiDOFJointTrajectory'


# ------------------------------------------------------------------------------------ containers


@dataclass(frozen=True, eq=False)
class Ragged:
    """
    Rows of varying length, batch first: row ``i`` is ``values[offsets[i]:offsets[i + 1]]``.

    ``values`` has shape (M, *item) (item () for a float64[] field, (7,) for transforms, ...),
    ``offsets`` shape (N + 1,) int64 with ``offsets[0] == 0`` and ``offsets[-1] == M``.
    """

    values: np.ndarray
    offsets: np.ndarray

    def __len__(self) -> int:
        return int(self.offsets.shape[0]) - 1

    @property
    def lengths(self) -> np.ndarray:
        """Return the row lengths, shape (N,) int64."""
        return np.diff(self.offsets)

    def width(self) -> int | None:
        """Return the common row length, or None when rows differ (0 for an empty batch)."""
        lengths = self.lengths
        if lengths.size == 0:
            return 0
        return int(lengths[0]) if bool(np.all(lengths == lengths[0])) else None

    def row(self, i: int) -> np.ndarray:
        """Return row ``i`` (a view), shape (length, *item)."""
        return self.values[self.offsets[i]:self.offsets[i + 1]]

    def to_dense(self, width: int | None = None) -> np.ndarray:
        """
        Return the rows as one array of shape (N, width, *item) (a view of ``values``).

        Raises ValueError if the rows are not all of length ``width`` (of one common length when
        ``width`` is None).
        """
        w = self.width()
        if w is None or (width is not None and len(self) and w != width):
            raise ValueError(
                f'rows of lengths {sorted(set(self.lengths.tolist()))[:8]} are not all '
                f'{width if width is not None else "of one length"}'
            )
        if width is not None:
            w = width
        return self.values.reshape((len(self), w) + self.values.shape[1:])

    @classmethod
    def from_dense(cls, array: Any) -> 'Ragged':
        """Wrap an array of shape (N, W, *item) as N rows of length W (no copy when possible)."""
        a = np.asarray(array)
        if a.ndim < 2:
            raise ValueError(f'expected an array of shape (N, W, ...), got {a.shape}')
        n, w = a.shape[0], a.shape[1]
        return cls(a.reshape((n * w,) + a.shape[2:]), np.arange(n + 1, dtype=np.int64) * w)

    @classmethod
    def from_rows(cls, rows: Sequence[Any], item_shape: tuple = ()) -> 'Ragged':
        """Build from a sequence of N arrays of shape (length_i, *item_shape) (copies)."""
        arrs = [np.asarray(r, dtype=np.float64).reshape((-1,) + item_shape) for r in rows]
        offsets = np.zeros(len(arrs) + 1, dtype=np.int64)
        if arrs:
            offsets[1:] = np.cumsum([a.shape[0] for a in arrs])
            values = np.concatenate(arrs)
        else:
            values = np.empty((0,) + item_shape)
        return cls(values, offsets)


@dataclass(frozen=True, eq=False)
class _Stamped:
    """Base of the batches with a header: ``stamp``, ``frame_id``; the length is ``len(stamp)``."""

    stamp: np.ndarray
    frame_id: np.ndarray

    def __len__(self) -> int:
        return int(self.stamp.shape[0])


@dataclass(frozen=True, eq=False)
class PoseStampedBatch(_Stamped):
    """
    N ``geometry_msgs/PoseStamped``.

    ``stamp`` (N,) int64 [ns], ``frame_id`` (N,) object (str), ``position`` (N, 3) and
    ``orientation`` (N, 4) float64 (x, y, z, w) as stored: no frame, unit or norm is implied or
    checked. ``fallback``: how many of the N messages were decoded by the library.
    """

    position: np.ndarray
    orientation: np.ndarray
    fallback: int = 0


@dataclass(frozen=True, eq=False)
class _LinearAngularBatch(_Stamped):
    """The fields of the twist and accel batches: a ``linear`` and an ``angular`` (N, 3)."""

    linear: np.ndarray
    angular: np.ndarray
    fallback: int = 0


@dataclass(frozen=True, eq=False)
class TwistStampedBatch(_LinearAngularBatch):
    """
    N ``geometry_msgs/TwistStamped``.

    ``stamp`` (N,) int64 [ns], ``frame_id`` (N,) object, ``linear`` (N, 3), ``angular`` (N, 3)
    float64, not interpreted. ``fallback``: messages decoded by the library.
    """


@dataclass(frozen=True, eq=False)
class AccelStampedBatch(_LinearAngularBatch):
    """
    N ``geometry_msgs/AccelStamped``.

    ``stamp`` (N,) int64 [ns], ``frame_id`` (N,) object, ``linear`` (N, 3), ``angular`` (N, 3)
    float64, not interpreted. ``fallback``: messages decoded by the library.
    """


@dataclass(frozen=True, eq=False)
class JointStateBatch(_Stamped):
    """
    N ``sensor_msgs/JointState``.

    ``stamp`` (N,) int64 [ns], ``frame_id`` (N,) object (str), ``name`` (N,) object (tuple of
    str), ``position``/``velocity``/``effort``: :class:`Ragged` float64 (lengths may differ per
    message and per field, 0 included; ``.to_dense(6)`` gives (N, 6)). Not interpreted.
    ``fallback``: messages decoded by the library.
    """

    name: np.ndarray
    position: Ragged
    velocity: Ragged
    effort: Ragged
    fallback: int = 0


@dataclass(frozen=True, eq=False)
class Float64MultiArrayBatch:
    """
    N ``std_msgs/Float64MultiArray``.

    ``dim`` (N,) object: per message the tuple of ``(label, size, stride)`` of ``layout.dim``;
    ``data_offset`` (N,) int64; ``data`` :class:`Ragged` float64. Not interpreted.
    ``fallback``: messages decoded by the library.
    """

    dim: np.ndarray
    data_offset: np.ndarray
    data: Ragged
    fallback: int = 0

    def __len__(self) -> int:
        return int(self.data_offset.shape[0])


@dataclass(frozen=True, eq=False)
class MultiDOFJointTrajectoryBatch(_Stamped):
    """
    N ``trajectory_msgs/MultiDOFJointTrajectory`` with P points in all.

    ``stamp`` (N,) int64 [ns], ``frame_id`` (N,) object, ``joint_names`` (N,) object (tuple of
    str). ``time_from_start``: :class:`Ragged` over messages, values (P,) int64 [ns] (its offsets
    say which points belong to which message). Over the P points: ``transforms`` :class:`Ragged`
    values (T, 7) (translation x, y, z, rotation x, y, z, w), ``velocities`` and ``accelerations``
    :class:`Ragged` values (V, 6) / (A, 6) (linear x, y, z, angular x, y, z). Not interpreted.
    ``fallback``: messages decoded by the library.
    """

    joint_names: np.ndarray
    time_from_start: Ragged
    transforms: Ragged
    velocities: Ragged
    accelerations: Ragged
    fallback: int = 0
