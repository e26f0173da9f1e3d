"""
The closed loop: model feedforward, six CSP servo drives and the MuJoCo plant (issue 11, A.2-3).

The hidden-style test of the issue: a fast trajectory with rotation (3 s figure-of-eight,
rotating by up to 10 deg about the paper's orientation: motors to 5000 rpm, leg accelerations to
2.6 m/s^2), the default drive (rotor and screw inertia, viscous and Coulomb friction, efficiency
0.9), the same 20 Hz critically damped gains for both runs. Figures asserted here and reported
in docs/simulation.md: PD + feedforward against PD alone, RMS leg-length error, PLANT = MODEL
(measured 0.34 um against 37.8 um, 111x) and PLANT = MODEL with a 30 % heavier platform
(0.81 um against 38.1 um, 47x).
"""

import math

import numpy as np
import pytest

from stewart_dynamics import bags
from stewart_dynamics.feedforward import stamps as stamps_codec
from stewart_dynamics.feedforward.setpoints import SetpointBatch
from stewart_dynamics.model.kinematics import quaternion_to_rotation
from stewart_dynamics.model.model import PlatformModel
from stewart_dynamics.model.parameters import PlatformParameters
from stewart_dynamics.paths import OutputPathError
from stewart_dynamics.simulation.drives import (
    CspServo,
    default_gains,
    load_inertia_at_motor,
    servo_torque,
    ServoGains,
)
from stewart_dynamics.simulation.plant import PlantOptions
from stewart_dynamics.simulation.simulate import (
    LEG_STATES_TOPIC,
    MOTOR_STATES_TOPIC,
    PLATFORM_POSE_TOPIC,
    SensorNoise,
    simulate,
    SimulationError,
    tracking_errors,
    write_simulation_bag,
)
from stewart_dynamics.trajectories.rotating import rotating_trajectory

MODEL = PlatformParameters.default()
HEAVY = MODEL.replace(
    platform_mass=1.3 * MODEL.platform_mass,
    platform_inertia=1.3 * np.asarray(MODEL.platform_inertia),
)


@pytest.fixture(scope='module')
def fast():
    """Return the hidden-style trajectory: 3 s at 1 kHz, rotating."""
    return rotating_trajectory(1000.0, 3.0)


@pytest.fixture(scope='module')
def exact_runs(fast):
    """Return the PD + FF and PD-alone runs on the exact plant (PLANT = MODEL)."""
    return simulate(fast, MODEL, feedforward=True), simulate(fast, MODEL, feedforward=False)


# --- the figures of the issue ----------------------------------------------------------------


def test_the_trajectory_is_fast_and_rotates(fast):
    ff = PlatformModel(MODEL).inverse_dynamics(*fast.model_inputs())
    assert np.abs(fast.angular_velocity).max() > 0.5  # rad/s
    assert np.abs(fast.angular_acceleration).max() > 5.0  # rad/s^2
    assert np.abs(ff.accelerations).max() > 2.0  # m/s^2 at the legs
    rpm = np.abs(ff.motor_velocities).max() * 60 / (2 * math.pi)
    assert 4000 < rpm < 6000  # fast, and still a motor's speed
    # the drive's inertia dominates the torque: feedforward has something to do
    J_alpha = (MODEL.actuator_rotor_inertia + MODEL.actuator_screw_inertia) * np.abs(
        ff.accelerations / (MODEL.actuator_screw_lead / (2 * math.pi))
    ).max()
    assert J_alpha > 0.5 * np.abs(ff.motor_torques).max()


def test_feedforward_cuts_the_rms_leg_error_tenfold_with_the_same_gains(exact_runs):
    with_ff, pd_only = exact_runs
    assert with_ff.gains == pd_only.gains
    assert with_ff.errors.leg_rms <= pd_only.errors.leg_rms / 10
    # the figures of docs/simulation.md, with margin: 0.34 um against 37.8 um (111x)
    assert with_ff.errors.leg_rms <= 1e-6
    assert pd_only.errors.leg_rms >= 20e-6
    assert with_ff.errors.position_rms <= pd_only.errors.position_rms / 10
    assert with_ff.errors.orientation_rms <= pd_only.errors.orientation_rms / 10


