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
