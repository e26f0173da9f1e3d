"""
Unit tests of the feedforward configuration and statistics (pure Python, no ROS).

FeedforwardConfig.from_values validates a whole parameter batch from the one table; the
statistics count what the pipeline reports and build the /diagnostics key/values.
"""

import array
import math

import numpy as np
import pytest
from stewart_dynamics.feedforward.checks import CHECK_PARAMETER_SPECS
from stewart_dynamics.feedforward.config import (
    ALL_PARAMETERS,
    FeedforwardConfig,
    NODE_PARAMETER_SPECS,
    parameter_table_markdown,
    PARAMETERS_BY_NAME,
    plain_value,
)
from stewart_dynamics.feedforward.reasons import DROP_REASONS, REJECT_REASONS
from stewart_dynamics.feedforward.statistics import (
    FeedforwardStatistics,
    LEVEL_OK,
    LEVEL_WARN,
)
from stewart_dynamics.model.parameters import (
    default_parameter_values,
    PARAMETER_SPECS,
    ParameterError,
)


class FakeModel:
    backend = 'fake'

    def __init__(self, params):
        self.params = params


def values(**changes):
    v = default_parameter_values()
    v.update({p.name: p.default for p in ALL_PARAMETERS if p.name not in v})
    v.update(changes)
    return v


def test_the_one_table():
    names = [p.name for p in ALL_PARAMETERS]
    assert len(names) == len(set(names)) == len(PARAMETERS_BY_NAME)
    assert ALL_PARAMETERS == PARAMETER_SPECS + CHECK_PARAMETER_SPECS + NODE_PARAMETER_SPECS
    for p in ALL_PARAMETERS:
        assert p.description.endswith('.'), p.name
        if p.kind in ('double', 'double_array', 'integer'):
            assert '[' in p.description, f'{p.name}: no unit in the description'
    assert PARAMETERS_BY_NAME['qos.setpoint_depth'].read_only
    read_only = {p.name for p in ALL_PARAMETERS if p.read_only}
    assert read_only == {'qos.setpoint_depth', 'commands.timeout'}


def test_defaults_make_a_config():
    cfg = FeedforwardConfig.from_values({}, model_factory=FakeModel)
    assert set(cfg.values) == set(PARAMETERS_BY_NAME)
    assert (cfg.sync_capacity, cfg.sync_timeout_ns, cfg.setpoint_qos_depth) == (
        1000,  # the synchroniser holds what the setpoint queues hold
        500_000_000,
        1000,
    )
    assert cfg.publish_joint_state and cfg.publish_effort_command
    assert (cfg.limits.leg_length_min, cfg.limits.leg_length_max) == (0.6, 1.1)


def test_the_model_is_reused_unless_a_core_parameter_changes():
    a = FeedforwardConfig.from_values(values(), model_factory=FakeModel)
    b = FeedforwardConfig.from_values(
        values(max_condition_number=50.0, **{'sync.queue_size': 7}), a, model_factory=FakeModel
    )
    assert b.model is a.model and b.limits.max_condition_number == 50.0 and b.sync_capacity == 7
    c = FeedforwardConfig.from_values(values(**{'piston.mass': 2}), b, model_factory=FakeModel)
    assert c.model is not b.model and c.params.piston_mass == 2.0
    assert c.sync_timeout_ns == int(0.5e9)
    assert c.values['piston.mass'] == 2 and c.values['sync.queue_size'] == 1000


@pytest.mark.parametrize(
    'name,value',
    [
        ('piston.mass', -1.0),
        ('gravity', [0.0, 0.0]),
        ('leg_length_limits', [2.0, 1.0]),
        ('max_condition_number', 0.5),
        ('sync.queue_size', 0),
        ('sync.queue_size', 2.0),
        ('sync.queue_size', True),
        ('sync.timeout', 0.0),
        ('sync.timeout', math.nan),
        ('sync.timeout', 3601.0),
        ('outputs.joint_state', 1),
        ('qos.setpoint_depth', 0),
        ('piston.mass', None),
        ('base_frame', 3),
    ],
)
def test_the_invalid_parameter_is_named(name, value):
    with pytest.raises(ParameterError) as exc:
        FeedforwardConfig.from_values(values(**{name: value}), model_factory=FakeModel)
    assert exc.value.parameter == name


def test_integers_for_doubles_and_rclpy_arrays():
    cfg = FeedforwardConfig.from_values(
        values(gravity=array.array('d', [0.0, 0.0, -9.8]), **{'sync.timeout': 1}),
        model_factory=FakeModel,
    )
    assert cfg.params.gravity.tolist() == [0.0, 0.0, -9.8]
    assert cfg.sync_timeout_ns == 10**9
    assert plain_value(np.array([1.0, 2.0])) == [1.0, 2.0]
    assert plain_value((1, 2)) == [1, 2] and plain_value('x') == 'x'


def test_parameter_table_markdown_lists_every_parameter():
    table = parameter_table_markdown().splitlines()
    assert len(table) == 2 + len(ALL_PARAMETERS)
    assert table[2 + list(PARAMETERS_BY_NAME).index('qos.setpoint_depth')].startswith(
        '| `qos.setpoint_depth` | integer (read-only) | 1000 | [1, 100000] |'
    )


