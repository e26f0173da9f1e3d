"""
The identification's rules at their boundaries, each from its statement (no simulated log).

* rows near a standstill: a leg speed below ``factor v_c`` (strictly) marks the rows whose
  matched window reaches it (:func:`low_speed_rows`);
* rows across an efficiency-branch change: both sides of the change, and ``window`` rows beyond
  each (:func:`branch_change_rows`);
* a base parameter whose standard deviation exceeds ``DETERMINED_RATIO`` (10) plausible sizes is
  held at START, one within it is fitted;
* the plausible size of a link's inertia is at least that of a slender rod of the reference
  length about its centre, ``m l0^2 / 12``;
* a base parameter the log does not determine is "held at START" in the file's header only if
  the written value is START's within ``MOVED_FROM_START`` of its plausible size; else it is
  listed as moved by the rigid-body conditions, with both values, and so is a cylinder mass
  that is not START's.
"""

import numpy as np
import pytest

from stewart_dynamics.identification import estimation
from stewart_dynamics.identification.estimation import branch_change_rows, DETERMINED_RATIO
from stewart_dynamics.identification.matched import LOW_SPEED_FACTOR, low_speed_rows
from stewart_dynamics.model.parameters import PlatformParameters
from stewart_dynamics.model.regressor import parameter_scales, parameter_vector


def test_a_speed_exactly_at_the_boundary_is_not_slow():
    v_c = 0.002
    edge = LOW_SPEED_FACTOR * v_c
    rates = np.full((7, 6), 1.0)
    rates[3, 0] = edge  # exactly at the boundary: not slow
    rates[3, 1] = np.nextafter(edge, 0.0)  # one ulp below: slow
    rates[3, 2] = -np.nextafter(edge, 0.0)  # the sign does not matter
    got = low_speed_rows(rates, v_c, half_width=0)
    assert not got[:, 0].any()
    assert got[:, 1].tolist() == [False, False, False, True, False, False, False]
    assert got[:, 2].tolist() == got[:, 1].tolist()
    spread = low_speed_rows(rates, v_c, half_width=2)  # the window reaches it from 2 rows away
    assert spread[:, 1].tolist() == [False, True, True, True, True, True, False]
    assert not spread[:, 3:].any()


def test_both_sides_of_a_branch_change_are_left_out():
    drives = np.ones((9, 6), dtype=bool)
    drives[5:, 0] = False  # motor 1 changes branch between rows 4 and 5
    assert branch_change_rows(drives, 0)[:, 0].tolist() == [
        False, False, False, False, True, True, False, False, False]
    near = branch_change_rows(drives, 2)
    assert near[:, 0].tolist() == [False, False, True, True, True, True, True, True, False]
    assert not near[:, 1:].any()


def _two_parameter_fit(amplitude, ratio):
    """Fit y = x0 Y0 + x1 Y1 + noise with Y1 of ``amplitude``: return the fit (sizes 1)."""
    rng = np.random.default_rng(7)
    n = 1000
    Y = np.stack([rng.standard_normal((n, 6)), amplitude * rng.standard_normal((n, 6))], axis=-1)
    y = Y @ np.array([1.0, 1.0]) + rng.standard_normal((n, 6))
    Rc = estimation._compress(Y, y, np.ones((n, 6), dtype=bool))
    return estimation._weighted_fit(Rc, np.full(6, n), np.arange(2), np.zeros(2), np.ones(2),
                                    ratio, y_ms=1.0)


@pytest.mark.parametrize('std, determined', [(20.0, False), (5.0, True)])
def test_a_parameter_beyond_ten_plausible_sizes_is_held(std, determined):
    """Its standard deviation is about 1 / (a sqrt(6000)): 20 sizes is held, 5 sizes is fitted."""
    fit = _two_parameter_fit(1.0 / (std * np.sqrt(6000.0)), DETERMINED_RATIO)
    assert fit.free.tolist() == [True, determined]
    if determined:
        assert 2.5 < fit.std[1] < 10.0
    else:
        assert fit.estimate[1] == 0.0 and np.isnan(fit.std[1])  # START's value, no deviation


