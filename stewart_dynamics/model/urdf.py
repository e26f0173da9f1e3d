"""
The machine as a URDF, generated from the one parameter table, and the state of its joints.

A URDF describes a tree, a Gough-Stewart platform is a closed chain; as PI's hexapod driver does,
the tree is:

* ``base_frame`` (R_b), the fixed root;
* the platform link ``platform_frame`` (R_p, origin C), reached from the base by six virtual
  joints ``<P>_x``, ``<P>_y``, ``<P>_z`` (prismatic along the base x, y, z axes: the position of
  C in R_b [m]) and ``<P>_alpha``, ``<P>_beta``, ``<P>_gamma`` (revolute about the moving x,
  y', z'' axes: the paper's Bryan angles of eq. 1, ``R = Rx(alpha) Ry(beta) Rz(gamma)``
  [rad]), with ``<P>`` the platform frame id;
* per leg, with ``J`` its name from ``joint_names``: the U joint at A_i as the revolute joints
  ``J_u_beta`` (about the base y axis, angle beta_i) and ``J_u_gamma`` (about the leg's z axis,
  angle gamma_i; eq. 2, ``R_bi = Ry(beta_i) Rz(gamma_i)``) through a massless link ``J_cross``
  to the link ``J_cylinder`` (frame R_bi at A_i), the prismatic joint ``J`` along the leg's x
  axis whose position is the leg length l_i to the link ``J_piston`` (frame R_bi at B_i), and a
  fixed joint to the massless link ``J_tip`` at the S joint's centre B_i. The S joint closes
  the loop and is no URDF joint; its cone limit stays the model's check.

Every joint angle of the tree is zero when its link frames coincide with R_b's axes: at leg
direction ``n_i`` the U joint reads ``beta_i = atan2(-n_z, n_x)``, ``gamma_i = asin(n_y)``. The
joint-state vector :func:`robot_joint_positions` gives every movable joint at a pose, so that a
robot_state_publisher fed this URDF draws the machine at that pose.

Inertials are the model's: cylinder mass at ``c1`` from A_i, piston mass at ``c2`` before B_i,
principal inertias in R_bi; the piston's at ``l = inertia_length_ref`` (a URDF inertia is
constant: the growth ``inertia_length_coeff (l - l0)^2`` of its transverse moments cannot be
expressed); the platform's in R_p at g_p.
"""

from __future__ import annotations

import math
from typing import Sequence
from xml.sax.saxutils import quoteattr

import numpy as np

from stewart_dynamics.model.drive import transmission_ratio
from stewart_dynamics.model.kinematics import (
    bryan_quaternions,
    inverse_kinematics,
    leg_frames,
    normalize_quaternions,
    quaternion_to_rotation,
    rotation_to_bryan,
)
from stewart_dynamics.model.parameters import PlatformParameters

__all__ = [
    'PLATFORM_AXES',
    'platform_joint_names',
    'robot_joint_names',
    'robot_joint_positions',
    'u_joint_limits',
    'robot_description',
    'DEFAULT_MAX_FORCE',
    'DEFAULT_MAX_RATE',
]

#: Effort [N] and velocity [m/s] limits of the leg joints when not given: URDF requires them and
#: no parameter of the model gives them; replace them with the actuator's data.
DEFAULT_MAX_FORCE = 1000.0
DEFAULT_MAX_RATE = 0.5
#: Suffixes of the six virtual joints from the base to the platform, in chain order.
PLATFORM_AXES = ('x', 'y', 'z', 'alpha', 'beta', 'gamma')


def platform_joint_names(params: PlatformParameters) -> list[str]:
    """Names of the six virtual platform joints ``<platform_frame>_x .. _gamma``, chain order."""
    return [f'{params.platform_frame}_{a}' for a in PLATFORM_AXES]


def robot_joint_names(params: PlatformParameters) -> list[str]:
    """
    Names of every movable joint of the URDF (24): the platform's six, then per leg 1..6.

    Per leg ``J_u_beta``, ``J_u_gamma``, ``J`` (``J`` from ``joint_names``); the order of
    :func:`robot_joint_positions`' columns.
    """
    names = platform_joint_names(params)
    for j in params.joint_names:
        names += [f'{j}_u_beta', f'{j}_u_gamma', j]
    return names