def test_statistics_report():
    s = FeedforwardStatistics()
    level, message, kv = s.report(1.0, 0)
    d = dict(kv)
    assert (level, message) == (LEVEL_OK, 'ok, no setpoints')
    assert d['leg length min [m]'] == 'n/a' and d['setpoint rate [Hz]'] == '0.0'
    assert d['latency stamp to publish mean [ms]'] == 'n/a'
    assert all(f'rejected.{r}' in d for r in REJECT_REASONS)
    assert all(f'dropped.{r}' in d for r in DROP_REASONS)
    s.record_published(60_000, np.array([[0.8, 0.9], [0.7, 0.85]]), np.array([1.8, 2.5]))
    s.record_latency(1_000_000)
    s.record_latency(3_000_000)
    s.record_rejected('wrong_frame', "frame_id 'world'")
    s.record_dropped('timeout', 1, 'pose only')
    level, message, kv = s.report(2.0, 2)
    d = dict(kv)
    assert level == LEVEL_WARN
    assert message == '1 setpoint(s) rejected, 1 partial setpoint(s) dropped'
    assert d['setpoint rate [Hz]'] == '1.0' and d['published setpoints (total)'] == '2'
    assert d['compute time mean [ms]'] == '0.0300' and d['compute time max [ms]'] == '0.0300'
    assert d['latency stamp to publish mean [ms]'] == '2.000'
    assert d['latency stamp to publish max [ms]'] == '3.000'
    assert float(d['leg length min [m]']) == 0.7 and float(d['leg length max [m]']) == 0.9
    assert float(d['worst conditioning [-]']) == 2.5
    assert d['rejected.wrong_frame'] == '1' and d['dropped.timeout'] == '1'
    assert d['pending partial setpoints'] == '2'
    assert d['last error'] == 'dropped (timeout): pose only'
    level, message, kv = s.report(1.0, 0)  # a new window; totals stay
    assert (level, message) == (LEVEL_OK, 'ok, no setpoints')
    assert dict(kv)['rejected.wrong_frame'] == '1'
    assert dict(kv)['compute time max [ms]'] == 'n/a'


def test_statistics_count_parameter_changes_and_ignore_empty_batches():
    s = FeedforwardStatistics()
    s.record_published(1000, np.zeros((0, 6)), np.zeros(0))
    s.parameter_updates += 1
    s.parameter_refusals += 2
    d = dict(s.report(1.0, 0)[2])
    assert d['published setpoints (total)'] == '0'
    assert (d['parameter updates'], d['parameter refusals']) == ('1', '2')


@pytest.mark.parametrize('rows', [1, 8, 9, 200])  # the plain Python and the NumPy reductions
def test_statistics_window_of_joint_angles_and_motor_peaks(rows):
    rng = np.random.default_rng(rows)
    base, platform = rng.uniform(0, 1, (rows, 6)), rng.uniform(0, 1.5, (rows, 6))
    tau, omega = rng.normal(0, 0.05, (rows, 6)), rng.normal(0, 80, (rows, 6))
    s = FeedforwardStatistics()
    half = max(rows // 2, 1)
    for part in (slice(0, half), slice(half, rows)):  # two batches in one window
        s.record_published(
            1000,
            np.full((len(range(rows)[part]), 6), 0.8),
            np.ones(len(range(rows)[part])),
            np.cos(base[part]),
            np.cos(platform[part]),
            tau[part],
            omega[part],
        )
    d = dict(s.report(1.0, 0)[2])
    # the worst angle is the angle of the smallest cosine: acos(cos(x)) = x to ~1e-16 here
    b = math.acos(min(np.cos(base).ravel().tolist()))
    p = math.acos(min(np.cos(platform).ravel().tolist()))
    assert b == pytest.approx(base.max(), rel=1e-14)
    assert p == pytest.approx(platform.max(), rel=1e-14)
    t = max(abs(x) for x in tau.ravel().tolist())
    w = max(abs(x) for x in omega.ravel().tolist())
    assert d['worst base joint angle [rad]'] == f'{b:.6g}'
    assert d['worst base joint angle [deg]'] == f'{math.degrees(b):.6g}'
    assert d['worst platform joint angle [rad]'] == f'{p:.6g}'
    assert d['worst platform joint angle [deg]'] == f'{math.degrees(p):.6g}'
    assert d['peak motor torque [N m]'] == f'{t:.6g}'
    assert d['peak motor speed [rad/s]'] == f'{w:.6g}'
    assert d['peak motor speed [rpm]'] == f'{w * 60 / (2 * math.pi):.6g}'
    d = dict(s.report(1.0, 0)[2])  # a new window without setpoints
    assert d['worst base joint angle [rad]'] == d['peak motor speed [rpm]'] == 'n/a'


def test_a_typo_in_the_file_is_warned_about_once_and_ignored(tmp_path, caplog):
    """``platfrom:`` for ``platform:``: the tools say so, as the node does, and use the default."""
    import logging

    from stewart_dynamics.feedforward.param_file import load_config
    from stewart_dynamics.paths import default_params

    text = default_params().read_text()
    assert '\n    platform:\n' in text
    typo = tmp_path / 'typo.yaml'
    typo.write_text(text.replace('\n    platform:\n', '\n    platfrom:\n'))
    with caplog.at_level(logging.WARNING, logger='stewart_dynamics'):
        config = load_config(typo)
    warned = [r.getMessage() for r in caplog.records if r.name == 'stewart_dynamics']
    assert len(warned) == 1 and 'platfrom.mass' in warned[0] and str(typo) in warned[0]
    assert config.params.platform_mass == load_config(default_params()).params.platform_mass
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger='stewart_dynamics'):
        load_config(default_params())
    assert [r for r in caplog.records if r.name == 'stewart_dynamics'] == []
