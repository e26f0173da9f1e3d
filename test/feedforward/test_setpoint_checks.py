"""Unit tests of the setpoint input/output checks (stewart_dynamics.feedforward.checks), no ROS."""

import math

import numpy as np
import pytest
from stewart_dynamics import PlatformModel, PlatformParameters
from stewart_dynamics.feedforward.checks import (
    check_input,
    input_rejections,
    output_rejections,
    OutputLimits,
    QUATERNION_NORM_TOL,
    StampOrder,
)
from stewart_dynamics.feedforward.reasons import (
    REJECT_BAD_QUATERNION,
    REJECT_CONDITIONING,
    REJECT_DUPLICATE_STAMP,
    REJECT_LEG_LENGTH_LIMITS,
    REJECT_NON_FINITE,
    REJECT_NON_FINITE_OUTPUT,
    REJECT_REASONS,
    REJECT_STAMP_BACKWARDS,
    REJECT_WRONG_FRAME,
    SetpointRejected,
)
from stewart_dynamics.feedforward.setpoints import LAYOUT, Setpoint, SetpointBatch
from stewart_dynamics.model.kinematics import angle_from_cosine
from stewart_dynamics.model.parameters import ParameterError

BASE = 'stewart_base'
VECTORS = [name for name, _ in LAYOUT]


def setpoint(frame_ids=(BASE, BASE, BASE), **vectors):
    """Return the home setpoint at rest, with some of its six vectors replaced."""
    v = {
        'position': np.array([0.0, 0.0, 0.78]),
        'orientation': np.array([0.0, 0.0, 0.0, 1.0]),
        'linear_velocity': np.zeros(3),
        'angular_velocity': np.zeros(3),
        'linear_acceleration': np.zeros(3),
        'angular_acceleration': np.zeros(3),
    }
    v.update(vectors)
    return Setpoint.from_vectors(1, frame_ids=frame_ids, **v)


@pytest.fixture(scope='module')
def model():
    return PlatformModel(PlatformParameters.default())


def reason_of(fn, *args):
    with pytest.raises(SetpointRejected) as exc:
        fn(*args)
    assert exc.value.reason in REJECT_REASONS
    return exc.value.reason


def check_output(lengths, rates, accelerations, forces, condition, limits):
    """Raise the rejection of one model result, as the pipeline would refuse it."""
    (rejection,) = output_rejections(
        np.atleast_2d(lengths),
        np.atleast_2d(rates),
        np.atleast_2d(accelerations),
        np.atleast_2d(forces),
        np.atleast_1d(condition),
        np.ones((1, 6)),  # joint angle cosines: every joint at 0
        np.ones((1, 6)),
        limits,
    )
    if rejection is not None:
        raise rejection


def test_valid_setpoint_passes_unchanged():
    sp = setpoint()
    out = check_input(sp, BASE)
    assert out == sp


def test_empty_frame_counts_as_base_frame_and_other_frames_are_refused():
    assert check_input(setpoint(frame_ids=('', BASE, '')), BASE).frame_ids == ('', BASE, '')
    assert (
        reason_of(check_input, setpoint(frame_ids=(BASE, 'world', BASE)), BASE)
        == REJECT_WRONG_FRAME
    )


@pytest.mark.parametrize('field', VECTORS)
@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_anywhere_is_refused(field, bad):
    v = setpoint().vector(field)
    v[0] = bad
    with pytest.raises(SetpointRejected) as exc:
        check_input(setpoint(**{field: v}), BASE)
    assert exc.value.reason == REJECT_NON_FINITE
    assert exc.value.detail.startswith(f'{field} [')


@pytest.mark.parametrize(
    'q',
    [
        [0, 0, 0, 0],
        [0, 0, 0, 1 + 2 * QUATERNION_NORM_TOL],
        [0, 0, 0, 1 - 2 * QUATERNION_NORM_TOL],
        [0, 0, 0.6, 0.6],
    ],
)
def test_bad_quaternion_refused(q):
    assert (
        reason_of(check_input, setpoint(orientation=np.array(q, float)), BASE)
        == REJECT_BAD_QUATERNION
    )