def robot_joint_positions(
    params: PlatformParameters, position: np.ndarray, orientation: np.ndarray
) -> np.ndarray:
    """
    Eqs. (1)-(5), (2): positions (N, 24) of every URDF joint at N platform poses.

    ``position`` (N, 3) C in R_b [m], ``orientation`` (N, 4) quaternions (x, y, z, w) of R_p in
    R_b (normalised here). Columns as :func:`robot_joint_names`: x, y, z [m], the Bryan angles
    alpha, beta, gamma [rad], then per leg beta_i, gamma_i [rad] and l_i [m]. Raises ValueError
    where the model does (a degenerate leg, the U-joint singularity).
    """
    p = np.asarray(position, dtype=float).reshape(-1, 3)
    q = normalize_quaternions(np.asarray(orientation, dtype=float).reshape(-1, 4))
    R = quaternion_to_rotation(q)
    _, lengths, n = inverse_kinematics(params.base_anchors, params.platform_anchors, p, R)
    R_bi, _, _ = leg_frames(n)
    beta = np.arctan2(R_bi[..., 0, 2], R_bi[..., 2, 2])  # z_bi = [sin b, 0, cos b]
    gamma = np.arctan2(n[..., 1], np.hypot(n[..., 0], n[..., 2]))
    legs = np.stack([beta, gamma, lengths], axis=-1).reshape(p.shape[0], 18)
    return np.concatenate([p, rotation_to_bryan(R), legs], axis=1)


def u_joint_limits(axis: np.ndarray, max_angle: float) -> tuple[tuple[float, float], ...]:
    """
    Return the box ``((beta_lo, beta_hi), (gamma_lo, gamma_hi))`` [rad] of a U joint's cone.

    ``axis`` (3,) the unit neutral axis a_i in R_b, ``max_angle`` the cone half-angle
    (``joint_limits.base_max_angle``). The cone ``angle(n, a_i) <= max_angle`` is contained in
    ``|gamma - gamma_a| <= max_angle`` and ``|beta - beta_a| <= asin(sin(max_angle) /
    cos(gamma_a))`` (the widest longitude of a spherical cap about the y axis), with ``beta_a``,
    ``gamma_a`` the U angles of a_i; beta is unbounded ([-pi, pi]) when the cone reaches the y
    axis. A URDF limit is a box: the cone itself stays the model's check (``joint_limit``).
    """
    a = np.asarray(axis, dtype=float)
    g_a = math.atan2(a[1], math.hypot(a[0], a[2]))
    b_a = math.atan2(-a[2], a[0])
    gamma = (max(g_a - max_angle, -math.pi / 2), min(g_a + max_angle, math.pi / 2))
    if math.cos(g_a) > math.sin(max_angle):
        half = math.asin(math.sin(max_angle) / math.cos(g_a))
        beta = (b_a - half, b_a + half)
    else:
        beta = (-math.pi, math.pi)
    return beta, gamma


def _f(x: float) -> str:
    return repr(float(x))


def _v(xs: Sequence[float]) -> str:
    return ' '.join(_f(x) for x in xs)


def _inertial(mass: float, com: Sequence[float], moments: Sequence[float]) -> str:
    ixx, iyy, izz = moments
    return (
        f'    <inertial>\n      <origin xyz="{_v(com)}" rpy="0 0 0"/>\n'
        f'      <mass value="{_f(mass)}"/>\n'
        f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0" '
        f'izz="{_f(izz)}"/>\n    </inertial>\n'
    )


def _cylinder_visual(x0: float, x1: float, radius: float, colour: str) -> str:
    """Return a cylinder along the link's x axis, x0 to x1 [m] (URDF cylinders lie along z)."""
    return (
        f'    <visual>\n      <origin xyz="{_f((x0 + x1) / 2)} 0 0" '
        f'rpy="0 {_f(math.pi / 2)} 0"/>\n'
        f'      <geometry><cylinder radius="{_f(radius)}" length="{_f(abs(x1 - x0))}"/>'
        f'</geometry>\n      <material name="{colour}"/>\n    </visual>\n'
    )