def test_feedforward_still_helps_on_a_30_percent_heavier_platform(fast, exact_runs):
    """PLANT = MODEL + 30 % platform mass and inertia; measured 0.81 um against 38.1 um (47x)."""
    with_ff = simulate(fast, MODEL, HEAVY, feedforward=True)
    pd_only = simulate(fast, MODEL, HEAVY, feedforward=False)
    assert with_ff.errors.leg_rms <= pd_only.errors.leg_rms / 10
    # the model error shows: the exact plant is tracked better
    assert with_ff.errors.leg_rms > exact_runs[0].errors.leg_rms


def test_the_plant_loses_what_the_model_efficiency_says(fast, exact_runs):
    """
    Check the plant's screw friction against the model's efficiency.

    The model's feedforward divides the load torque by eta = 0.9; the plant loses ``(1 - eta)
    |F_s|`` in the screw. The same feedforward tracks a plant without that loss (the ideal
    screw) worse: measured 0.84 um against 0.34 um RMS.
    """
    ideal = simulate(fast, MODEL, options=PlantOptions(efficiency='ideal'))
    assert ideal.errors.leg_rms > 1.5 * exact_runs[0].errors.leg_rms
    # and the model without efficiency fits the ideal screw better than the model with it
    lossless = simulate(fast, MODEL.replace(actuator_efficiency=1.0), MODEL,
                        options=PlantOptions(efficiency='ideal'))
    assert lossless.errors.leg_rms < ideal.errors.leg_rms


def test_the_s_joints_stay_closed_during_the_run(exact_runs):
    """The constraint gap of the soft S joints stays below 50 nm (measured 9.2 nm) in the loop."""
    for run in exact_runs:
        assert run.closure_gaps.max() <= 50e-9
        assert run.closure_gaps[0] <= 1e-14  # closed at the start


# --- the loop, step by step ------------------------------------------------------------------


def test_the_plant_starts_in_the_first_setpoint_state(fast, exact_runs):
    run = exact_runs[0]
    np.testing.assert_allclose(run.true_leg_lengths[0], run.reference_leg_lengths[0], atol=1e-14)
    np.testing.assert_allclose(run.platform_position[0], fast.position[0], atol=1e-15)
    assert abs(abs(run.platform_orientation[0] @ fast.orientation[0]) - 1) <= 1e-15
    # moving start: the platform starts with the setpoint's twist, no transient
    moving = fast.select(np.arange(600, 900))
    r = simulate(moving, MODEL)
    ff = PlatformModel(MODEL).inverse_dynamics(*moving.model_inputs())
    np.testing.assert_allclose(r.motor_velocities[0], ff.motor_velocities[0], atol=1e-9)
    assert np.abs(ff.motor_velocities[0]).max() > 50.0  # rad/s: it really moves
    assert r.errors.leg_max <= 2e-6


