"""
The joint angles of a pose from their definition (docs/drive.md), independently of the core.

Leg i runs from A_i (base, R_b) to B_i = p_C + R b_i; n_i = (B_i - A_i) / |B_i - A_i|; the base (U)
joint angle is angle(n_i, a_i), the platform (S) joint angle angle(n_i, R c_i), all in R_b. Shared
by the pipeline's joint-limit tests (test/model/test_joint_limits.py) and the node's
(test/node/test_node_motors.py).
"""

import math

from node_helpers import quaternion_from_rotvec
import numpy as np
from stewart_dynamics.feedforward.config import ALL_PARAMETERS
from stewart_dynamics.model.parameters import default_parameter_values

#: A limit this far (relative) from the pose's angle decides the pose (the core's angles agree with
#: the formula here to ~1e-15 rad).
EPS = 1e-9


def node_values(**changes):
    """Return every parameter of the node at its default, with ``changes`` applied."""
    v = default_parameter_values()
    v.update({p.name: p.default for p in ALL_PARAMETERS if p.name not in v})
    v.update(changes)
    return v


def _rotation(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _angle(u, v):
    """Return the angle between the rows of u and v [rad], atan2 form (exact near 0 and pi)."""
    return np.arctan2(np.linalg.norm(np.cross(u, v), axis=1), np.einsum('ij,ij->i', u, v))


def independent_angles(values, position, quaternion):
    """Return (6,) base and (6,) platform joint angles [rad] of a pose from the definition."""
    a = np.reshape(values['geometry.base_anchors'], (6, 3))
    b = np.reshape(values['geometry.platform_anchors'], (6, 3))
    axes_a = np.reshape(values['geometry.base_joint_axes'], (6, 3)).astype(float)
    axes_c = np.reshape(values['geometry.platform_joint_axes'], (6, 3)).astype(float)
    axes_a /= np.linalg.norm(axes_a, axis=1)[:, None]
    axes_c /= np.linalg.norm(axes_c, axis=1)[:, None]
    rot = _rotation(np.asarray(quaternion) / np.linalg.norm(quaternion))
    leg = np.asarray(position) + b @ rot.T - a
    n = leg / np.linalg.norm(leg, axis=1)[:, None]
    return _angle(n, axes_a), _angle(n, axes_c @ rot.T)


def random_poses():
    """Return 24 fixed random poses within +-0.08 m of home and rotations of at most 0.2 rad."""
    rng = np.random.default_rng(10)
    return [
        (
            np.array([0.0, 0.0, 0.78]) + rng.uniform(-0.08, 0.08, 3),
            quaternion_from_rotvec(rng.uniform(-0.2, 0.2, 3) / math.sqrt(3)),
        )
        for _ in range(24)
    ]
