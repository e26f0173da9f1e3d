"""
The Stribeck column in the identification (issue 20): fitted when START has the term on.

A machine with Stribeck friction (``F_c`` 4 N, ``F_s`` 9 N, ``v_s`` 20 mm/s, ``v_c`` 2 mm/s, so
the rows slower than 10 mm/s are left out):
from the model's own exact states the excess ``F_s - F_c`` comes back to round-off; from the
MuJoCo plant in closed loop with the issue's sensor noise, the excess, ``b`` and ``F_c`` are
covered by their standard deviations and the written file predicts an unseen motion; the same
log identified with the term off in START gives a file that predicts it several times worse.
With the term off nothing changes: 23 columns and the numbers of before.
"""

import re

import identification_battery as battery
import numpy as np
import pytest

from stewart_dynamics import identification as ident
from stewart_dynamics import PlatformModel, PlatformParameters
from stewart_dynamics.cli import main
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.identification.excitation import multisine_excitation
from stewart_dynamics.identification.log import provenance_lines, write_parameters
from stewart_dynamics.model import regressor as rg
from stewart_dynamics.simulation.simulate import simulate, write_simulation_bag

STRIBECK = rg.STRIBECK_PARAMETER.name
#: The known drive constants of the Stribeck machine (START and truth share them).
KNOWN = {'actuator_coulomb_velocity': 0.002, 'actuator_stribeck_velocity': 0.02,
         'actuator_gear_ratio': 1.0, 'actuator_efficiency': 1.0}


def _machine():
    """Return the Stribeck machine of the battery's kind: START (term on, F_s = F_c) and truth."""
    ex = battery.machines()[0].start.replace(**KNOWN)
    start = ex.replace(actuator_static_friction=ex.actuator_coulomb_friction)
    truth = start.replace(platform_mass=4.2, platform_com=[0.02, -0.015, 0.03],
                          platform_inertia=[0.55, 0.3, 0.32], actuator_viscous_friction=30.0,
                          actuator_coulomb_friction=4.0, actuator_static_friction=9.0,
                          actuator_rotor_inertia=1.4e-4)
    return battery.Machine('direct, Stribeck F_s 9 N, v_s 20 mm/s', start, truth, 500.0)


MACHINE = _machine()


def _index(result, name):
    return [result.names[i] for i in result.base.independent].index(name)


def test_exact_states_give_the_stribeck_excess_to_round_off():
    """The model's own noise-free states and torques: 24 columns, F_s - F_c = 5 N to 1e-6."""
    trajectory = multisine_excitation(MACHINE.start, duration=10.0, rate=250.0, seed=1,
                                      report_condition=False)
    out = PlatformModel(MACHINE.truth, backend='numpy').inverse_dynamics(*trajectory.state())
    result = ident.identify_states(MACHINE.start, trajectory.state(), out.motor_torques,
                                   rates=out.rates)
    assert result.names == rg.parameter_names(stribeck=True)
    k = _index(result, STRIBECK)
    assert result.determined.all() and not result.poorly_excited
    assert result.estimate[k] == pytest.approx(5.0, rel=1e-6)
    truth_b = result.base.base_vector(rg.parameter_vector(MACHINE.truth, stribeck=True))
    assert np.all(np.abs(result.estimate - truth_b) < 1e-6 * result.scale)
    written = result.consistent
    assert written.actuator_static_friction == pytest.approx(9.0, rel=1e-6)
    assert written.actuator_coulomb_friction == pytest.approx(4.0, rel=1e-6)
    assert written.actuator_stribeck_velocity == 0.02  # START's known constant
    assert 'F_s = F_c + (F_s - F_c) = 9 N written' in result.table()
    lines = '\n'.join(provenance_lines(result))
    assert STRIBECK in lines and 'Stribeck speed (actuator.stribeck_velocity)' in lines


def _model_log_result(v_s):
    """Identify the model's own noise-free 12 s log (500 Hz) of the machine at v_s [m/s]."""
    start = MACHINE.start.replace(actuator_stribeck_velocity=v_s)
    truth = MACHINE.truth.replace(actuator_stribeck_velocity=v_s)
    trajectory = multisine_excitation(start, duration=12.0, rate=500.0, seed=1,
                                      report_condition=False)
    out = PlatformModel(truth, backend='numpy').inverse_dynamics(*trajectory.state())
    result = ident.identify_motor_log(start, 500.0, out.motor_positions, out.motor_torques,
                                      out.motor_velocities)
    return result, result.base.base_vector(rg.parameter_vector(truth, stribeck=True))


