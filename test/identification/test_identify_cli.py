"""
``stewart-dynamics identify`` on closed-loop logs of the MuJoCo plant (issue 12, parts 1-5).

The machine (the plant of ``simulate``) differs from START in payload (platform mass and inertia
+30 %), viscous friction (30 against 20 N s/m) and rotor inertia (1.5e-4 against 1e-4 kg m^2);
the log is the closed loop of ``simulate`` (PD + feedforward from START) along the excitation of
``trajectory --profile excitation`` (40 s at 500 Hz), with sensor noise from a seed, written as a
robot's bag. The unseen motion is another multi-sine (other period, phases and amplitudes), 20 s.

What makes the comparison fair: the plant cannot be what the model describes in two ways
(docs/simulation.md), so START and the truth share the choices that remove them: ``k = 0`` (a
MuJoCo body has a constant inertia) and the piston's physical inertia (Table 1's breaks the
triangle inequality and the plant would raise it). The drive is lossless (efficiency 1; the
lossy drives are in test_identification_battery.py). The third, the plant's dry friction
(MuJoCo's frictionloss constraint, with stiction, against the model's ``F_c tanh(v / v_c)``),
is a real departure: the frictional
machine (Coulomb 8 N, START 5 N) must be predicted within the figures, and every base parameter
the log determines, the drive's included, must hold the truth within 3 sigma. What makes that
possible (docs/identification.md): the torques are matched to the differentiator's window (the
SG acceleration is an exact kernel mean of the true one, the torque is taken through the same
kernel), the rows whose window reaches a leg standstill are left out, and the standard
deviations are Newey-West's (the residuals of a 500 Hz log are correlated in time).
"""

from pathlib import Path
import re
import time

import numpy as np
import pytest

from stewart_dynamics import bags
from stewart_dynamics.cli import main
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.feedforward.setpoints import SetpointBatch
from stewart_dynamics.identification.excitation import multisine_excitation
from stewart_dynamics.identification.log import (
    held_to_midpoints,
    identify_bag,
    read_joint_log,
    write_parameters,
)
from stewart_dynamics.model import regressor
from stewart_dynamics.model.model import PlatformModel
from stewart_dynamics.simulation.simulate import (
    SensorNoise,
    simulate,
    write_simulation_bag,
)

ROOT = Path(__file__).resolve().parents[2]
RATE = 500.0
START = load_config(ROOT / 'config' / 'stewart_platform.yaml').params.replace(
    piston_inertia=[0.0013, 0.00065, 0.00065],
    piston_inertia_length_coeff=0.0,
    actuator_efficiency=1.0,
)
FRICTIONAL = START.replace(
    platform_mass=1.3 * START.platform_mass,
    platform_inertia=1.3 * START.platform_inertia,
    actuator_viscous_friction=30.0,
    actuator_coulomb_friction=8.0,
    actuator_rotor_inertia=1.5e-4,
)
#: Encoder [rad] (about 18 bits per revolution), speed [rad/s], torque [N m] (0.25 % of the RMS).
NOISE = {'encoder': 2e-5, 'speed': 0.02, 'torque': 1e-3}


def as_setpoints(trajectory):
    """Convert an excitation trajectory to a setpoint batch (stamps k / rate)."""
    stamps = (trajectory.time * 1e9).round().astype(np.int64)
    return SetpointBatch.from_vectors(stamps, *trajectory.state(), frame_id='stewart_base')


@pytest.fixture(scope='module')
def files(tmp_path_factory):
    """Write START and the excitation bag (by the verb); return them and the unseen motion."""
    d = tmp_path_factory.mktemp('identify')
    start = write_parameters(d / 'start.yaml', ROOT / 'config' / 'stewart_platform.yaml', START)
    assert load_config(start).params.to_flat_dict() == START.to_flat_dict()
    excitation = d / 'excitation.mcap'
    assert main(['trajectory', '--profile', 'excitation', '--duration', '40', '--rate', '500',
                 '--params', str(start), '--output', str(excitation)]) == 0
    unseen = multisine_excitation(START, duration=20.0, rate=RATE, period=8.0, seed=11,
                                  amplitudes=(0.06, 0.07, 0.05, 0.25, 0.2, 0.3),
                                  report_condition=False)
    return d, start, bags.read_setpoints(excitation), as_setpoints(unseen)