def test_the_inertia_size_of_a_link_is_a_slender_rod_at_least():
    p = PlatformParameters.default()
    tiny = p.replace(cylinder_inertia=[1e-12, 1e-12, 1e-12], piston_inertia=[1e-12, 1e-12, 1e-12])
    size = parameter_scales(tiny)
    phi = parameter_vector(tiny)
    l0 = tiny.piston_inertia_length_ref
    assert l0 > 0
    rod1 = tiny.cylinder_mass * l0**2 / 12.0
    rod2 = tiny.piston_mass * l0**2 / 12.0
    np.testing.assert_allclose(size[11:14], np.maximum(rod1, np.abs(phi[11:14]).max()), rtol=1e-12)
    np.testing.assert_allclose(size[16:19], np.maximum(rod2, np.abs(phi[16:19]).max()), rtol=1e-12)
    assert size[11] < tiny.cylinder_mass * l0**2 / 3.0  # not the rod about its end


def test_a_held_parameter_the_rigid_body_conditions_moved_is_not_called_held():
    """Held within 1e-3 plausible sizes: 'held at START'; moved beyond: listed with both values."""
    from types import SimpleNamespace

    from stewart_dynamics.identification.log import held_at_start, MOVED_FROM_START
    from stewart_dynamics.identification.log import provenance_lines

    start = PlatformParameters.default()
    base = SimpleNamespace(labels=('a', 'b', 'c'), rank=3, dependent=[])
    scale = np.array([1.0, 2.0, 4.0])
    written = np.array([5.0, 2.0 + 0.99 * MOVED_FROM_START * 2.0,
                        3.0 + 1.01 * MOVED_FROM_START * 4.0])
    result = SimpleNamespace(
        base=base, names=('a', 'b', 'c'), determined=np.array([True, False, False]),
        start=np.array([4.0, 2.0, 3.0]), scale=scale, consistent_base=written,
        estimate=np.array([5.0, 2.0, 3.0]), std=np.array([1.1, np.nan, np.nan]),
        consistent=start.replace(cylinder_mass=2.0 * start.cylinder_mass), fit_warnings=())
    held, moved = held_at_start(result)
    assert held == ['b'] and [m[0] for m in moved] == ['c']
    assert moved[0][1:] == (3.0, pytest.approx(3.0 + 1.01 * MOVED_FROM_START * 4.0))
    lines = provenance_lines(result, start)
    assert any(line.startswith('held at START') and line.endswith(': b') for line in lines)
    assert any('moved off START by the rigid-body conditions' in line and 'c (START 3' in line
               for line in lines)
    assert any(line.startswith('the cylinder mass') for line in lines)
    # 'a' is identified, its std 22 % of max(|estimate|, size): listed as poorly identified.
    assert any(line.startswith('of these, poorly') and 'a (22 %)' in line for line in lines)
    same = SimpleNamespace(**{**vars(result), 'consistent': start})
    assert not any(line.startswith('the cylinder mass') for line in provenance_lines(same, start))
    heavier = start.replace(cylinder_mass=3.1 * start.cylinder_mass)
    heavy = SimpleNamespace(**{**vars(result), 'consistent': heavier})
    assert any(line.startswith('WARNING: the cylinder mass') and 'gear ratio' in line
               for line in provenance_lines(heavy, start))


def test_legs_outside_starts_limits_are_warned_with_the_constants_to_check():
    """A log whose legs (START's drive kinematics) leave leg_length_limits names the constants."""
    from types import SimpleNamespace

    from stewart_dynamics.identification.log import _outside_leg_limits

    start = PlatformParameters.default()
    limits = SimpleNamespace(leg_length_min=0.6, leg_length_max=1.1)
    inside = SimpleNamespace(kind='leg_forces', positions=np.full((5, 6), 0.8))
    assert _outside_leg_limits(inside, start, limits) == ''
    legs = np.linspace(0.6, 1.1, 30).reshape(5, 6)
    at_limits = SimpleNamespace(kind='leg_forces', positions=legs)
    assert _outside_leg_limits(at_limits, start, limits) == ''
    beyond = SimpleNamespace(kind='leg_forces', positions=legs + np.where(legs == 1.1, 1e-4, 0))
    text = _outside_leg_limits(beyond, start, limits)
    assert '1.1 m' in text and 'zero_length' in text and 'gear_ratio' in text
    # A motor log: the legs come from the angles through START's drive (zero_length at angle 0).
    motors = SimpleNamespace(kind='motor_torques', positions=np.zeros((5, 6)))
    wrong = start.replace(actuator_zero_length=0.5)
    assert 'outside' in _outside_leg_limits(motors, wrong, limits)
    assert _outside_leg_limits(motors, start.replace(actuator_zero_length=0.8), limits) == ''
