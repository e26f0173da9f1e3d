"""
The model's parameter table: every geometry, inertia, gravity and drive parameter, once.

Each :class:`~stewart_dynamics.model.specs.ParameterSpec` gives the ROS name, kind, default, range
and a description with units and frame (frames: ``R_b`` base, ``R_p`` platform, ``R_bi`` leg i;
see :mod:`stewart_dynamics.model.parameters`). Defaults are the paper's Table 1 with this package's
default geometry (docs/paper-errata.md says which values are the paper's) and example drive values
(docs/drive.md) to replace with the actual drive's data.
"""

from __future__ import annotations

import math
from typing import Sequence

from stewart_dynamics.model.specs import ParameterSpec

__all__ = ['PARAMETER_SPECS']


def _circle(radius: float, degrees: Sequence[float]) -> list[float]:
    out: list[float] = []
    for d in degrees:
        a = math.radians(d)
        out += [radius * math.cos(a), radius * math.sin(a), 0.0]
    return out


_BASE_ANGLES_DEG = (-15.0, 15.0, 105.0, 135.0, 225.0, 255.0)
_PLATFORM_ANGLES_DEG = (-45.0, 45.0, 75.0, 165.0, 195.0, 285.0)

PARAMETER_SPECS: tuple[ParameterSpec, ...] = (
    ParameterSpec(
        'base_frame',
        'string',
        'stewart_base',
        'ROS frame id of the fixed base frame R_b (non-empty, no leading /); every setpoint '
        'must be expressed in it (an empty frame_id counts as this frame).',
    ),
    ParameterSpec(
        'platform_frame',
        'string',
        'stewart_platform',
        'ROS frame id of the platform frame R_p (origin C): the platform link of the URDF '
        '(stewart-dynamics urdf) and the child frame of the platform pose in TF.',
    ),
    ParameterSpec(
        'joint_names',
        'string_array',
        [f'leg_{i}' for i in range(1, 7)],
        'Names of the six prismatic actuators, legs 1..6, published in JointState.name.',
        length=6,
    ),
    ParameterSpec(
        'gravity',
        'double_array',
        [0.0, 0.0, -9.81],
        'Gravity acceleration vector g in R_b [m/s^2]. Enters the model as a base acceleration '
        '-g.',
        length=3,
    ),
    ParameterSpec(
        'home.position',
        'double_array',
        [0.0, 0.0, 0.78],
        'Home position of the platform origin C in R_b [m] (default: the paper section 8 home '
        'p_C = [0, 0, 0.78] m): the centre of the generated trajectories and of the '
        'identification excitation, the pose of stewart-dynamics show and check.',
        length=3,
    ),
    ParameterSpec(
        'home.orientation',
        'double_array',
        [0.0, 0.0, 0.0],
        'Home orientation of R_p in R_b as the Bryan angles [alpha, beta, gamma] of the paper '
        '(eq. 1), R = Rx(alpha) Ry(beta) Rz(gamma) [rad]; default level (no rotation).',
        length=3,
    ),
    ParameterSpec(
        'geometry.base_anchors',
        'double_array',
        _circle(0.5, _BASE_ANGLES_DEG),
        'U-joint centres A_1..A_6 in R_b [m], flattened as A_1 x y z, A_2 x y z, ...',
        length=18,
    ),
    ParameterSpec(
        'geometry.platform_anchors',
        'double_array',
        _circle(0.3, _PLATFORM_ANGLES_DEG),
        'S-joint centres b_1..b_6 in R_p [m] (relative to the platform origin C), flattened as '
        'b_1 x y z, ...; leg i joins A_i to b_i.',
        length=18,
    ),
    ParameterSpec(
        'geometry.base_joint_axes',
        'double_array',
        [0.0, 0.0, 1.0] * 6,
        'Neutral axis a_1..a_6 of each U joint in R_b [-]: the leg direction n_i at which the '
        'base joint angle angle(n_i, a_i) is zero, flattened as a_1 x y z, ...; any non-zero '
        'vector, normalised by the loader.',
        length=18,
    ),
    ParameterSpec(
        'geometry.platform_joint_axes',
        'double_array',
        [0.0, 0.0, 1.0] * 6,
        'Neutral axis c_1..c_6 of each S joint in R_p [-]: the leg direction n_i at which the '
        'platform joint angle angle(n_i, R c_i) is zero, flattened as c_1 x y z, ...; any '
        'non-zero vector, normalised by the loader.',
        length=18,
    ),
    ParameterSpec(
        'cylinder.mass',
        'double',
        0.5,
        'Mass of each cylinder (paper link 1) [kg].',
        min_value=0.0,
        exclusive_min=True,
    ),
    ParameterSpec(
        'cylinder.com',
        'double',
        0.25,
        'Distance c1 from the U-joint centre A_i to the cylinder CoM along the leg axis [m].',
        min_value=0.0,
    ),
    ParameterSpec(
        'cylinder.inertia',
        'double_array',
        [0.0002, 0.0038, 0.0038],
        'Principal inertia of the cylinder about its CoM in leg-frame R_bi axes (x along the leg) '
        '[kg m^2].',
        length=3,
        min_value=0.0,
        exclusive_min=True,
    ),
    ParameterSpec(
        'piston.mass',
        'double',
        1.0,
        'Mass of each piston (paper link 2) [kg].',
        min_value=0.0,
        exclusive_min=True,
    ),
    ParameterSpec(
        'piston.com',
        'double',
        0.25,
        'Distance c2 from the piston CoM to the S-joint centre B_i along the leg axis [m]; the '
        'CoM is at B_i - c2 n_i.',
        min_value=0.0,
    ),
    ParameterSpec(
        'piston.inertia',
        'double_array',
        [13e-4, 6.25e-4, 6.25e-4],
        'Principal inertia of the piston about its CoM in leg-frame R_bi axes at l = l0 [kg m^2]; '
        'the y and z moments grow as inertia_length_coeff * (l - l0)^2.',
        length=3,
        min_value=0.0,
        exclusive_min=True,
    ),
    ParameterSpec(
        'piston.inertia_length_coeff',
        'double',
        830e-4,
        "Coefficient k of the piston's transverse inertia growth k (l - l0)^2 [kg] "
        '(Table 1: 830e-4).',
        min_value=0.0,
    ),
    ParameterSpec(
        'piston.inertia_length_ref',
        'double',
        0.83,
        'Reference leg length l0 of the piston inertia law [m] (Table 1: 0.83).',
        min_value=0.0,
    ),
    ParameterSpec(
        'platform.mass',
        'double',
        3.0,
        'Mass of the moving platform [kg].',
        min_value=0.0,
        exclusive_min=True,
    ),
    ParameterSpec(
        'platform.com',
        'double_array',
        [0.0, 0.0, 0.0],
        'Platform CoM G relative to the platform origin C, in R_p [m] (g_p).',
        length=3,
    ),
    ParameterSpec(
        'platform.inertia',
        'double_array',
        [0.375, 0.1875, 0.1875],
        'Principal inertia of the platform about its CoM G in R_p axes [kg m^2].',
        length=3,
        min_value=0.0,
        exclusive_min=True,
    ),
    # The drive of each leg (identical on all legs): motor, gear, ball screw. docs/drive.md.
    ParameterSpec(
        'actuator.screw_lead',
        'double',
        0.005,
        'Lead of the ball screw: leg extension per screw revolution [m per screw revolution]. '
        'Example value, replace with the drive data.',
        min_value=0.0,
        exclusive_min=True,
    ),
    ParameterSpec(
        'actuator.gear_ratio',
        'double',
        1.0,
        'Gear ratio between motor and screw [motor revolutions per screw revolution]; 1 is a '
        'direct drive. Example value.',
        min_value=0.0,
        exclusive_min=True,
    ),
    ParameterSpec(
        'actuator.efficiency',
        'double',
        0.9,
        'Efficiency eta of gear and screw [-], the same in both power directions: the motor '
        'torque is r F_load / eta when the motor drives the load and r F_load eta when the load '
        'back-drives the motor. Example value.',
        min_value=0.0,
        max_value=1.0,
        exclusive_min=True,
    ),
    ParameterSpec(
        'actuator.rotor_inertia',
        'double',
        1e-4,
        'Moment of inertia of the motor rotor (with brake, encoder, coupling) about its axis '
        '[kg m^2 at the motor]. Example value.',
        min_value=0.0,
    ),
    ParameterSpec(
        'actuator.screw_inertia',
        'double',
        5e-6,
        'Moment of inertia of the screw (with the gear stage on the screw side) about its axis '
        '[kg m^2 at the screw]; reflected to the motor divided by gear_ratio^2. Example value.',
        min_value=0.0,
    ),
    ParameterSpec(
        'actuator.viscous_friction',
        'double',
        20.0,
        'Viscous friction coefficient of the drive, referred to the leg [N s/m at the leg]. '
        'Example value.',
        min_value=0.0,
    ),
    ParameterSpec(
        'actuator.coulomb_friction',
        'double',
        5.0,
        'Coulomb friction force of the drive, referred to the leg [N at the leg], smoothed as '
        'coulomb_friction tanh((dl/dt) / coulomb_velocity). Example value.',
        min_value=0.0,
    ),
    ParameterSpec(
        'actuator.coulomb_velocity',
        'double',
        0.001,
        'Smoothing speed of the Coulomb friction [m/s]: at this leg rate the friction reaches '
        'tanh(1) = 76% of coulomb_friction.',
        min_value=0.0,
        exclusive_min=True,
    ),
    ParameterSpec(
        'actuator.static_friction',
        'double',
        0.0,
        'Static (breakaway) friction force F_s of the drive, referred to the leg [N at the leg]; '
        '0 (the default) turns the Stribeck term off. When set it must be >= coulomb_friction: '
        'the leg friction becomes (coulomb_friction + (static_friction - coulomb_friction) '
        'exp(-((dl/dt) / stribeck_velocity)^2)) tanh((dl/dt) / coulomb_velocity) (docs/drive.md).',
        min_value=0.0,
    ),
    ParameterSpec(
        'actuator.stribeck_velocity',
        'double',
        0.01,
        'Stribeck speed v_s of the drive [m/s at the leg]: at |dl/dt| = v_s the excess '
        'static_friction - coulomb_friction has decayed to exp(-1) = 37%. Used only when '
        'static_friction is set.',
        min_value=0.0,
        exclusive_min=True,
    ),
    ParameterSpec(
        'actuator.torque_constant',
        'double',
        0.1,
        'Motor torque constant K_t [N m/A]: current = torque / K_t. Example value.',
        min_value=0.0,
        exclusive_min=True,
    ),
    ParameterSpec(
        'actuator.zero_length',
        'double',
        0.829815,
        'Leg length at motor angle 0 [m]; the default is the home-pose leg length of the default '
        'geometry (0.82981467 m at p_C = [0, 0, 0.78] m) rounded to 1 um. Example value.',
        min_value=0.0,
    ),
    ParameterSpec(
        'actuator.motor_signs',
        'double_array',
        [1.0] * 6,
        'Mounting sign of each motor, legs 1..6 [-], +1 or -1: with +1 a positive motor angle, '
        'speed, torque and current extend the leg, with -1 (a mirrored mounting, the other screw '
        'hand) they retract it. Applies to every motor output and the motor trajectory.',
        length=6,
        min_value=-1.0,
        max_value=1.0,
    ),
    ParameterSpec(
        'actuator.zero_offsets',
        'double_array',
        [0.0] * 6,
        'Motor angle of each motor at l_i = zero_length, legs 1..6 [rad at the motor] (an encoder '
        'offset): theta_m = motor_sign (l_i - zero_length) / r + zero_offset.',
        length=6,
    ),
    ParameterSpec(
        'actuator.joint_names',
        'string_array',
        [f'motor_{i}' for i in range(1, 7)],
        'Names of the six motors, legs 1..6.',
        length=6,
    ),
)