def run(files, plant, name, seed):
    """Simulate the log and the unseen motion on ``plant``, write both bags, identify."""
    d, start, setpoints, unseen = files
    log, other = d / f'{name}.mcap', d / f'{name}_unseen.mcap'
    write_simulation_bag(log, simulate(setpoints, START, plant,
                                       noise=SensorNoise(**NOISE, seed=seed)))
    write_simulation_bag(other, simulate(unseen, START, plant,
                                         noise=SensorNoise(**NOISE, seed=seed + 1)))
    t0 = time.perf_counter()
    report = identify_bag(log, start, validate=other)
    return report, time.perf_counter() - t0


@pytest.fixture(scope='module')
def frictional(files):
    return run(files, FRICTIONAL, 'frictional', 3)


def z_scores(report, truth):
    r = report.result
    return (r.estimate - r.base.base_vector(regressor.parameter_vector(truth))) / r.std


def test_frictional_machine_predicts_an_unseen_motion(frictional):
    report, _ = frictional  # the runtime: benchmarks/bench_identification.py
    r = report.result
    assert not r.poorly_excited and r.condition < 100.0
    # The unseen motion's motor torques (measured, with noise) within 1.5 % RMS.
    assert report.validation.rms < 0.015, report.validation.relative_rms
    assert report.fit.rms < 0.015
    # Its leg forces Gamma within 3 % of the truth's, on the states of the unseen log.
    from stewart_dynamics.identification import states_from_lengths

    log = report.validation_log
    lengths = START.actuator_zero_length + regressor_r() * log.positions
    states = states_from_lengths(START, lengths, log.rate)
    x = states.state(states.valid)
    got = PlatformModel(r.consistent).inverse_dynamics(*x).forces
    want = PlatformModel(FRICTIONAL).inverse_dynamics(*x).forces
    assert np.sqrt(np.mean((got - want) ** 2) / np.mean(want**2)) < 0.03
    # START itself is far off: the test would fail without identification.
    assert np.sqrt(np.mean((PlatformModel(START).inverse_dynamics(*x).forces - want) ** 2)
                   / np.mean(want**2)) > 0.05


def test_residuals_are_printed_against_start_and_the_noise_floor(frictional):
    """
    Each residual line gives START's residual and the floor of the noise the fit estimates.

    The log's torque noise is white, 1e-3 N m per motor: the floor is 1e-3 over the log's RMS
    torque, and the fit estimates it to within 10 % (measured: 0.4 %). The identified set's
    residual is at most 1.5 times the floor (measured 1.28 and 1.31: the encoder and speed noise
    enter through the states) and START's is 10 times above it.
    """
    report, _ = frictional
    for pred, start, log in ((report.fit, report.start_fit, report.log),
                             (report.validation, report.start_validation,
                              report.validation_log)):
        rows = np.isfinite(log.efforts).all(axis=1)
        floor = NOISE['torque'] / np.sqrt(np.mean(log.efforts[rows] ** 2))
        assert 0.9 * floor <= pred.noise <= 1.1 * floor, (pred.noise, floor)
        assert pred.noise <= pred.rms <= 1.5 * pred.noise
        assert start.rms > 10 * pred.rms
    text = report.text()
    assert f"START's: {100 * report.start_fit.rms:.3f} %" in text
    assert f'the torque noise the fit estimates alone: {100 * report.validation.noise:.3f} %' \
        in text