def test_near_unit_quaternion_is_normalised():
    q = np.array([0.1, 0.2, 0.3, 0.9])
    q = q / np.linalg.norm(q) * (1 + 0.5 * QUATERNION_NORM_TOL)
    out = check_input(setpoint(orientation=q), BASE).vector('orientation')
    assert abs(np.linalg.norm(out) - 1) < 1e-15
    np.testing.assert_allclose(out, q / np.linalg.norm(q), rtol=0, atol=1e-16)


def test_check_order_frame_first():
    sp = setpoint(frame_ids=('world',), position=np.array([math.nan, 0, 0]))
    assert reason_of(check_input, sp, BASE) == REJECT_WRONG_FRAME


def test_input_rejections_batch():
    sps = [
        setpoint(),
        setpoint(position=np.array([0.0, math.inf, 0.78])),
        setpoint(orientation=np.array([0.0, 0.0, 0.0, 2.0])),
        setpoint(frame_ids=('world',)),
        setpoint(orientation=np.array([0.0, 0.0, 0.0, 1.0005])),
    ]
    batch = SetpointBatch.from_setpoints(sps)
    values, out = input_rejections(batch.values, [s.frame_ids for s in sps], BASE)
    assert [r.reason if r else None for r in out] == [
        None,
        REJECT_NON_FINITE,
        REJECT_BAD_QUATERNION,
        REJECT_WRONG_FRAME,
        None,
    ]
    np.testing.assert_allclose(values[4, 3:7], [0, 0, 0, 1], rtol=0, atol=1e-15)
    assert values[2, 6] == 2.0  # refused rows are not normalised
    np.testing.assert_array_equal(batch.values[4, 3:7], [0, 0, 0, 1.0005])  # input untouched


LIMITS = OutputLimits(0.6, 1.1, 100.0)


def core(model, sp):
    return model.inverse_dynamics(*SetpointBatch.from_setpoints([sp]).model_inputs())


def test_output_checks(model):
    r = core(model, setpoint())
    args = (r.lengths[0], r.rates[0], r.accelerations[0], r.forces[0], float(r.condition[0]))
    check_output(*args, LIMITS)
    assert (
        reason_of(check_output, *args, OutputLimits(0.9, 1.1, 100.0)) == REJECT_LEG_LENGTH_LIMITS
    )
    assert (
        reason_of(check_output, *args, OutputLimits(0.6, 0.8, 100.0)) == REJECT_LEG_LENGTH_LIMITS
    )
    assert reason_of(check_output, *args, OutputLimits(0.6, 1.1, 1.0)) == REJECT_CONDITIONING
    forces = r.forces[0].copy()
    forces[3] = math.nan
    assert (
        reason_of(
            check_output,
            r.lengths[0],
            r.rates[0],
            r.accelerations[0],
            forces,
            float(r.condition[0]),
            LIMITS,
        )
        == REJECT_NON_FINITE_OUTPUT
    )
    assert (
        reason_of(
            check_output,
            r.lengths[0],
            r.rates[0],
            r.accelerations[0],
            r.forces[0],
            math.inf,
            LIMITS,
        )
        == REJECT_NON_FINITE_OUTPUT
    )


def test_output_rejections_batch_and_leg_named(model):
    z = np.zeros((3, 3))
    pos = np.array([[0, 0, 0.78], [0, 0, 1.3], [0, 0, 0.8]])
    q = np.tile([0.0, 0, 0, 1], (3, 1))
    r = model.inverse_dynamics(pos, q, z, z, z, z)
    out = output_rejections(
        r.lengths,
        r.rates,
        r.accelerations,
        r.forces,
        r.condition,
        r.base_joint_cosines,
        r.platform_joint_cosines,
        LIMITS,
    )
    assert out[0] is None and out[2] is None
    assert out[1].reason == REJECT_LEG_LENGTH_LIMITS and 'leg 1 ' in out[1].detail


