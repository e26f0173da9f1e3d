"""Node logic without DDS: parameter table and descriptors, build_config, statistics, conversions."""

import math
from pathlib import Path

import numpy as np
import pytest

from stewart_dynamics.ros import messages as conversions
from stewart_dynamics.ros.node import (
    ALL_PARAMETERS,
    FeedforwardStatistics,
    build_config,
    parameter_table_markdown,
)
from stewart_dynamics.core.parameters import (
    PARAMETER_SPECS,
    ParameterError,
    default_parameter_values,
)
from stewart_dynamics.feedforward.checks import REJECT_MALFORMED, REJECT_REASONS, SetpointRejected

from node_helpers import make_setpoint

DOCS = Path(__file__).resolve().parents[1] / 'docs' / 'node.md'


def test_docs_parameter_table_matches_descriptors():
    text = DOCS.read_text()
    begin = text.index('<!-- parameters:begin')
    begin = text.index('\n', begin) + 1
    end = text.index('<!-- parameters:end -->')
    assert text[begin:end] == parameter_table_markdown(), (
        'docs/node.md is out of date: regenerate the table with '
        'stewart_dynamics.ros.node.parameter_table_markdown()'
    )


def test_every_core_parameter_is_declared_with_units():
    names = [p.name for p in ALL_PARAMETERS]
    assert len(names) == len(set(names))
    assert {s.name for s in PARAMETER_SPECS} <= set(names)
    for p in ALL_PARAMETERS:
        d = p.descriptor()
        assert d.description == p.description and d.description
        assert d.dynamic_typing
        if p.kind in ('double', 'double_array', 'integer'):
            assert '[' in p.description, f'{p.name}: no unit in the description'
        if p.kind == 'double' and (p.min_value is not None or p.max_value is not None):
            assert len(d.floating_point_range) == 1
        if p.kind == 'integer' and p.min_value is not None:
            assert len(d.integer_range) == 1 and d.integer_range[0].from_value == p.min_value
        if p.length:
            assert f'exactly {p.length} elements' in d.additional_constraints


class FakeModel:
    backend = 'fake'

    def __init__(self, params):
        self.params = params


def values(**changes):
    v = default_parameter_values()
    v.update({p.name: p.default for p in ALL_PARAMETERS if p.name not in v})
    v.update(changes)
    return v


def test_build_config_reuses_model_unless_core_changes():
    a = build_config(values(), model_factory=FakeModel)
    b = build_config(
        values(max_condition_number=50.0, **{'sync.queue_size': 7}), a, model_factory=FakeModel
    )
    assert b.model is a.model and b.limits.max_condition_number == 50.0 and b.sync_capacity == 7
    c = build_config(values(**{'piston.mass': 2}), b, model_factory=FakeModel)
    assert c.model is not b.model and c.params.piston_mass == 2.0
    assert c.sync_timeout_ns == int(0.5e9)


@pytest.mark.parametrize(
    'name,value',
    [
        ('piston.mass', -1.0),
        ('gravity', [0.0, 0.0]),
        ('leg_length_limits', [2.0, 1.0]),
        ('sync.queue_size', 0),
        ('sync.queue_size', 2.0),
        ('sync.timeout', 0.0),
        ('sync.timeout', math.nan),
        ('outputs.joint_state', 1),
        ('qos.setpoint_depth', 0),
        ('piston.mass', None),
    ],
)
def test_build_config_names_the_invalid_parameter(name, value):
    with pytest.raises(ParameterError) as exc:
        build_config(values(**{name: value}), model_factory=FakeModel)
    assert exc.value.parameter == name


def test_build_config_accepts_array_array_values():
    import array

    cfg = build_config(values(gravity=array.array('d', [0.0, 0.0, -9.8])), model_factory=FakeModel)
    assert cfg.params.gravity.tolist() == [0.0, 0.0, -9.8]