def test_the_drives_apply_the_csp_law_held_between_setpoints(fast, exact_runs):
    with_ff, pd_only = exact_runs
    ff = PlatformModel(MODEL).inverse_dynamics(*fast.model_inputs())
    kp, kd = with_ff.gains.kp_array, with_ff.gains.kd_array
    for run, tau_ff in ((with_ff, ff.motor_torques), (pd_only, 0.0)):
        expected = (
            tau_ff
            + kp * (ff.motor_positions - run.motor_positions)
            + kd * (ff.motor_velocities - run.motor_velocities)
        )
        np.testing.assert_allclose(run.applied_torques, expected, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(pd_only.feedforward_torques, 0.0)
    np.testing.assert_allclose(with_ff.feedforward_torques, ff.motor_torques)
    assert with_ff.plant_steps == len(fast) - 1  # 1 kHz setpoints, 1 ms plant steps


def test_servo_law_hold_and_limit():
    tau = servo_torque(1.0, 2.0, 0.5, 0.75, 1.5, 4.0, 0.2)
    assert tau == pytest.approx(0.5 + 4.0 * 0.25 + 0.2 * 0.5)
    servo = CspServo(ServoGains(kp=2.0, kd=0.1), feedforward=False, torque_limit=0.3)
    out = servo.update(np.ones(6), np.zeros(6), np.full(6, 10.0), np.zeros(6), np.zeros(6))
    np.testing.assert_array_equal(out, 0.3)  # 2.0 clipped; the feedforward dropped
    np.testing.assert_array_equal(servo.torque, out)  # held
    with pytest.raises(ValueError, match='kp'):
        ServoGains(kp=-1.0, kd=0.0)
    g = ServoGains(kp=np.arange(6.0), kd=np.float64(0.5))
    assert g.kp == (0.0, 1.0, 2.0, 3.0, 4.0, 5.0) and g.kd == 0.5 and hash(g)
    with pytest.raises(ValueError, match='kp'):
        ServoGains(kp=[1.0, 2.0], kd=0.0)
    with pytest.raises(ValueError, match='kd'):
        ServoGains(kp=1.0, kd=[0.1] * 5 + [math.nan])


def test_default_gains_place_the_loop_at_20_hz_critically_damped():
    g = default_gains(MODEL)
    J = load_inertia_at_motor(MODEL)
    w = 2 * math.pi * 20.0
    assert g.kp == pytest.approx(J * w * w, rel=1e-14)
    assert g.kd == pytest.approx(2 * J * w, rel=1e-14)
    r = MODEL.actuator_screw_lead / (2 * math.pi)
    assert J == pytest.approx(1.05e-4 + r * r * 1.5, rel=1e-14)
    assert g.kp == pytest.approx(1.673, abs=1e-3) and g.kd == pytest.approx(0.02663, abs=1e-5)


def test_the_log_is_what_the_drives_measured(fast):
    p = MODEL
    short = fast.select(np.arange(0, 400))
    r = simulate(short, p)
    ratio = p.actuator_screw_lead / (2 * math.pi * p.actuator_gear_ratio)
    np.testing.assert_allclose(r.leg_lengths, p.actuator_zero_length + ratio * r.motor_positions)
    np.testing.assert_allclose(r.leg_rates, ratio * r.motor_velocities)
    np.testing.assert_allclose(r.leg_forces, r.motor_torques / ratio)
    # no noise: the log is the true state
    np.testing.assert_allclose(r.leg_lengths, r.true_leg_lengths, atol=1e-15)
    np.testing.assert_array_equal(r.motor_torques, r.applied_torques)
    assert r.joint_names == p.joint_names and r.motor_names == p.actuator_joint_names
    np.testing.assert_array_equal(r.stamps, short.stamps)
    assert 'leg length error' in r.summary() and 'k = 0' in r.summary()


def test_sensor_noise_is_seeded_and_enters_the_loop(fast):
    short = fast.select(np.arange(0, 300))
    noise = SensorNoise(encoder=1e-4, speed=0.02, torque=1e-3, seed=7)
    a = simulate(short, MODEL, noise=noise)
    b = simulate(short, MODEL, noise=noise)
    c = simulate(short, MODEL, noise=SensorNoise(encoder=1e-4, speed=0.02, torque=1e-3, seed=8))
    np.testing.assert_array_equal(a.motor_positions, b.motor_positions)
    np.testing.assert_array_equal(a.motor_torques, b.motor_torques)
    assert not np.array_equal(a.motor_positions, c.motor_positions)
    enc = a.motor_positions - (a.true_leg_lengths - MODEL.actuator_zero_length) / (
        MODEL.actuator_screw_lead / (2 * math.pi)
    )
    assert 0.5e-4 < enc.std() < 2e-4  # the encoder noise, as the drives saw it
    tq = a.motor_torques - a.applied_torques
    assert 0.5e-3 < tq.std() < 2e-3
    with pytest.raises(ValueError, match='encoder'):
        SensorNoise(encoder=-1.0)
    assert SensorNoise.from_text('torque=1e-3, encoder=2e-6,seed=4') == SensorNoise(
        encoder=2e-6, speed=0.0, torque=1e-3, seed=4
    )
    assert SensorNoise.from_text('') == SensorNoise()
    for bad in ('encoder=-1', 'noise=1', 'speed', 'seed=1.5', 'speed=1,speed=2'):
        with pytest.raises(ValueError):
            SensorNoise.from_text(bad)


def test_irregular_stamps_and_a_finer_plant_step(fast):
    keep = np.sort(np.r_[np.arange(0, 200, 1), np.arange(200, 600, 3)])
    sub = fast.select(keep)
    r = simulate(sub, MODEL, options=PlantOptions(max_timestep=5e-4))
    gaps = np.diff(sub.stamps) / 1e9
    assert r.plant_steps == int(np.sum(np.ceil(gaps / 5e-4 - 1e-9)))
    assert r.errors.leg_max <= 20e-6


def test_tracking_errors_figures():
    n = 4
    ref = np.zeros((n, 6))
    legs = ref.copy()
    legs[1, 2] = 3e-6
    q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    a = 1e-3
    q2 = q.copy()
    q2[2] = [math.sin(a / 2), 0.0, 0.0, -math.cos(a / 2)]  # same rotation class, sign flipped
    pos = np.zeros((n, 3))
    pos2 = pos.copy()
    pos2[3] = [3e-6, 4e-6, 0.0]
    e = tracking_errors(legs, ref, pos2, pos, q2, q)
    assert e.leg_max == pytest.approx(3e-6) and e.leg_rms == pytest.approx(3e-6 / math.sqrt(24))
    assert e.position_max == pytest.approx(5e-6)
    assert e.orientation_max == pytest.approx(a, rel=1e-9)


# --- bad input -------------------------------------------------------------------------------


def test_bad_input_is_refused_with_a_one_line_reason(fast, tmp_path, monkeypatch):
    with pytest.raises(SimulationError, match='at least two'):
        simulate(fast.select([0]), MODEL)
    swapped = SetpointBatch(fast.stamps[[0, 2, 1]], fast.values[[0, 2, 1]], fast.frame_id)
    with pytest.raises(SimulationError, match='increase strictly'):
        simulate(swapped, MODEL)
    values = fast.values[:5].copy()
    values[3, 8] = math.nan
    with pytest.raises(SimulationError, match='setpoint 3 .*non-finite'):
        simulate(SetpointBatch(fast.stamps[:5], values, fast.frame_id), MODEL)
    values = fast.values[:5].copy()
    values[2, 3:7] = [0.0, 0.0, 0.0, 0.5]
    with pytest.raises(SimulationError, match='model refuses'):
        simulate(SetpointBatch(fast.stamps[:5], values, fast.frame_id), MODEL)
    with pytest.raises(ValueError, match='kp'):
        simulate(fast.select([0, 1]), MODEL, kp=-1.0)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SimulationError, match='diverged'):
        simulate(fast.select(np.arange(50)), MODEL, kp=1e4, kd=10.0)
    assert list(tmp_path.iterdir()) == []  # MuJoCo wrote no MUJOCO_LOG.TXT
    import mujoco

    assert mujoco.MjLogConfig.get().logto_file  # and its settings are back