def regressor_r():
    from stewart_dynamics.model import drive

    return drive.transmission_ratio(START.actuator_screw_lead, START.actuator_gear_ratio)


def test_every_determined_base_parameter_holds_the_truth_within_three_sigma(frictional):
    """
    All 19 base parameters, the drive's included, hold the truth within 3 sigma (the HAC ones).

    Measured (seed 3): the largest |z| is 2.2 (``platform.mz``); the drive's are J_m 0.66,
    b 0.65, F_c -1.56. Before the matched torques, b was 8 and F_c 11 sigma off.
    """
    report, _ = frictional
    r = report.result
    drive = np.array([r.names[i].startswith('drive') for i in r.base.independent])
    assert r.determined.sum() >= 17 and r.determined[drive].all()
    z = z_scores(report, FRICTIONAL)
    ok = r.determined
    assert np.all(np.abs(z[ok]) < 3.0), dict(zip(np.array(r.base.labels)[ok], z[ok]))
    # The method is reported: the rows left out and the bandwidth.
    assert r.hold == 'zoh' and 0 < r.excluded_rows < 0.5 * (r.rows + r.excluded_rows)
    assert r.hac_bandwidth > r.window
    assert 'left out near a standstill' in report.text() and 'bandwidth' in report.text()


def test_drive_parameters_are_close_in_absolute_terms(frictional):
    """
    The drive's base parameters are close to the truth in absolute terms as well.

    Measured (seed 3): J_m 1.55001e-4 for 1.55e-4 (6e-6), b 30.022 for 30 (0.07 %), F_c 7.987
    for 8 (0.013 N). The bounds (J_m 1e-4 relative, b 0.5 %, F_c 0.1 N) are tighter than the
    plant's departure allowed before (0.05 %, 5 %, 0.5 N), and START is far outside them.
    """
    report, _ = frictional
    r = report.result
    truth = r.base.base_vector(regressor.parameter_vector(FRICTIONAL))
    k = {r.names[i]: n for n, i in enumerate(r.base.independent)}
    J, b, Fc = (k['drive.J'], k['drive.b'], k['drive.Fc'])
    assert r.determined[[J, b, Fc]].all()
    assert abs(r.estimate[J] / truth[J] - 1.0) < 1e-4
    assert abs(r.estimate[b] / truth[b] - 1.0) < 5e-3
    assert abs(r.estimate[Fc] - truth[Fc]) < 0.1
    # START's values are outside these bounds: the drive was identified.
    assert abs(r.start[b] / truth[b] - 1.0) > 0.05 and abs(r.start[Fc] - truth[Fc]) > 0.5


def test_noise_free_machine_without_dry_friction_shows_no_friction_bias(files):
    """
    The cause of the old bias: the SG acceleration is a 0.1 s kernel mean, the torque was not.

    The closed loop's acceleration jumps at every reversal (START's feedforward switches its
    5 N Coulomb term within 2 ms); the differentiator smears the jump over its window, the raw
    torque does not, and the fit took the mismatch for friction: b = 28.96 N s/m for 30 and
    F_c = 0.29 N for 0 (unmatched, on the mid-interval states). On MuJoCo's exact states
    (``qacc``) the same fit gives 29.984 and 4e-4 N: the plant (RK4, 1 ms) was not the cause.
    Matched: b within 5e-5 of 30, F_c 1.4e-4 N.
    """
    from stewart_dynamics.identification import identify_motor_log
    from stewart_dynamics.identification.log import JointLog

    _, _, setpoints, _ = files
    machine = FRICTIONAL.replace(actuator_coulomb_friction=0.0)
    res = simulate(setpoints, START, machine)
    truth = regressor.parameter_vector(machine)

    def drive_terms(result):
        k = {result.names[i]: n for n, i in enumerate(result.base.independent)}
        return result.estimate[k['drive.b']], result.estimate[k['drive.Fc']]

    mid = held_to_midpoints(JointLog('motor_torques', Path('log'), '', res.stamps, RATE,
                                     res.motor_positions, res.motor_velocities,
                                     res.motor_torques))
    old = identify_motor_log(START, RATE, mid.positions, mid.efforts, mid.velocities, hold=None,
                             low_speed_factor=None, hac=False, consistent=False)
    b, Fc = drive_terms(old)
    assert b < 0.98 * truth[21] and Fc > 0.2
    new = identify_motor_log(START, RATE, res.motor_positions, res.motor_torques,
                             res.motor_velocities, hold='zoh', consistent=False)
    b, Fc = drive_terms(new)
    assert abs(b / truth[21] - 1.0) < 2e-4 and abs(Fc) < 1e-3