def test_the_model_log_gives_the_excess_through_the_matched_kernel():
    """
    Motor angles, speeds and torques of the model: the Stribeck column's matched mean is right.

    The Savitzky-Golay derivatives are the only error (1.1e-4 of the excess, measured); a
    column taken at the sample instead of through the kernel would leave the excess's torque
    unmatched at every reversal.
    """
    result, truth_b = _model_log_result(0.02)
    k, b, c = (_index(result, n) for n in (STRIBECK, 'drive.b', 'drive.Fc'))
    assert result.determined[k] and not result.poorly_excited
    assert result.estimate[k] == pytest.approx(truth_b[k], rel=1e-3)
    for i in (b, c):
        assert abs(result.estimate[i] - truth_b[i]) < 1e-5 * result.scale[i]
    assert result.fit_warnings == ()


def test_an_excess_the_rows_do_not_reach_is_held_at_start_and_named():
    """
    v_s 1 mm/s, below the 10 mm/s cut: the column is not determined, START's excess is written.

    It is named in its own warning (what to do: keep slow rows), not as a poor excitation.
    """
    result, truth_b = _model_log_result(0.001)
    assert STRIBECK not in [result.base.labels[k] for k in np.flatnonzero(result.determined)]
    assert not result.poorly_excited
    assert any(STRIBECK in w and '--low-speed-factor' in w for w in result.fit_warnings)
    c = result.consistent
    assert abs(c.actuator_static_friction - c.actuator_coulomb_friction) < 1e-6
    b = _index(result, 'drive.b')
    assert abs(result.estimate[b] - truth_b[b]) < 1e-5 * result.scale[b]


def test_with_the_term_off_nothing_changes():
    """
    START without the term: the 23 columns, and the estimate and std of before to 1e-9.

    The figures were computed with the pipeline before the Stribeck column existed
    (identify_states, noisy torques on exact states, seed 5).
    """
    start = PlatformParameters.default()
    truth = start.replace(platform_mass=3.9, platform_com=[0.01, -0.02, 0.04],
                          actuator_viscous_friction=35.0, actuator_coulomb_friction=8.0)
    trajectory = multisine_excitation(start, duration=10.0, rate=250.0, seed=1,
                                      report_condition=False)
    out = PlatformModel(truth, backend='numpy').inverse_dynamics(*trajectory.state())
    rng = np.random.default_rng(5)
    tau = out.motor_torques + rng.normal(0.0, 0.01, out.motor_torques.shape) * np.sqrt(
        np.mean(out.motor_torques**2, axis=0))
    result = ident.identify_states(start, trajectory.state(), tau, rates=out.rates)
    assert result.names == rg.parameter_names() and len(result.names) == 23
    assert STRIBECK not in result.base.labels
    before = [
        9.9173212646974154e+00, 3.6735299057695493e-02, -8.1848380137134982e-02,
        1.5742572818288889e-01, 6.5587513982280277e-01, 1.1350101753318889e-03,
        -5.7212752706604772e-03, 4.6085743015053060e-01, 3.9957682760972781e-03,
        7.2806987922765332e-01, 1.5318373736120822e-01, 6.5837027983803989e-02,
        1.1284403369076820e-01, 1.2866955583247844e-01, -2.6793881128717628e-01,
        1.4985920378663715e+00, 1.0500010862992006e-04, 3.5089566182950840e+01,
        7.9334204686870207e+00]
    std = [
        2.0039833264611753e-02, 2.6116400836991441e-03, 2.4170475763326598e-03,
        5.8780422398839348e-03, 7.1905920457087233e-03, 3.3184895037956636e-03,
        2.2857172614895722e-03, 6.5774749206501818e-03, 2.0307213907490092e-03,
        4.8536033897161263e-03, 2.4419402175034730e-02, 1.2770213381336909e-01,
        3.9533126435148842e-02, 3.8388101168614387e-02, 2.3388009077510197e-02,
        7.0620532966267924e-01, 1.5537368371034958e-08, 2.0986817852092668e-01,
        4.8364976429666542e-02]
    np.testing.assert_allclose(result.estimate, before, rtol=1e-9, atol=0.0)
    np.testing.assert_allclose(result.std, std, rtol=1e-9, atol=0.0)
    assert result.consistent.actuator_static_friction == 0.0
    assert 'Stribeck' not in result.table()
    assert 'Stribeck' not in '\n'.join(provenance_lines(result))


