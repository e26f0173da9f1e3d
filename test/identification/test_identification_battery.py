"""
The identification on machines it was not tuned to (issue 20): the battery, short and noisy.

Machines of ``test/support/identification_battery.py`` (geared 3:1 with sharp Coulomb friction
and rotor and screw inertia; geared 2:1 with efficiency 0.9 at 250 Hz; efficiency 0.85 at
1 kHz), the MuJoCo plant in closed loop, the
issue's sensor noise (encoder 5e-5 rad, speed 0.2 rad/s, torque 1 % of the RMS torque). The logs
are 12 s here to keep the suite's time; the full 40 s battery, noise-free and noisy, is
``benchmarks/bench_identification_battery.py`` (figures in docs/identification.md).
"""

import identification_battery as battery
import numpy as np
import pytest

from stewart_dynamics.model import regressor
from stewart_dynamics.simulation.plant import PlantOptions

#: Three of the battery's four machines: the geared one, the lossy 250 Hz and the lossy 1 kHz.
MACHINES = [battery.machines()[k] for k in (1, 2, 3)]


@pytest.fixture(scope='session', params=MACHINES, ids=lambda m: m.name)
def outcome(request):
    """Identify each machine once from a noisy 12 s log; predict the unseen motion."""
    machine = request.param
    return machine, battery.identify(machine, battery.record(machine, 12.0, noisy=True))


def test_the_written_file_predicts_an_unseen_motion(outcome):
    """The issue's bounds: motor torques within 1.5 % RMS, leg forces within 3 %."""
    _, o = outcome
    assert o.torque_error < 0.015
    assert o.force_error < 0.03


def test_every_determined_base_parameter_is_covered(outcome):
    """
    Each |z| = |estimate - truth| / std below 3.5, two thirds within 1.5 sigma.

    For 19 Gaussian z-scores, P(max |z| > 3.5) is 0.9 %; 3.5 bounds the largest of them
    rather than a single one. The efficiency below 1 is held to the same bounds: the plant
    follows the model's efficiency law (docs/simulation.md); with the screw-friction plant's
    back-drive law (1 % from the model's) the mass group and the friction came out 5 to 15 sigma
    off (docs/identification.md, the battery).
    """
    _, o = outcome
    z = np.abs(o.z[np.isfinite(o.z)])
    assert z.size >= 17
    assert z.max() < 3.5, dict(zip(o.result.base.labels, np.round(o.z, 2)))
    assert np.mean(z < 1.5) >= 2.0 / 3.0


def test_no_written_value_leaves_its_estimate_unnamed(outcome):
    """Every base parameter written more than 3 sigma from its estimate is named in a warning."""
    _, o = outcome
    r = o.result
    far = [r.base.labels[k] for k in np.flatnonzero(np.abs(r.consistent_deviation) > 3.0)]
    text = ' '.join(r.fit_warnings)
    for label in far:
        assert label in text
    margins = r.consistent_margins
    assert all(v > 0 for v in margins.values())
    assert r.consistent.warnings == ()


@pytest.fixture(scope='module', params=[0, 1], ids=['A', 'B'])
def noise_free(request):
    """
    Machines A and B (efficiency 1, 500 Hz), each identified once from a noise-free 12 s log.

    The plant steps at 0.25 ms: at 1 ms the S joints' soft closure (time constant 2 ms) puts
    the leg parameters 4 to 5 sigma off once the pipeline's own departures are gone.
    """
    machine = battery.machines()[request.param]
    log = battery.record(machine, 12.0, noisy=False, options=PlantOptions(max_timestep=2.5e-4))
    return machine, battery.identify(machine, log)


def test_noise_free_every_determined_base_parameter_holds_its_truth(noise_free):
    """
    Noise-free 12 s logs: every determined base parameter within 3 sigma (issue 20).

    The departures that broke it (``b`` 4.7 sigma, then the leg parameters 4 to 8 sigma) were
    the kinked rate, the drive's inertia column through the platform states and the plant's
    soft S joints at 1 ms. The residual left is deterministic (the rigid-body coefficient within
    the window), so on 40 s logs |z| is above 3 again (docs/identification.md).
    """
    _, o = noise_free
    z = np.abs(o.z[np.isfinite(o.z)])
    assert z.size >= 17
    assert z.max() < 3.0, dict(zip(o.result.base.labels, np.round(o.z, 2)))


def test_noise_free_friction_holds_its_truth(noise_free):
    """
    Noise-free, viscous and Coulomb friction within 3 sigma and ``b`` within 1e-5 of its truth.

    The held torque kinks the rate at every stamp; the viscous column's kernel mean from the
    rates alone missed dt / 12 of each acceleration jump, and ``b`` came out 4.7 sigma low
    (docs/identification.md, the battery).
    """
    machine, o = noise_free
    labels = list(o.result.base.labels)
    for name in ('drive.b', 'drive.Fc'):
        assert abs(o.z[labels.index(name)]) < 3.0, (name, o.z[labels.index(name)])
    b = o.result.estimate[labels.index('drive.b')]
    assert b == pytest.approx(machine.truth.actuator_viscous_friction, rel=1e-5)


def test_noise_free_residual_is_the_rigid_body_window_only(noise_free):
    """
    Noise-free, the fit's residual below 1e-6 of the torque, each error below 5e-4 of its size.

    The drive's inertia column takes the SG second derivative of the lengths, exactly the
    matched mean of the legs' accelerations; through the platform's states it carried the
    variation of the legs' directions within the window times the reflected inertia (a residual
    of 1.2e-5, errors up to 4.6e-3 of a plausible size, docs/identification.md).
    """
    machine, o = noise_free
    r = o.result
    assert r.relative_rms.max() < 1e-6
    truth = r.base.base_vector(regressor.parameter_vector(machine.truth))
    size = regressor.parameter_scales(machine.start, True)[r.base.independent]
    k = r.determined
    assert np.max(np.abs(r.estimate[k] - truth[k]) / size[k]) < 5e-4