def test_the_plant_is_rigid_body_physics_on_its_exact_states(files):
    """
    On MuJoCo's exact states the truth's model gives the plant's torques: not the plant's bias.

    12 s of the closed loop on the frictionless machine, the platform's ``qpos``, ``qvel`` and
    ``qacc`` (``mj_forward`` with the held torque) at each stamp: the truth's motor torques are
    the applied ones to 0.03 % RMS (measured 0.028 %, the same at a 0.5 ms step or a stiffer
    S-joint impedance), and the fit on them gives b within 0.1 % and F_c within 5 mN of 0
    (measured 29.984 N s/m, -1e-4 N).
    """
    import mujoco

    from stewart_dynamics.model.kinematics import quaternion_to_rotation
    from stewart_dynamics.identification import identify_states
    from stewart_dynamics.simulation.drives import CspServo, default_gains
    from stewart_dynamics.simulation.plant import quiet_mujoco, StewartPlant

    _, _, setpoints, _ = files
    machine = FRICTIONAL.replace(actuator_coulomb_friction=0.0)
    ff = PlatformModel(START).inverse_dynamics(*setpoints.model_inputs())
    plant = StewartPlant(machine)
    x, times, n = setpoints.values, setpoints.times, 6000
    plant.set_state(x[0, 0:3], x[0, 3:7], x[0, 7:10], x[0, 10:13])
    servo = CspServo(default_gains(START))
    f, g = plant.free_qpos, plant.free_dof
    widths = (('p', 3), ('q', 4), ('v', 3), ('w', 3), ('a', 3), ('al', 3), ('tau', 6),
              ('rate', 6))
    out = {k: np.zeros((n, w)) for k, w in widths}
    with quiet_mujoco():
        for k in range(n):
            s = plant.read()
            tau = servo.update(ff.motor_positions[k], ff.motor_velocities[k], ff.motor_torques[k],
                               s.motor_positions, s.motor_velocities)
            plant.apply_motor_torques(tau)
            mujoco.mj_forward(plant.model, plant.data)
            d = plant.data
            R = quaternion_to_rotation(s.orientation)
            out['p'][k], out['q'][k], out['v'][k] = d.qpos[f:f + 3], s.orientation, d.qvel[g:g + 3]
            out['w'][k], out['a'][k] = R @ d.qvel[g + 3:g + 6], d.qacc[g:g + 3]
            out['al'][k], out['tau'][k] = R @ d.qacc[g + 3:g + 6], tau
            out['rate'][k] = d.qvel[plant.slide_dof]
            plant.advance(times[k + 1] - times[k])
    state = tuple(out[k][50:] for k in ('p', 'q', 'v', 'w', 'a', 'al'))
    tau = out['tau'][50:]
    model = PlatformModel(machine).inverse_dynamics(*state).motor_torques
    assert np.sqrt(np.mean((model - tau) ** 2) / np.mean(tau**2)) < 3e-4
    result = identify_states(START, state, tau, rates=out['rate'][50:], consistent=False)
    k = {result.names[i]: j for j, i in enumerate(result.base.independent)}
    assert abs(result.estimate[k['drive.b']] / 30.0 - 1.0) < 1e-3
    assert abs(result.estimate[k['drive.Fc']]) < 5e-3


