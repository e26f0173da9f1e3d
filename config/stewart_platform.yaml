# Parameters of the stewart_feedforward node (ROS 2 parameter file).
# Model: Fried, Djouani, Borojeni, Iqbal, "An Inverse Dynamic Model of the Gough-Stewart Platform";
# inertias are the paper's Table 1. SI units throughout. Frames: R_b = fixed base (frame id base_frame),
# R_p = platform frame (origin C), R_bi = leg frame (x axis along the leg, paper eq. 2).
/**/stewart_feedforward:  # any namespace (a plain key matches /stewart_feedforward only)
  ros__parameters:
    base_frame: stewart_base
    platform_frame: stewart_platform        # frame id of R_p (origin C): the URDF's platform link
    home:                                   # home pose: trajectories, excitation, show, check
      position: [0.0, 0.0, 0.78]            # C in R_b [m] (paper section 8)
      orientation: [0.0, 0.0, 0.0]          # Bryan angles R = Rx(alpha) Ry(beta) Rz(gamma) [rad]
    joint_names: [leg_1, leg_2, leg_3, leg_4, leg_5, leg_6]
    gravity: [0.0, 0.0, -9.81]            # g in R_b [m/s^2]
    geometry:
      # A_i in R_b [m]: 0.5 m circle at [-15, 15, 105, 135, 225, 255] deg, z = 0
      base_anchors: [
         0.48296291314453416, -0.12940952255126037, 0.0,
         0.48296291314453416,  0.12940952255126037, 0.0,
        -0.12940952255126037,  0.48296291314453416, 0.0,
        -0.35355339059327373,  0.35355339059327379, 0.0,
        -0.35355339059327384, -0.35355339059327373, 0.0,
        -0.12940952255126051, -0.48296291314453410, 0.0]
      # b_i in R_p [m]: 0.3 m circle at [-45, 45, 75, 165, 195, 285] deg, z = 0 (leg i joins A_i to b_i)
      platform_anchors: [
         0.21213203435596428, -0.21213203435596423, 0.0,
         0.21213203435596428,  0.21213203435596423, 0.0,
         0.07764571353075622,  0.28977774788672046, 0.0,
        -0.28977774788672046,  0.07764571353075628, 0.0,
        -0.28977774788672046, -0.07764571353075609, 0.0,
         0.07764571353075614, -0.28977774788672046, 0.0]
      # Neutral axes of the passive joints, one vector per leg (any non-zero vector; the loader
      # normalises it). The joint angle of leg i is the angle between the leg direction n_i and the
      # axis: a_i of the U joint in R_b, c_i of the S joint in R_p (R c_i in R_b). docs/drive.md
      base_joint_axes: [
        0.0, 0.0, 1.0,  0.0, 0.0, 1.0,  0.0, 0.0, 1.0,
        0.0, 0.0, 1.0,  0.0, 0.0, 1.0,  0.0, 0.0, 1.0]
      platform_joint_axes: [
        0.0, 0.0, 1.0,  0.0, 0.0, 1.0,  0.0, 0.0, 1.0,
        0.0, 0.0, 1.0,  0.0, 0.0, 1.0,  0.0, 0.0, 1.0]
    cylinder:                               # paper link 1
      mass: 0.5                             # [kg]
      com: 0.25                             # c1: A_i to CoM along the leg [m]
      inertia: [0.0002, 0.0038, 0.0038]     # about the CoM, leg axes [kg m^2]
    piston:                                 # paper link 2
      mass: 1.0                             # [kg]
      com: 0.25                             # c2: CoM to B_i along the leg [m]
      inertia: [0.0013, 0.000625, 0.000625] # 1e-4 x [13, 6.25, 6.25] at l = l0, leg axes [kg m^2]
      inertia_length_coeff: 0.083           # k in I_y = I_z = 6.25e-4 + k (l - l0)^2 [kg] (830e-4)
      inertia_length_ref: 0.83              # l0 [m]
    platform:
      mass: 3.0                             # [kg]
      com: [0.0, 0.0, 0.0]                  # g_p: CoM G relative to C, in R_p [m]
      inertia: [0.375, 0.1875, 0.1875]      # about G, R_p axes [kg m^2]
    # Drive of each leg (identical on all legs): motor -> gear -> ball screw -> leg (docs/drive.md).
    # THESE ARE EXAMPLE VALUES of a small ball-screw actuator: replace them with your drive's data.
    # They do not change the leg lengths, rates and forces Gamma_i, only the motor outputs.
    actuator:
      joint_names: [motor_1, motor_2, motor_3, motor_4, motor_5, motor_6]
      screw_lead: 0.005                     # [m per screw revolution], > 0
      gear_ratio: 1.0                       # [motor revolutions per screw revolution], > 0
      efficiency: 0.9                       # gear and screw, both power directions, (0, 1]
      rotor_inertia: 0.0001                 # [kg m^2 at the motor], >= 0 (reflected: 158 kg)
      screw_inertia: 0.000005               # [kg m^2 at the screw], >= 0
      viscous_friction: 20.0                # [N s/m at the leg], >= 0
      coulomb_friction: 5.0                 # [N at the leg], >= 0
      coulomb_velocity: 0.001               # [m/s], > 0: tanh smoothing speed of the Coulomb term
      static_friction: 0.0                  # F_s [N at the leg]: 0 = no Stribeck term, else >= coulomb
      stribeck_velocity: 0.01               # v_s [m/s], > 0: Stribeck decay speed (docs/drive.md)
      torque_constant: 0.1                  # K_t [N m/A], > 0
      zero_length: 0.829815                 # leg length at motor angle 0 [m] (home pose: 0.829815)
      motor_signs: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]    # +1: a positive motor angle extends the leg
      zero_offsets: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # motor angle at l = zero_length [rad]
    # Passive joint limits [rad] (docs/drive.md, "Joint limits"): a setpoint with a U (base) or S
    # (platform) joint angle above its limit is refused (joint_limit). The default geometry reaches
    # at most 41.4 / 59.1 deg within a +-0.1 m box and +-15 deg Bryan angles (x-y-z) about the
    # home pose: the S joints come within 1 deg of their 60 deg limit there.
    joint_limits:
      base_max_angle: 0.7853981633974483      # 45 deg, U joints, angle(n_i, a_i)
      platform_max_angle: 1.0471975511965976  # 60 deg, S joints, angle(n_i, R c_i)
    # Admissible leg lengths [l_min, l_max] of A_i B_i [m], the actuators' stroke: a setpoint with
    # a leg outside is refused (leg_length_limits), and the excitation stays 2 cm inside them.
    leg_length_limits: [0.6, 1.1]