def _joint(name, kind, parent, child, xyz=(0, 0, 0), axis=None, limit=None) -> str:
    out = f'  <joint name={quoteattr(name)} type="{kind}">\n'
    out += f'    <parent link={quoteattr(parent)}/>\n    <child link={quoteattr(child)}/>\n'
    out += f'    <origin xyz="{_v(xyz)}" rpy="0 0 0"/>\n'
    if axis is not None:
        out += f'    <axis xyz="{_v(axis)}"/>\n'
    if limit is not None:
        lo, hi, effort, velocity = limit
        out += (
            f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(effort)}" '
            f'velocity="{_f(velocity)}"/>\n'
        )
    return out + '  </joint>\n'


def robot_description(
    params: PlatformParameters,
    leg_length_limits: Sequence[float],
    base_max_angle: float,
    max_force: float = DEFAULT_MAX_FORCE,
    max_rate: float = DEFAULT_MAX_RATE,
    robot_name: str = 'stewart_platform',
) -> str:
    """
    Return the URDF (XML text) of the machine described by ``params``; see the module docstring.

    ``leg_length_limits`` (l_min, l_max) [m] become the limits of the prismatic joints,
    ``base_max_angle`` [rad] the box of :func:`u_joint_limits` on the U joints; ``max_force`` [N]
    and ``max_rate`` [m/s] the prismatic joints' effort and velocity limits (URDF requires them;
    no parameter of the model gives them). Adds a ``<ros2_control>`` system of the six legs
    (command interfaces position and effort, state interfaces position and velocity, initial
    value the home leg length) with one ``transmission_interface/SimpleTransmission`` per leg to
    its motor (``actuator.joint_names``): reduction ``1/r`` [rad/m] (r of
    :func:`~stewart_dynamics.model.drive.transmission_ratio`) and offset ``actuator.zero_length``,
    so that ``l = theta_m r + zero_length`` and ``Gamma = tau_m / r`` (efficiency and friction are
    not part of a SimpleTransmission).
    """
    P = params.platform_frame
    l_min, l_max = (float(x) for x in leg_length_limits)
    A, b = params.base_anchors, params.platform_anchors
    scale = float(np.mean(np.linalg.norm(A - A.mean(0), axis=1)))
    reach = l_max + float(np.abs(A).max()) + float(np.abs(b).max())
    home = robot_joint_positions(
        params,
        params.home_position[None],
        bryan_quaternions(*params.home_orientation)[None],
    )[0]
    out = [
        '<?xml version="1.0"?>\n',
        '<!-- Generated by stewart-dynamics urdf from the parameter table; do not edit. -->\n',
        f'<robot name={quoteattr(robot_name)}>\n',
        '  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>\n',
        '  <material name="steel"><color rgba="0.8 0.8 0.85 1"/></material>\n',
        '  <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>\n',
        f'  <link name={quoteattr(params.base_frame)}>\n',
        '    <visual>\n      <origin xyz="'
        + _v(A.mean(0) - [0.0, 0.0, 0.01 * scale])
        + '" rpy="0 0 0"/>\n'
        f'      <geometry><cylinder radius="{_f(1.1 * scale)}" length="{_f(0.02 * scale)}"/>'
        '</geometry>\n      <material name="grey"/>\n    </visual>\n  </link>\n',
    ]
    # The virtual 6-DoF chain: translations along the base axes, then Rx Ry Rz (eq. 1).
    parent = params.base_frame
    axes = ((1, 0, 0), (0, 1, 0), (0, 0, 1)) * 2
    for k, (name, axis) in enumerate(zip(platform_joint_names(params), axes)):
        child = P if k == 5 else f'{name}_link'
        if k < 3:
            limit = (-reach, reach, 1e6, 1e3)
        elif k == 4:
            limit = (-math.pi / 2, math.pi / 2, 1e6, 1e3)
        else:
            limit = (-math.pi, math.pi, 1e6, 1e3)
        out.append(_joint(name, 'prismatic' if k < 3 else 'revolute', parent, child,
                          axis=axis, limit=limit))
        if k < 5:
            out.append(f'  <link name={quoteattr(child)}/>\n')
        parent = child
    radius = float(np.max(np.linalg.norm(b - b.mean(0), axis=1)))
    out.append(
        f'  <link name={quoteattr(P)}>\n'
        + _inertial(params.platform_mass, params.platform_com, params.platform_inertia)
        + '    <visual>\n      <origin xyz="'
        + _v(b.mean(0))
        + '" rpy="0 0 0"/>\n'
        f'      <geometry><cylinder radius="{_f(1.05 * radius)}" '
        f'length="{_f(0.02 * scale)}"/></geometry>\n'
        '      <material name="blue"/>\n    </visual>\n  </link>\n'
    )
    rod = 0.03 * scale
    for i, J in enumerate(params.joint_names):
        (b_lo, b_hi), (g_lo, g_hi) = u_joint_limits(params.base_joint_axes[i], base_max_angle)
        out.append(_joint(f'{J}_u_beta', 'revolute', params.base_frame, f'{J}_cross',
                          xyz=A[i], axis=(0, 1, 0), limit=(b_lo, b_hi, 0.0, 1e3)))
        out.append(f'  <link name={quoteattr(J + "_cross")}/>\n')
        out.append(_joint(f'{J}_u_gamma', 'revolute', f'{J}_cross', f'{J}_cylinder',
                          axis=(0, 0, 1), limit=(g_lo, g_hi, 0.0, 1e3)))
        out.append(
            f'  <link name={quoteattr(J + "_cylinder")}>\n'
            + _inertial(params.cylinder_mass, (params.cylinder_com, 0.0, 0.0),
                        params.cylinder_inertia)
            + _cylinder_visual(0.0, 0.6 * l_min, 2 * rod, 'grey')
            + '  </link>\n'
        )
        out.append(_joint(J, 'prismatic', f'{J}_cylinder', f'{J}_piston', axis=(1, 0, 0),
                          limit=(l_min, l_max, max_force, max_rate)))
        out.append(
            f'  <link name={quoteattr(J + "_piston")}>\n'
            + _inertial(params.piston_mass, (-params.piston_com, 0.0, 0.0),
                        params.piston_inertia)
            + _cylinder_visual(-0.6 * l_min, 0.0, rod, 'steel')
            + '  </link>\n'
        )
        out.append(_joint(f'{J}_tip_joint', 'fixed', f'{J}_piston', f'{J}_tip'))
        out.append(f'  <link name={quoteattr(J + "_tip")}/>\n')
    out.append(_ros2_control(params, l_min, l_max, home[6 + 2::3], robot_name))
    out.append('</robot>\n')
    return ''.join(out)