def test_output_file_is_start_with_the_identified_values(frictional, files, tmp_path, capsys):
    from stewart_dynamics.identification.log import write_parameter_file

    report, _ = frictional
    out = write_parameter_file(tmp_path / 'id.yaml', files[1], report)
    text = out.read_text()
    assert text.startswith('# Identified by stewart-dynamics identify on ')
    assert 'validation:' in text.splitlines()[3]
    # The header says where each value comes from: identified, split by a rule, held, known.
    header = [line for line in text.splitlines() if line.startswith('#')]
    r = report.result
    found = next(h for h in header if h.startswith('# identified'))
    for k, label in enumerate(r.base.labels):
        assert (label in found) == bool(r.determined[k]), label
    assert any(h.startswith('# split by a rule') and 'piston.M' in h for h in header)
    assert any(h.startswith('# known, from START') for h in header)
    got = load_config(out).params.to_flat_dict()
    assert got == report.result.consistent.to_flat_dict()
    # Geometry and drive kinematics are START's.
    for key in ('geometry.base_anchors', 'actuator.screw_lead', 'actuator.zero_length'):
        assert got[key] == START.to_flat_dict()[key]


def test_names_in_any_order_and_empty_speeds(tmp_path):
    names = list(START.actuator_joint_names)
    rng = np.random.default_rng(0)
    theta = rng.normal(size=(8, 6))
    tau = rng.normal(size=(8, 6))
    types = {'/motors/joint_states': 'sensor_msgs/msg/JointState'}
    path = tmp_path / 'shuffled.mcap'
    with bags.BagWriter(path, types) as w:
        for k in range(8):
            perm = rng.permutation(6)
            s = 1_000_000_000 + k * 2_000_000
            w.write('/motors/joint_states', s, {
                'header': {'stamp': bags.time_dict(s), 'frame_id': ''},
                'name': [names[i] for i in perm], 'position': theta[k, perm].tolist(),
                'velocity': [], 'effort': tau[k, perm].tolist()})
    log = read_joint_log(path, START)
    assert log.velocities is None and log.rate == pytest.approx(500.0, rel=1e-12)
    np.testing.assert_array_equal(log.positions, theta)
    np.testing.assert_array_equal(log.efforts, tau)
    mid = held_to_midpoints(log)
    np.testing.assert_allclose(
        mid.positions[0], (-theta[0] + 9 * theta[1] + 9 * theta[2] - theta[3]) / 16, rtol=1e-15)
    np.testing.assert_array_equal(mid.efforts, tau[1:-2])