def test_output_limits_from_parameters():
    lim = OutputLimits.from_parameters({'leg_length_limits': [1, 2], 'max_condition_number': 50})
    assert (lim.leg_length_min, lim.leg_length_max, lim.max_condition_number) == (1.0, 2.0, 50.0)
    assert OutputLimits.from_parameters({}).leg_length_min > 0
    for bad, name in [
        ({'leg_length_limits': [1.0]}, 'leg_length_limits'),
        ({'leg_length_limits': [1.0, 0.5]}, 'leg_length_limits'),
        ({'leg_length_limits': [0.0, 0.5]}, 'leg_length_limits'),
        ({'leg_length_limits': [0.5, math.nan]}, 'leg_length_limits'),
        ({'leg_length_limits': '0.5 1'}, 'leg_length_limits'),
        ({'max_condition_number': 0.5}, 'max_condition_number'),
        ({'max_condition_number': True}, 'max_condition_number'),
        ({'max_condition_number': math.inf}, 'max_condition_number'),
    ]:
        with pytest.raises(ParameterError) as exc:
            OutputLimits.from_parameters(bad)
        assert exc.value.parameter == name


def test_stamp_order():
    o = StampOrder()
    o.check(5)
    o.accept(5)
    assert reason_of(o.check, 5) == REJECT_DUPLICATE_STAMP
    assert reason_of(o.check, 4) == REJECT_STAMP_BACKWARDS
    o.check(6)
    o.reset()
    o.check(1)


def _random_batch(rng, n):
    """Return (values, frame ids, results) of ``n`` random setpoints, some of them bad."""
    values = np.tile([0.0, 0.0, 0.78, 0, 0, 0, 1.0] + [0.1] * 12, (n, 1))
    values[:, 3:7] += rng.normal(0, 3e-4, (n, 4))  # near unit: normalised
    frames = [(BASE, BASE, BASE) for _ in range(n)]
    lengths = rng.uniform(0.7, 1.0, (n, 6))
    rates, accelerations, forces = (rng.normal(0, 1, (n, 6)) for _ in range(3))
    condition = rng.uniform(1, 50, n)
    # joint angle cosines; the limits below are 0.8 and 1.1 rad
    base, platform = np.cos(rng.uniform(0, 0.7, (n, 6))), np.cos(rng.uniform(0, 1.0, (n, 6)))
    for k in range(n):
        case = rng.integers(0, 40)  # 7 bad cases in 40: small batches often pass
        if case == 0:
            values[k, rng.integers(0, 19)] = rng.choice([math.nan, math.inf, -math.inf])
        elif case == 1:
            values[k, 3:7] *= 1.01
        elif case == 2:
            frames[k] = (BASE, 'world', '')
        elif case == 3:
            lengths[k, rng.integers(0, 6)] = rng.choice([0.5, 1.2, math.nan, math.inf])
        elif case == 4:
            condition[k] = rng.choice([150.0, math.inf, math.nan, -math.inf])
        elif case == 5:
            (rates, accelerations, forces)[rng.integers(0, 3)][k, 0] = math.nan
        elif case == 6:
            (base, platform)[rng.integers(0, 2)][k, rng.integers(0, 6)] = rng.choice(
                [math.cos(0.9), math.cos(1.2), math.nan]
            )
    return values, frames, (lengths, rates, accelerations, forces, condition, base, platform)


def _as_list(rejections):
    return [None if r is None else (r.reason, r.detail) for r in rejections]


@pytest.mark.parametrize('n', [1, 2, 5, 8, 9])
def test_small_batches_decide_as_the_numpy_checks(monkeypatch, n):
    """The plain Python pass/fail of a small batch never changes a decision or a value."""
    from stewart_dynamics.feedforward import checks

    limits = OutputLimits(0.6, 1.1, 100.0, 0.8, 1.1)
    rng = np.random.default_rng(n)
    passed = failed = 0
    for _ in range(300):
        values, frames, results = _random_batch(rng, n)
        fast = input_rejections(values, frames, BASE), output_rejections(*results, limits)
        monkeypatch.setattr(checks, 'SMALL_BATCH', 0)  # the NumPy path only
        slow = input_rejections(values, frames, BASE), output_rejections(*results, limits)
        monkeypatch.undo()
        assert _as_list(fast[0][1]) == _as_list(slow[0][1])
        np.testing.assert_array_equal(fast[0][0], slow[0][0])
        assert _as_list(fast[1]) == _as_list(slow[1])
        every = not any(fast[0][1]) and not any(fast[1])
        passed, failed = passed + every, failed + (not every)
    assert passed > 20 and failed > 20  # both paths taken