# --- the log bag -----------------------------------------------------------------------------


def test_the_log_bag_holds_the_three_topics(tmp_path, fast):
    short = fast.select(np.arange(0, 120))
    r = simulate(short, MODEL, noise=SensorNoise(encoder=1e-5, seed=3))
    out = write_simulation_bag(tmp_path / 'measured', r)
    assert out == tmp_path / 'measured' and (out / 'metadata.yaml').is_file()
    assert bags.bag_topics(out) == {
        MOTOR_STATES_TOPIC: 'sensor_msgs/msg/JointState',
        LEG_STATES_TOPIC: 'sensor_msgs/msg/JointState',
        PLATFORM_POSE_TOPIC: 'geometry_msgs/msg/PoseStamped',
    }
    by_topic = {}
    for m in bags.read_messages(out):
        by_topic.setdefault(m.topic, []).append(m)
    for topic, msgs in by_topic.items():
        assert len(msgs) == len(short)
        stamps = [stamps_codec.to_ns(m.msg.header.stamp) for m in msgs]
        np.testing.assert_array_equal(stamps, short.stamps)
        np.testing.assert_array_equal([m.log_time for m in msgs], short.stamps)
        assert {m.msg.header.frame_id for m in msgs} == {MODEL.base_frame}
    motors = by_topic[MOTOR_STATES_TOPIC]
    assert list(motors[0].msg.name) == list(MODEL.actuator_joint_names)
    np.testing.assert_array_equal([m.msg.position for m in motors], r.motor_positions)
    np.testing.assert_array_equal([m.msg.effort for m in motors], r.motor_torques)
    legs = by_topic[LEG_STATES_TOPIC]
    assert list(legs[0].msg.name) == list(MODEL.joint_names)
    np.testing.assert_array_equal([m.msg.position for m in legs], r.leg_lengths)
    np.testing.assert_array_equal([m.msg.velocity for m in legs], r.leg_rates)
    np.testing.assert_array_equal([m.msg.effort for m in legs], r.leg_forces)
    pose = by_topic[PLATFORM_POSE_TOPIC]
    p = pose[7].msg.pose
    np.testing.assert_array_equal([p.position.x, p.position.y, p.position.z],
                                  r.platform_position[7])
    np.testing.assert_array_equal(
        [p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w],
        r.platform_orientation[7],
    )
    # ground truth: the setpoint's pose up to the tracking error
    R = quaternion_to_rotation(np.asarray(r.platform_orientation[7:8]))[0]
    np.testing.assert_allclose(
        R, quaternion_to_rotation(np.asarray(short.orientation[7:8]))[0], atol=1e-5
    )
    # rosbags reads it too (the bag is a standard rosbag2 directory)
    from rosbags.highlevel import AnyReader

    with AnyReader([out]) as reader:
        assert sum(c.msgcount for c in reader.connections) == 3 * len(short)