#: The plant log's length [s]: long enough for the bias of the fit without the column to stand
#: out of its standard deviations.
PLANT_SECONDS = 24.0


@pytest.fixture(scope='module')
def plant():
    """Identify the noisy closed-loop plant log with the term on and off in START."""
    log = battery.record(MACHINE, PLANT_SECONDS, noisy=True)
    off = battery.Machine('off', MACHINE.start.replace(actuator_static_friction=0.0),
                          MACHINE.truth, MACHINE.rate)
    return battery.identify(MACHINE, log), battery.identify(off, log)


def test_the_plant_log_gives_the_excess_within_its_std_and_predicts(plant):
    """The issue's noise: F_s - F_c, b and F_c within 3.5 sigma; the unseen-motion bounds."""
    on, _ = plant
    r = on.result
    for name in (STRIBECK, 'drive.b', 'drive.Fc'):
        k = _index(r, name)
        assert r.determined[k] and abs(on.z[k]) < 3.5, (name, r.estimate[k], r.std[k])
    assert np.nanmax(np.abs(on.z)) < 3.5, dict(zip(r.base.labels, np.round(on.z, 2)))
    assert on.torque_error < 0.015 and on.force_error < 0.03
    c = r.consistent
    assert c.actuator_static_friction - c.actuator_coulomb_friction >= 0.0
    assert c.actuator_stribeck_velocity == MACHINE.start.actuator_stribeck_velocity


def test_without_the_column_the_excess_biases_the_written_file(plant):
    """
    START with the term off, the same log: 23 columns, and a file that predicts worse.

    The excess at the slow rows kept is folded into b and F_c: the written file predicts the
    unseen motion's torques several times worse than with the column (0.16 % against 0.03 % on
    this log). On b and F_c alone the bias is 1 to 3 of their standard deviations with the
    issue's noise (docs/identification.md), too little to assert here.
    """
    on, off = plant
    assert len(off.result.names) == 23
    assert STRIBECK not in off.result.base.labels
    assert off.torque_error > 3.0 * on.torque_error, (off.torque_error, on.torque_error)


def test_the_identify_verb_prints_and_writes_the_static_friction(tmp_path, capsys):
    """
    ``identify`` on a plant bag: the table has the excess and the written F_s, the file too.

    A short noise-free log (8 s): what is checked is the verb's plumbing, not the coverage.
    """
    config = battery.ROOT / 'config' / 'stewart_platform.yaml'
    start = write_parameters(tmp_path / 'start.yaml', config, MACHINE.start)
    log = tmp_path / 'log.mcap'
    setpoints = battery._setpoints(battery.excitation(MACHINE, 8.0))
    write_simulation_bag(log, simulate(setpoints, MACHINE.start, MACHINE.truth))
    out = tmp_path / 'identified.yaml'
    assert main(['identify', str(log), '--params', str(start), '--output', str(out)]) == 0
    printed = capsys.readouterr().out
    assert re.search(r'^drive\.Fs-Fc\s+\S+\s+\S+\s+\S+%\s+0\s', printed, re.M), printed
    written = load_config(out).params
    excess = written.actuator_static_friction - written.actuator_coulomb_friction
    assert excess == pytest.approx(5.0, rel=0.05)
    assert f'F_s = F_c + (F_s - F_c) = {written.actuator_static_friction:.6g} N' in printed
    assert written.actuator_stribeck_velocity == MACHINE.start.actuator_stribeck_velocity
    header = [line for line in out.read_text().splitlines() if line.startswith('#')]
    assert any(h.startswith('# identified') and STRIBECK in h for h in header)
    assert any(h.startswith('# static friction: actuator.static_friction') for h in header)
    assert any(h.startswith('# known, from START') and 'stribeck_velocity' in h for h in header)