def test_statistics_report():
    s = FeedforwardStatistics()
    level, message, kv = s.report(1.0, 0)
    d = dict(kv)
    assert (
        level == b'\x00' and d['leg length min [m]'] == 'n/a' and d['setpoint rate [Hz]'] == '0.0'
    )
    assert all(f'rejected.{r}' in d for r in REJECT_REASONS)
    s.record_published(20_000, 1_000_000, np.array([0.8, 0.9]), 1.8)
    s.record_published(40_000, 3_000_000, np.array([0.7, 0.85]), 2.5)
    s.record_rejected('wrong_frame', "frame_id 'world'")
    s.record_dropped('timeout', 1, 'pose only')
    level, message, kv = s.report(1.0, 2)
    d = dict(kv)
    assert level == b'\x01'
    assert d['setpoint rate [Hz]'] == '2.0' and d['compute time mean [ms]'] == '0.0300'
    assert (
        d['compute time max [ms]'] == '0.0400'
        and d['latency stamp to publish max [ms]'] == '3.000'
    )
    assert float(d['leg length min [m]']) == 0.7 and float(d['leg length max [m]']) == 0.9
    assert float(d['worst conditioning [-]']) == 2.5
    assert d['rejected.wrong_frame'] == '1' and d['dropped.timeout'] == '1'
    assert d['pending partial setpoints'] == '2' and 'timeout' in d['last error']
    level, _, kv = s.report(1.0, 0)  # a new window
    assert level == b'\x00' and dict(kv)['rejected.wrong_frame'] == '1'


def test_stamp_conversions():
    for ns in (0, 1, 999_999_999, 1_000_000_000, 1_700_000_000_123_456_789):
        assert conversions.stamp_to_ns(conversions.ns_to_stamp(ns)) == ns
    for ns in (-1_500_000_000, -1, 0, 2_500_000_000):
        assert conversions.duration_to_ns(conversions.ns_to_duration(ns)) == ns


def test_message_roundtrip():
    sp = make_setpoint(1_700_000_000_000_000_123, 0.5)
    pose, twist, accel = conversions.setpoint_messages(sp, 'stewart_base')
    back = conversions.setpoint_from_messages(pose, twist, accel)
    assert back.stamp_ns == sp.stamp_ns and back.frame_ids == ('stewart_base',) * 3
    for name in sp.VECTORS:
        np.testing.assert_array_equal(getattr(back, name), getattr(sp, name))


def test_trajectory_roundtrip_and_malformed_point():
    start = 10 * 10**9
    sps = [make_setpoint(start + k * 10**7, k) for k in range(3)]
    msg = conversions.trajectory_message(sps, 'stewart_base', start)
    msg.points[1].accelerations = []
    out = conversions.setpoints_from_trajectory(msg, start)
    assert [s for s, _ in out] == [sp.stamp_ns for sp in sps]
    assert isinstance(out[1][1], SetpointRejected) and out[1][1].reason == REJECT_MALFORMED
    for k in (0, 2):
        np.testing.assert_array_equal(out[k][1].position, sps[k].position)
        np.testing.assert_array_equal(out[k][1].angular_acceleration, sps[k].angular_acceleration)
    assert conversions.setpoints_from_trajectory(msg, start + 5)[0][0] == start + 5


def test_output_messages():
    f = np.arange(6.0) - 2.5
    js = conversions.joint_state(
        42, 'stewart_base', [f'leg_{i}' for i in range(1, 7)], f + 1, f * 2, f
    )
    assert conversions.stamp_to_ns(js.header.stamp) == 42 and js.header.frame_id == 'stewart_base'
    assert list(js.effort) == f.tolist() and list(js.position) == (f + 1).tolist()
    ec = conversions.effort_command(f)
    assert list(ec.data) == f.tolist() and ec.layout.dim[0].size == 6
    arr = conversions.diagnostic_array(5, [('n', b'\x01', 'm', 'hw', [('k', 1)])])
    assert arr.status[0].level == b'\x01' and arr.status[0].values[0].value == '1'