def _pipeline_run(backend, changes, setpoints):
    """Run ``setpoints`` through a pipeline on the ``backend`` core with the node's ``changes``."""
    from joint_angles import node_values
    from stewart_dynamics.feedforward.config import FeedforwardConfig
    from stewart_dynamics.feedforward.pipeline import FeedforwardPipeline

    config = FeedforwardConfig.from_values(
        node_values(**changes), model_factory=lambda p: PlatformModel(p, backend=backend)
    )
    pipeline = FeedforwardPipeline(config)
    for sp in setpoints:
        pipeline.add_setpoint(sp)
    return pipeline.compute(), pipeline.take_refusals()


def _poses(n):
    from node_helpers import make_setpoint

    return [make_setpoint(1_000_000 * (k + 1), 0.7 * k) for k in range(n)]


def _tighter(cosines):
    """Return the angle limit [rad] whose cosine is 2 ulp above the smallest of ``cosines``."""
    c = float(cosines.min())
    return float(angle_from_cosine(math.nextafter(math.nextafter(c, 2.0), 2.0)))


@pytest.mark.parametrize('small', [True, False], ids=['small-batch', 'numpy-path'])
@pytest.mark.parametrize('backend', ['numba', 'numpy'])
def test_outputs_exactly_at_their_limits_pass_one_ulp_beyond_refuse(monkeypatch, backend, small):
    """
    Limits set to the core's own extreme lengths and joint angles: inside; just tighter: out.

    Tighter: one ulp of length, or the angle of a cosine 2 ulp larger (the joint limits compare
    cosines, which resolve an angle only to ``ulp(cos) / sin``). Per core backend and per check
    path (plain Python for a small batch, NumPy); the refusal names the extreme leg.
    """
    from stewart_dynamics.feedforward import checks

    if not small:
        monkeypatch.setattr(checks, 'SMALL_BATCH', 0)
    sps = _poses(3)
    out, refusals = _pipeline_run(backend, {}, sps)
    assert len(out) == 3 and refusals == []
    r = out.result
    lo, hi = float(r.lengths.min()), float(r.lengths.max())
    # the angles of the extreme cosines, as the refusals report them
    base = float(angle_from_cosine(r.base_joint_cosines.min()))
    platform = float(angle_from_cosine(r.platform_joint_cosines.min()))
    cond = float(r.condition.max())
    exact = {
        'leg_length_limits': [lo, hi],
        'joint_limits.base_max_angle': base,
        'joint_limits.platform_max_angle': platform,
        'max_condition_number': cond,
    }
    out, refusals = _pipeline_run(backend, exact, sps)
    assert len(out) == 3 and refusals == []
    tighter = [
        ('leg_length_limits', [math.nextafter(lo, 1.0), hi], r.lengths, np.argmin,
         REJECT_LEG_LENGTH_LIMITS, 'length'),
        ('leg_length_limits', [lo, math.nextafter(hi, 0.0)], r.lengths, np.argmax,
         REJECT_LEG_LENGTH_LIMITS, 'length'),
        ('joint_limits.base_max_angle', _tighter(r.base_joint_cosines), r.base_joint_cosines,
         np.argmin, 'joint_limit', 'base (U) joint angle'),
        ('joint_limits.platform_max_angle', _tighter(r.platform_joint_cosines),
         r.platform_joint_cosines, np.argmin, 'joint_limit', 'platform (S) joint angle'),
    ]
    out, refusals = _pipeline_run(
        backend, {**exact, 'max_condition_number': math.nextafter(cond, 0.0)}, sps)
    assert len(out) == 2 and [x.reason for x in refusals] == [REJECT_CONDITIONING]
    for name, value, field, arg, reason, what in tighter:
        out, refusals = _pipeline_run(backend, {**exact, name: value}, sps)
        k, leg = divmod(int(arg(field)), 6)
        kept = [s.stamp_ns for j, s in enumerate(sps) if j != k]
        assert out.stamps.tolist() == kept, name
        assert [x.reason for x in refusals] == [reason]
        assert f'leg {leg + 1} {what}' in refusals[0].detail, (name, refusals[0].detail)


