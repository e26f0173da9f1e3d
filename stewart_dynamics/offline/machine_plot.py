"""
A picture of the machine at one pose (matplotlib 3D, Agg backend): ``stewart-dynamics show``.

Drawn in R_b [m]: the base anchors A_i and the platform anchors B_i with their polygons, the legs
A_i B_i, the two U-joint axes at each A_i (the base y axis and the leg's z axis z_bi, eq. 2), the
S-joint neutral axes R c_i at B_i, and the frames R_b (at the origin) and R_p (at C) as x, y, z
triads in red, green, blue. matplotlib is imported by :func:`draw_machine` only.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from stewart_dynamics.model.kinematics import (
    bryan_quaternions,
    inverse_kinematics,
    leg_frames,
    quaternion_to_rotation,
)
from stewart_dynamics.model.parameters import PlatformParameters
from stewart_dynamics.offline.plot import save_figure

__all__ = ['draw_machine']


def draw_machine(
    params: PlatformParameters,
    position: Sequence[float],
    angles: Sequence[float],
    output: Path,
    title: str = '',
) -> Path:
    """
    Draw the machine at C = ``position`` (3,) [m, R_b], Bryan ``angles`` (3,) [rad] to a PNG.

    The caller checks ``output`` first. Returns ``output``. Raises ValueError where the
    kinematics do (a degenerate leg, the U-joint singularity).
    """
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    p = np.asarray(position, dtype=float)
    R = quaternion_to_rotation(bryan_quaternions(*np.asarray(angles, dtype=float)))
    r_b, lengths, n = inverse_kinematics(params.base_anchors, params.platform_anchors, p[None],
                                         R[None])
    R_bi = leg_frames(n)[0][0]
    A = params.base_anchors
    B = p + r_b[0]
    scale = float(np.mean(np.linalg.norm(A - A.mean(0), axis=1)))
    axis_len = 0.25 * scale

    fig = plt.figure(figsize=(9, 8), constrained_layout=True)
    ax = fig.add_subplot(projection='3d')
    for pts, colour, label in ((A, 'dimgrey', 'base anchors A_i'),
                               (B, 'tab:blue', 'platform anchors B_i')):
        loop = np.vstack([pts, pts[:1]])
        ax.plot(loop[:, 0], loop[:, 1], loop[:, 2], color=colour, lw=1.5)
        ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], color=colour, s=25, label=label)
    for i in range(6):
        ax.plot(*np.c_[A[i], B[i]], color='tab:orange', lw=3)
        mid = 0.5 * (A[i] + B[i])
        ax.text(*mid, f' {params.joint_names[i]}\n {lengths[0, i]:.3f} m', fontsize=7)
        for vec, colour in ((np.array([0.0, 1.0, 0.0]), 'tab:purple'),
                            (R_bi[i, :, 2], 'tab:pink')):
            ax.quiver(*A[i], *(axis_len * vec), color=colour, lw=1, arrow_length_ratio=0.2)
        c = R @ params.platform_joint_axes[i]
        ax.quiver(*B[i], *(axis_len * c), color='tab:cyan', lw=1, arrow_length_ratio=0.2)
    for origin, rot, name in ((np.zeros(3), np.eye(3), params.base_frame),
                              (p, R, params.platform_frame)):
        for k, colour in enumerate(('red', 'green', 'blue')):
            ax.quiver(*origin, *(1.5 * axis_len * rot[:, k]), color=colour, lw=2,
                      arrow_length_ratio=0.15)
        ax.text(*origin, f'  {name}', fontsize=8)
    ax.plot([], [], color='tab:purple', label='U axis 1 (base y)')
    ax.plot([], [], color='tab:pink', label='U axis 2 (leg z)')
    ax.plot([], [], color='tab:cyan', label='S neutral axis R c_i')
    everything = np.vstack([A, B, p[None]])
    centre = 0.5 * (everything.max(0) + everything.min(0))
    half = 0.55 * float((everything.max(0) - everything.min(0)).max())
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_zlabel('z [m]')
    ax.legend(loc='upper left', fontsize=8)
    ax.set_title(title or 'C = [%.3g, %.3g, %.3g] m' % tuple(p))
    return save_figure(fig, output, dpi=90)
