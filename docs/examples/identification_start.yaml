# START of the identification worked example (docs/identification.md): config/stewart_platform.yaml
# with three choices a MuJoCo plant can honour (docs/simulation.md): the piston's inertia a rigid
# body can have (Table 1's breaks the triangle inequality), k = 0 (a MuJoCo body has a constant
# inertia) and efficiency 1. Geometry and drive kinematics are taken as known.
/**/stewart_feedforward:
  ros__parameters:
    base_frame: stewart_base
    joint_names: [leg_1, leg_2, leg_3, leg_4, leg_5, leg_6]
    gravity: [0.0, 0.0, -9.81]
    geometry:
      base_anchors: [0.48296291314453416, -0.12940952255126037, 0.0, 0.48296291314453416,
        0.12940952255126037, 0.0, -0.12940952255126037, 0.48296291314453416, 0.0,
        -0.35355339059327373, 0.3535533905932738, 0.0, -0.35355339059327384, -0.35355339059327373,
        0.0, -0.1294095225512605, -0.4829629131445341, 0.0]
      platform_anchors: [0.21213203435596428, -0.21213203435596423, 0.0, 0.21213203435596428,
        0.21213203435596423, 0.0, 0.07764571353075622, 0.28977774788672045, 0.0, -0.28977774788672045,
        0.07764571353075628, 0.0, -0.28977774788672045, -0.07764571353075608, 0.0,
        0.07764571353075614, -0.28977774788672045, 0.0]
      base_joint_axes: [0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0,
        0.0, 0.0, 1.0, 0.0, 0.0, 1.0]
      platform_joint_axes: [0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0,
        1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0]
    cylinder:
      mass: 0.5
      com: 0.25
      inertia: [0.0002, 0.0038, 0.0038]
    piston:
      mass: 1.0
      com: 0.25
      inertia: [0.0013, 0.00065, 0.00065]
      inertia_length_coeff: 0.0
      inertia_length_ref: 0.83
    platform:
      mass: 3.0
      com: [0.0, 0.0, 0.0]
      inertia: [0.375, 0.1875, 0.1875]
    actuator:
      joint_names: [motor_1, motor_2, motor_3, motor_4, motor_5, motor_6]
      screw_lead: 0.005
      gear_ratio: 1.0
      efficiency: 1.0
      rotor_inertia: 0.0001
      screw_inertia: 5.0e-06
      viscous_friction: 20.0
      coulomb_friction: 5.0
      coulomb_velocity: 0.001
      torque_constant: 0.1
      zero_length: 0.829815
    joint_limits: {base_max_angle: 0.7853981633974483, platform_max_angle: 1.0471975511965976}