def test_poor_excitation_is_reported(files, tmp_path, capsys):
    d, start, _, _ = files
    poor = multisine_excitation(START, duration=6.0, rate=RATE, seed=1, dofs=(2,),
                                report_condition=False)
    log = tmp_path / 'poor.mcap'
    write_simulation_bag(log, simulate(as_setpoints(poor), START, FRICTIONAL,
                                       noise=SensorNoise(**NOISE, seed=9)))
    out = tmp_path / 'poor.yaml'
    assert main(['identify', str(log), '--params', str(start), '--output', str(out)]) == 0
    printed = capsys.readouterr().out
    assert 'POORLY EXCITED' in out.read_text()
    warnings = [line for line in printed.splitlines() if line.startswith('warning: ')]
    # Each fact once: one poor-excitation warning, with every reason and what to do.
    poor = [w for w in warnings if 'poor excitation' in w]
    assert len(poor) == 1, warnings
    assert sum('condition number' in w for w in warnings) <= 1, warnings
    assert poor[0].endswith('To fix it, record an excitation designed for the machine: '
                            'stewart-dynamics trajectory --profile excitation --optimize '
                            f'--params {start} --output BAG, run it on the machine and identify '
                            'from that log'), poor[0]
    report = identify_bag(log, start)
    r = report.result
    assert r.poorly_excited and r.named is not None
    for reason in r.excitation_warnings:
        assert reason in poor[0]
    # Each base parameter is named by one warning at most: the poor-excitation one (``named``),
    # its own standard-deviation warning or the list of those held at START.
    for k, label in enumerate(r.base.labels):
        word = re.compile(rf'(?<![\w.]){re.escape(label)}(?![\w.])')
        # (The written set's distance to the estimate is another fact: fit_warnings.)
        mine = [w for w in warnings
                if word.search(w) and w[len('warning: '):] not in r.fit_warnings]
        assert len(mine) <= 1, (label, mine)
        assert bool(r.named[k]) == bool(mine and mine[0] == poor[0]), (label, mine)
        if not r.determined[k]:
            assert mine and 'held at START' in mine[0], (label, mine)
    # The table's rel column and the warnings share one denominator: max(|estimate|, size).
    rows = {line[:52].strip(): line[52:].split() for line in r.table().splitlines()[1:-2]}
    assert r.table().splitlines()[-2] == ('rel: std / max(|estimate|, plausible size); dev: '
                                          '(consistent - estimate) / std')
    assert r.table().splitlines()[-1].startswith('pseudo-inertia margins')
    for k, label in enumerate(r.base.labels):
        if r.determined[k]:
            rel = 100 * r.std[k] / max(abs(r.estimate[k]), r.scale[k])
            assert rows[label][2] == f'{rel:.2f}%', (label, rows[label])
        else:
            assert rows[label][2] == 'START'
    for w in warnings:
        if ': standard deviation ' in w:
            label = w[len('warning: '):w.index(': standard deviation')]
            k = r.base.labels.index(label)
            shown = float(w.split(' is ')[1].split(' %')[0])
            assert shown == pytest.approx(float(rows[label][2][:-1]), rel=5e-3), w


def _bad_bag(path, stamps, names=None, values=None):
    names = list(START.actuator_joint_names) if names is None else names
    with bags.BagWriter(path, {'/motors/joint_states': 'sensor_msgs/msg/JointState'}) as w:
        for k, s in enumerate(stamps):
            v = [0.1 * k] * len(names) if values is None else values(k, len(names))
            w.write('/motors/joint_states', int(s), {
                'header': {'stamp': bags.time_dict(int(s)), 'frame_id': ''}, 'name': names,
                'position': v, 'velocity': v, 'effort': v})
    return path


