"""
The legs as markers (``legs/markers``), as plain data, and one filler for any message classes.

:class:`LegMarkerBuilder` turns what a ``compute()`` let through (and what its output checks
refused) into :class:`LegMarkers` records, at most ``markers.rate`` per second of setpoint time:
per leg the segment A_i B_i in R_b [m], its colour by the force ``|Gamma_i|`` against
``markers.force_scale`` (green 0 N, yellow half, red at or above the scale), its two joints'
colour by the margin to the nearest limit (green: at least half the admissible range left, red:
at the limit) and its force as text. A setpoint the output checks refused is drawn grey with the
reason as text; a change between answered and refused is drawn at once. :func:`fill_marker_array`
writes a record into a ``visualization_msgs/MarkerArray`` made by a factory of message objects:
the node passes rclpy's classes, a replay rosbags' (no ROS import here).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, List, Optional, Sequence, Tuple

import numpy as np

from stewart_dynamics.feedforward.checks import OutputLimits
from stewart_dynamics.model.kinematics import (
    base_joint_angles,
    inverse_kinematics,
    normalize_quaternions,
    platform_joint_angles,
    quaternion_to_rotation,
)
from stewart_dynamics.model.parameters import PlatformParameters

__all__ = ['LegMarkers', 'LegMarkerBuilder', 'force_colour', 'fill_marker_array']

#: rgba of a refused setpoint's legs.
REFUSED_RGBA = (0.55, 0.55, 0.55, 0.8)
#: Marker types of visualization_msgs/Marker used here.
_LINE_LIST, _SPHERE_LIST, _TEXT = 5, 7, 9


def force_colour(fraction: np.ndarray) -> np.ndarray:
    """
    Return rgba (..., 4) for ``fraction`` (...) in [0, 1] (clipped): green, yellow at 0.5, red.

    ``r = min(1, 2 f)``, ``g = min(1, 2 (1 - f))``, ``b = 0``, ``a = 1``.
    """
    f = np.clip(np.asarray(fraction, dtype=float), 0.0, 1.0)
    return np.stack(
        [np.minimum(1.0, 2 * f), np.minimum(1.0, 2 * (1 - f)), 0 * f, 1.0 + 0 * f], axis=-1
    )


@dataclass(frozen=True)
class LegMarkers:
    """
    One drawing of the six legs at one setpoint (all in R_b, SI).

    ``stamp_ns`` [ns]; ``A``, ``B`` (6, 3) the joint centres A_i, B_i [m]; ``leg_rgba`` (6, 4);
    ``joint_rgba`` (6, 2, 4) the U joint at A_i and the S joint at B_i; ``labels`` (6,) the text
    of each leg (name and force [N]); ``refused`` the refusal reason, or ``''`` for an answered
    setpoint.
    """

    stamp_ns: int
    A: np.ndarray
    B: np.ndarray
    leg_rgba: np.ndarray
    joint_rgba: np.ndarray
    labels: Tuple[str, ...]
    refused: str = ''


class LegMarkerBuilder:
    """
    Build :class:`LegMarkers` from pipeline outputs, at most ``rate`` [Hz] of setpoint stamps.

    ``params`` the geometry and joint names, ``limits`` the output checks' limits (for the
    margins), ``force_scale`` [N] the force drawn red.
    """

    def __init__(
        self,
        params: PlatformParameters,
        limits: OutputLimits,
        force_scale: float,
        rate: float,
    ):
        self.params = params
        self.limits = limits
        self.force_scale = float(force_scale)
        self.period_ns = int(round(1e9 / float(rate)))
        self._last: Optional[int] = None
        self._last_refused = False

    def _due(self, stamp_ns: int, refused: bool) -> bool:
        """Return whether to draw: 1 / rate after the last drawing, or at a change of state."""
        if (
            self._last is not None
            and refused == self._last_refused
            and 0 <= stamp_ns - self._last < self.period_ns
        ):
            return False
        self._last, self._last_refused = stamp_ns, refused
        return True

    def build(self, outputs: Any) -> List[LegMarkers]:
        """
        Return the drawings due among ``outputs`` (a pipeline ``Outputs``), in stamp order.

        A setpoint is drawn ``1 / rate`` after the last drawing, or at once when it changes from
        answered to refused or back (a refusal is never hidden by the rate limit).

        Answered setpoints use the model's lengths, forces and joint angles; refused ones (output
        checks) are drawn from their pose, grey, with their reason.
        """
        rows = [(int(s), k, False) for k, s in enumerate(outputs.stamps.tolist())]
        rows += [(int(s), k, True) for k, s in enumerate(outputs.refused_stamps.tolist())]
        rows.sort()
        out = []
        for stamp, k, refused in rows:
            if not self._due(stamp, refused):
                continue
            if refused:
                out.append(self._refused(stamp, outputs.refused_values[k],
                                         outputs.refused_reasons[k]))
            else:
                out.append(self._answered(stamp, outputs, k))
        return out

    def _geometry(self, values: np.ndarray):
        p = values[None, 0:3]
        R = quaternion_to_rotation(normalize_quaternions(values[None, 3:7]))
        r_b, lengths, n = inverse_kinematics(
            self.params.base_anchors, self.params.platform_anchors, p, R
        )
        return p[0] + r_b[0], lengths[0], n, R

    def _answered(self, stamp: int, outputs: Any, k: int) -> LegMarkers:
        r = outputs.result
        B, _, _, _ = self._geometry(outputs.values[k])
        lim = self.limits
        half_stroke = 0.5 * (lim.leg_length_max - lim.leg_length_min)
        l_i = r.lengths[k]
        margin = np.minimum.reduce([
            (l_i - lim.leg_length_min) / half_stroke,
            (lim.leg_length_max - l_i) / half_stroke,
        ])
        u = 2.0 * (lim.base_max_angle - r.base_joint_angles[k]) / lim.base_max_angle
        s = 2.0 * (lim.platform_max_angle - r.platform_joint_angles[k]) / lim.platform_max_angle
        joints = np.stack([force_colour(1.0 - np.minimum(margin, u)),
                           force_colour(1.0 - np.minimum(margin, s))], axis=1)
        forces = r.forces[k]
        labels = tuple(f'{name} {f:+.1f} N' for name, f in zip(self.params.joint_names, forces))
        return LegMarkers(stamp, self.params.base_anchors, B,
                          force_colour(np.abs(forces) / self.force_scale), joints, labels)

    def _refused(self, stamp: int, values: np.ndarray, reason: str) -> LegMarkers:
        B, _, n, R = self._geometry(values)
        grey = np.tile(REFUSED_RGBA, (6, 1))
        # the joints beyond their limits red, the others grey
        lim = self.limits
        phi_b = base_joint_angles(n, self.params.base_joint_axes)[0]
        phi_p = platform_joint_angles(n, R, self.params.platform_joint_axes)[0]
        joints = np.tile(REFUSED_RGBA, (6, 2, 1))
        joints[phi_b > lim.base_max_angle, 0] = (1.0, 0.0, 0.0, 1.0)
        joints[phi_p > lim.platform_max_angle, 1] = (1.0, 0.0, 0.0, 1.0)
        labels = tuple(f'{name} refused' for name in self.params.joint_names)
        return LegMarkers(stamp, self.params.base_anchors, B, grey, joints, labels, reason)


def fill_marker_array(
    new: Callable[[str], Any],
    frame_id: str,
    drawing: LegMarkers,
    stamp: Any,
    width: float = 0.02,
) -> Any:
    """
    Return a ``visualization_msgs/MarkerArray`` of ``drawing``, objects made by ``new(type)``.

    ``new('visualization_msgs/msg/Marker')`` etc. returns a default-valued message object (rclpy
    classes or rosbags'); ``stamp`` the header stamp object; ``width`` [m] the legs' line width.
    Markers, namespace ``legs``: id 0 a LINE_LIST of the six legs (a colour per leg), id 1 a
    SPHERE_LIST of the twelve joints, ids 2..7 the legs' texts at their midpoints, id 8 the
    refusal text above the platform (action DELETE for an answered setpoint).
    """

    def point(v: Sequence[float]) -> Any:
        pt = new('geometry_msgs/msg/Point')
        pt.x, pt.y, pt.z = (float(x) for x in v)
        return pt

    def colour(c: Sequence[float]) -> Any:
        out = new('std_msgs/msg/ColorRGBA')
        out.r, out.g, out.b, out.a = (float(x) for x in c)
        return out

    def marker(mid: int, kind: int) -> Any:
        m = new('visualization_msgs/msg/Marker')
        m.header.frame_id = frame_id
        m.header.stamp = stamp
        m.ns = 'legs'
        m.id = mid
        m.type = kind
        m.action = 0
        m.pose.orientation.w = 1.0
        m.frame_locked = False
        return m

    A, B = drawing.A, drawing.B
    legs = marker(0, _LINE_LIST)
    legs.scale.x = float(width)
    legs.points = [point(v) for i in range(6) for v in (A[i], B[i])]
    legs.colors = [colour(drawing.leg_rgba[i]) for i in range(6) for _ in range(2)]
    legs.color = colour(drawing.leg_rgba[0])
    joints = marker(1, _SPHERE_LIST)
    joints.scale.x = joints.scale.y = joints.scale.z = float(2.5 * width)
    joints.points = [point(v) for i in range(6) for v in (A[i], B[i])]
    joints.colors = [colour(drawing.joint_rgba[i, j]) for i in range(6) for j in range(2)]
    joints.color = colour((1.0, 1.0, 1.0, 1.0))
    markers = [legs, joints]
    for i in range(6):
        text = marker(2 + i, _TEXT)
        text.pose.position = point(0.5 * (A[i] + B[i]))
        text.scale.z = float(2.0 * width)
        text.color = colour((1.0, 1.0, 1.0, 1.0))
        text.text = drawing.labels[i]
        markers.append(text)
    note = marker(8, _TEXT)
    note.pose.position = point(B.mean(axis=0) + [0.0, 0.0, 5 * width])
    note.scale.z = float(3.0 * width)
    note.color = colour((1.0, 0.2, 0.2, 1.0))
    note.text = f'setpoint refused: {drawing.refused}' if drawing.refused else ''
    note.action = 0 if drawing.refused else 2  # ADD / DELETE
    markers.append(note)
    out = new('visualization_msgs/msg/MarkerArray')
    out.markers = markers
    return out