def _ros2_control(params, l_min, l_max, home_lengths, robot_name) -> str:
    r = transmission_ratio(params.actuator_screw_lead, params.actuator_gear_ratio)
    out = [f'  <ros2_control name={quoteattr(robot_name)} type="system">\n',
           '    <hardware>\n      <plugin>mock_components/GenericSystem</plugin>\n'
           '    </hardware>\n']
    for J, l0 in zip(params.joint_names, home_lengths):
        out.append(
            f'    <joint name={quoteattr(J)}>\n'
            f'      <command_interface name="position">\n'
            f'        <param name="min">{_f(l_min)}</param>\n'
            f'        <param name="max">{_f(l_max)}</param>\n'
            f'      </command_interface>\n'
            f'      <command_interface name="effort"/>\n'
            f'      <state_interface name="position">\n'
            f'        <param name="initial_value">{_f(l0)}</param>\n'
            f'      </state_interface>\n'
            f'      <state_interface name="velocity"/>\n'
            f'    </joint>\n'
        )
    for J, M in zip(params.joint_names, params.actuator_joint_names):
        out.append(
            f'    <transmission name={quoteattr(J + "_transmission")}>\n'
            '      <plugin>transmission_interface/SimpleTransmission</plugin>\n'
            f'      <actuator name={quoteattr(M)} role="actuator1"/>\n'
            f'      <joint name={quoteattr(J)} role="joint1">\n'
            f'        <mechanical_reduction>{_f(1.0 / r)}</mechanical_reduction>\n'
            f'        <offset>{_f(params.actuator_zero_length)}</offset>\n'
            '      </joint>\n    </transmission>\n'
        )
    out.append('  </ros2_control>\n')
    return ''.join(out)