@pytest.mark.parametrize('n', [1, 12], ids=['small-batch', 'numpy-path'])
def test_a_refusal_names_the_first_leg_beyond_its_limit(n):
    """Every leg beyond (the home pose, all legs alike): legs 1..6 in order, the first is named."""
    home = np.array([0.0, 0.0, 0.78])
    z, q = np.zeros((n, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    r = PlatformModel(PlatformParameters.default(), backend='numpy').inverse_dynamics(
        np.tile(home, (n, 1)), q, z, z, z, z)
    args = (r.lengths, r.rates, r.accelerations, r.forces, r.condition)
    lo = float(r.lengths.min())
    b = float(angle_from_cosine(r.base_joint_cosines.max()))
    p = float(angle_from_cosine(r.platform_joint_cosines.max()))
    cases = [
        (OutputLimits(0.5 * lo, 0.99 * lo, 100.0), 'leg 1 length'),
        (OutputLimits(1.01 * lo, 2.0 * lo, 100.0), 'leg 1 length'),
        (OutputLimits(0.5 * lo, 2.0 * lo, 100.0, 0.99 * b, math.pi), 'leg 1 base (U)'),
        (OutputLimits(0.5 * lo, 2.0 * lo, 100.0, math.pi, 0.99 * p), 'leg 1 platform (S)'),
    ]
    for limits, named in cases:
        out = output_rejections(*args, r.base_joint_cosines, r.platform_joint_cosines, limits)
        assert all(x is not None and x.detail.startswith(named) for x in out), (named, out[0])


def test_the_plain_python_pass_holds_exactly_at_the_limits():
    """The small-batch shortcut passes values at their limits (not only the NumPy fallback)."""
    from stewart_dynamics.feedforward import checks

    lengths = np.array([[0.6, 1.1, 0.8, 0.8, 0.8, 0.8]])
    base = np.full((1, 6), math.cos(0.3))  # joint cosines
    platform = np.full((1, 6), math.cos(0.4))
    base[0, 2], platform[0, 5] = math.cos(0.8), math.cos(1.1)
    z = np.zeros((1, 6))
    limits = OutputLimits(0.6, 1.1, 100.0, 0.8, 1.1)
    assert checks._all_outputs_pass(lengths, z, z, z, np.array([100.0]), base, platform, limits)
    assert not checks._all_outputs_pass(lengths, z, z, z, np.array([math.nextafter(100.0, 200)]),
                                        base, platform, limits)
    assert output_rejections(lengths, z, z, z, np.array([100.0]), base, platform, limits) == [None]


def test_a_leg_at_the_limit_is_not_named_the_one_beyond_is():
    """Platform angle of leg 2 exactly at the limit, leg 4 beyond: the refusal names leg 4."""
    lengths = np.full((1, 6), 0.8)
    z, one = np.zeros((1, 6)), np.ones((1, 6))
    platform = np.full((1, 6), math.cos(0.4))  # joint cosines
    platform[0, 1], platform[0, 3] = math.cos(1.1), math.cos(1.2)
    limits = OutputLimits(0.6, 1.1, 100.0, 0.8, 1.1)
    (r,) = output_rejections(lengths, z, z, z, np.array([1.0]), one, platform, limits)
    assert r.detail.startswith('leg 4 platform (S) joint angle 1.2 rad')
    lengths[0, 1], lengths[0, 4] = 1.1, 1.1 + 1e-9
    (r,) = output_rejections(lengths, z, z, z, np.array([1.0]), one, one, limits)
    assert r.detail.startswith('leg 5 length')