@pytest.mark.parametrize('case, message', [
    ('missing_joint', "joint(s) ['motor_6'] missing"),
    ('nan', 'is not finite'),
    ('non_monotonic', 'stamps are not strictly increasing'),
    ('irregular', 'the rate is not fixed'),
    ('no_topic', 'neither /motors/joint_states nor /legs/joint_states'),
])
def test_bad_logs_exit_2(files, tmp_path, capsys, case, message):
    start = files[1]
    regular = 1_000_000_000 + 2_000_000 * np.arange(50)
    path = tmp_path / f'{case}.mcap'
    if case == 'missing_joint':
        _bad_bag(path, regular, names=list(START.actuator_joint_names)[:5])
    elif case == 'nan':
        _bad_bag(path, regular, values=lambda k, n: [float('nan') if k == 7 else 0.0] * n)
    elif case == 'non_monotonic':
        _bad_bag(path, np.r_[regular[:10], regular[9], regular[11:]])
    elif case == 'irregular':
        _bad_bag(path, np.r_[regular[:10], regular[10:] + 300_000])
    else:
        with bags.BagWriter(path, {'/other': 'sensor_msgs/msg/JointState'}) as w:
            w.write('/other', 1, {'header': {'stamp': bags.time_dict(1), 'frame_id': ''},
                                  'name': [], 'position': [], 'velocity': [], 'effort': []})
    out = tmp_path / 'out.yaml'
    assert main(['identify', str(path), '--params', str(start), '--output', str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith('stewart-dynamics identify: error: ') and message in err, err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_excitation_profile_stays_inside_the_files_limits(files, tmp_path, capsys):
    start = files[1]
    out = tmp_path / 'short.mcap'
    assert main(['trajectory', '--profile', 'excitation', '--duration', '10', '--rate', '100',
                 '--params', str(start), '--output', str(out)]) == 0
    printed = capsys.readouterr().out
    assert 'regressor condition number' in printed
    condition = float(printed.split('regressor condition number ')[1].split()[0])
    assert 1.0 < condition < 100.0
    config = load_config(start)
    setpoints = bags.read_setpoints(out)
    assert len(setpoints) == 1000
    lengths = PlatformModel(START).inverse_dynamics(*setpoints.model_inputs()).lengths
    assert lengths.min() >= config.limits.leg_length_min + 0.02 - 1e-12
    assert lengths.max() <= config.limits.leg_length_max - 0.02 + 1e-12


def test_leg_force_log_identifies_without_the_drive(files, tmp_path, capsys):
    """A load-cell log (Gamma measured at the stamp) of the model itself: no drive terms."""
    start = files[1]
    ex = multisine_excitation(START, duration=12.0, rate=RATE, seed=2, report_condition=False)
    out = PlatformModel(FRICTIONAL).inverse_dynamics(*ex.state())
    path = tmp_path / 'legs.mcap'
    names = list(START.joint_names)
    with bags.BagWriter(path, {'/legs/joint_states': 'sensor_msgs/msg/JointState'}) as w:
        for k in range(len(ex.time)):
            s = 1_000_000_000 + k * 2_000_000
            w.write('/legs/joint_states', s, {
                'header': {'stamp': bags.time_dict(s), 'frame_id': ''}, 'name': names[::-1],
                'position': out.lengths[k, ::-1].tolist(), 'velocity': [],
                'effort': out.forces[k, ::-1].tolist()})
    report = identify_bag(path, start, hold='sample')
    assert report.result.kind == 'leg_forces'
    assert not any(n.startswith('drive') for n in report.result.names)
    assert report.fit.rms < 1e-4  # the model's own forces, no noise: the derivative error only
    assert main(['identify', str(path), '--params', str(start), '--output',
                 str(tmp_path / 'legs.yaml'), '--effort-hold', 'sample', '--hac-bandwidth', '100',
                 '--low-speed-factor', '0']) == 0
    printed = capsys.readouterr().out
    assert 'RMS force residual on the log' in printed
    assert 'matched to the 51-sample window (sample)' in printed
    assert 'bandwidth 100.0 samples' in printed and 'standstill' not in printed


@pytest.mark.parametrize('option', [['--low-speed-factor', '-1'], ['--hac-bandwidth', '-5']])
def test_negative_fit_options_exit_2(files, tmp_path, capsys, option):
    start = files[1]
    path = _bad_bag(tmp_path / 'ok.mcap', 1_000_000_000 + 2_000_000 * np.arange(50))
    out = tmp_path / 'out.yaml'
    assert main(['identify', str(path), '--params', str(start), '--output', str(out),
                 *option]) == 2
    err = capsys.readouterr().err
    assert 'must be >= 0' in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_the_worked_example_files_are_this_start_and_machine():
    """The files docs/examples/identification_{start,machine}.yaml are START and FRICTIONAL."""
    for name, want in (('start', START), ('machine', FRICTIONAL)):
        got = load_config(ROOT / 'docs' / 'examples' / f'identification_{name}.yaml').params
        a, b = got.to_flat_dict(), want.to_flat_dict()
        assert a.keys() == b.keys()
        for key in a:
            if isinstance(b[key], str) or (isinstance(b[key], list) and b[key]
                                           and isinstance(b[key][0], str)):
                assert a[key] == b[key], key
            else:
                np.testing.assert_allclose(a[key], b[key], rtol=1e-12, atol=0, err_msg=key)