def test_the_log_bag_is_written_atomically(tmp_path, fast):
    r = simulate(fast.select(np.arange(0, 20)), MODEL)
    with pytest.raises(OutputPathError, match='does not exist'):  # one line, exit 2
        write_simulation_bag(tmp_path / 'missing' / 'out', r)
    assert not (tmp_path / 'missing').exists()
    broken = type(r)(**{**r.__dict__, 'motor_positions': r.motor_positions[:5]})
    with pytest.raises(IndexError):
        write_simulation_bag(tmp_path / 'out.mcap', broken)
    assert list(tmp_path.iterdir()) == []
    assert write_simulation_bag(tmp_path / 'out.mcap', r).is_file()


def test_start_at_rest_starts_the_plant_with_zero_twist():
    """A run started mid-motion: the first setpoint's twist, or rest (as the plant node starts)."""
    params = PlatformParameters.default()
    moving = rotating_trajectory(1000.0, 1.0).select(slice(500, 540))
    assert np.abs(moving.values[0, 7:13]).max() > 0.05  # a twist worth starting with
    ff = PlatformModel(params).inverse_dynamics(*moving.model_inputs())
    along = simulate(moving, params)
    at_rest = simulate(moving, params, start_at_rest=True)
    np.testing.assert_allclose(along.motor_velocities[0], ff.motor_velocities[0], rtol=1e-9,
                               atol=1e-9)
    np.testing.assert_array_equal(at_rest.motor_velocities[0], np.zeros(6))
    np.testing.assert_allclose(at_rest.motor_positions[0], along.motor_positions[0], rtol=0,
                               atol=1e-12)  # the same pose
    assert at_rest.errors.leg_rms > 10 * along.errors.leg_rms  # the start-up transient


def test_speed_noise_is_what_the_drives_read_and_log(fast):
    """
    Speed noise alone: the first sample's logged speed is the true one plus the seed's draw.

    The first state is the same with and without noise (set_state), so the difference there is
    the draw exactly, and the drives act on it (their torque changes by ``-kd`` times it).
    """
    short = fast.select(np.arange(0, 50))
    noise = SensorNoise(speed=0.02, seed=11)
    a = simulate(short, MODEL, noise=noise)
    b = simulate(short, MODEL)
    _, speed, _ = noise.draw(len(short))
    np.testing.assert_allclose(a.motor_velocities[0] - b.motor_velocities[0], speed[0],
                               rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.applied_torques[0] - b.applied_torques[0],
                               -a.gains.kd * speed[0], rtol=1e-9, atol=1e-12)
    assert 0.01 < np.std(a.motor_velocities - b.motor_velocities) < 0.04
