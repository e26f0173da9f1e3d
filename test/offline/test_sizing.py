"""
The sizing report per leg and per motor; `stewart-dynamics replay --json --motor-feedforward`.

Every row of every table is checked against values computed here from the core's result of the
same setpoints, with plain Python maxima and sums over the rows (not the module's NumPy
reductions); the JSON form is parsed; the /motors/feedforward the replay writes is read back.
"""

import json
import math
from pathlib import Path
import warnings

from bag_messages import setpoint_messages, write_bag
import numpy as np
import pytest
from stewart_dynamics import bags, cli
from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.checks import OutputLimits
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.offline.sizing import (
    motor_sizing_report,
    motor_sizing_table,
    MotorSizing,
    sizing_json,
    sizing_report,
)
from stewart_dynamics.trajectories.paper import paper_trajectory

REPO = Path(__file__).resolve().parents[2]
PARAMS = REPO / 'config' / 'stewart_platform.yaml'
RATE, DURATION = 200.0, 1.0


@pytest.fixture(scope='module')
def config():
    return load_config(PARAMS)


@pytest.fixture(scope='module')
def result(config):
    return config.model.inverse_dynamics(*paper_trajectory(RATE, DURATION).model_inputs())


def expected_motor(result, limits, i):
    """Return the figures of motor i (0-based) from their definitions, plain Python over rows."""
    omega = result.motor_velocities[:, i].tolist()
    tau = result.motor_torques[:, i].tolist()
    cur = result.motor_currents[:, i].tolist()
    base = result.base_joint_angles[:, i].tolist()
    plat = result.platform_joint_angles[:, i].tolist()
    speed = max(abs(w) for w in omega)
    return {
        'motor': i + 1,
        'peak_torque': max(abs(t) for t in tau),
        'rms_torque': math.sqrt(sum(t * t for t in tau) / len(tau)),
        'peak_speed': speed,
        'peak_speed_rpm': speed / (2 * math.pi) * 60,
        'peak_current': max(abs(c) for c in cur),
        'peak_power': max(abs(t * w) for t, w in zip(tau, omega)),
        'base_angle_max': max(base),
        'platform_angle_max': max(plat),
        'base_margin': limits.base_max_angle - max(base),
        'platform_margin': limits.platform_max_angle - max(plat),
    }


def assert_motor_rows(rows, result, limits, names):
    assert [r['motor'] for r in rows] == [1, 2, 3, 4, 5, 6]
    assert [r['name'] for r in rows] == list(names)
    for i, row in enumerate(rows):
        for key, value in expected_motor(result, limits, i).items():
            assert row[key] == pytest.approx(value, rel=1e-12, abs=0), (i + 1, key)


def test_motor_sizing_rows_equal_their_definitions(result, config):
    limits = OutputLimits(0.6, 1.1, 100.0, 0.5, 0.9)  # margins from non-default limits too
    report = motor_sizing_report(
        result.motor_velocities,
        result.motor_torques,
        result.motor_currents,
        result.base_joint_angles,
        result.platform_joint_angles,
        limits,
        ['a', 'b', 'c', 'd', 'e', 'f'],
    )
    assert all(isinstance(r, MotorSizing) for r in report)
    assert_motor_rows([vars(r) for r in report], result, limits, 'abcdef')
    lines = motor_sizing_table(report)
    assert len(lines) == 7 and 'U margin [deg]' in lines[0]
    for i, line in enumerate(lines[1:]):
        cols = line.split()
        e = expected_motor(result, limits, i)
        assert int(cols[0]) == i + 1
        assert float(cols[3]) == pytest.approx(e['peak_speed_rpm'], abs=0.05)
        assert float(cols[6]) == pytest.approx(math.degrees(e['base_margin']), abs=0.005)
        assert float(cols[7]) == pytest.approx(math.degrees(e['platform_margin']), abs=0.005)


def test_a_negative_margin_beyond_a_limit_and_an_empty_run():
    omega = np.zeros((2, 6))
    base = np.full((2, 6), 0.3)
    base[1, 4] = 0.7
    report = motor_sizing_report(omega, omega, omega, base, base, OutputLimits(0.6, 1.1, 1.0, 0.5))
    assert report[4].base_margin == pytest.approx(0.5 - 0.7, abs=1e-15)
    assert report[0].base_margin == pytest.approx(0.2, abs=1e-15)
    assert report[0].platform_margin == pytest.approx(math.pi - 0.3, abs=1e-15)
    assert [r.name for r in report] == [f'motor_{i}' for i in range(1, 7)]
    assert motor_sizing_report(*(np.zeros((0, 6)),) * 5, OutputLimits(0.6, 1.1, 1.0)) == []


def test_replay_json_and_motor_feedforward(tmp_path, config, result, capsys):
    src = write_bag(
        tmp_path / 'in',
        bags.topic_map(topics.SETPOINT_PARTS),
        setpoint_messages(paper_trajectory(RATE, DURATION)),
    )
    out = tmp_path / 'out'
    argv = ['replay', str(src), '--params', str(PARAMS), '-o', str(out)]
    assert cli.main(argv + ['--json', '--motor-feedforward']) == 0
    doc = json.loads(capsys.readouterr().out)
    n = result.lengths.shape[0]
    assert doc['published'] == doc['setpoints'] == n and doc['counts'] == {}
    sizing = doc['sizing']
    assert sizing['joint_limits'] == {
        'base_max_angle': config.limits.base_max_angle,
        'platform_max_angle': config.limits.platform_max_angle,
    }
    assert_motor_rows(
        sizing['motors'], result, config.limits, config.params.actuator_joint_names
    )
    legs = sizing['legs']
    for i, row in enumerate(legs):
        f, rate = result.forces[:, i].tolist(), result.rates[:, i].tolist()
        assert row['leg'] == i + 1
        assert row['peak_force'] == pytest.approx(max(abs(x) for x in f), rel=1e-12)
        assert row['peak_power'] == pytest.approx(
            max(abs(x * v) for x, v in zip(f, rate)), rel=1e-12
        )
    assert sizing['units']['peak_speed_rpm'] == 'rpm'
    assert sizing['units']['peak_torque'] == 'N m'
    # /motors/feedforward, read back with rosbags: one per published setpoint, the model's values
    from rosbags.highlevel import AnyReader

    with warnings.catch_warnings():
        warnings.simplefilter('ignore', DeprecationWarning)
        with AnyReader([out]) as r:
            conns = [c for c in r.connections if c.topic == '/motors/feedforward']
            msgs = [r.deserialize(raw, c.msgtype) for c, _, raw in r.messages(connections=conns)]
    assert len(msgs) == n
    stamps = paper_trajectory(RATE, DURATION).stamps
    for k in (0, n // 2, n - 1):
        m = msgs[k]
        assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == int(stamps[k])
        assert list(m.name) == list(config.params.actuator_joint_names)
        np.testing.assert_allclose(m.position, result.motor_positions[k], rtol=1e-12, atol=0)
        np.testing.assert_allclose(m.velocity, result.motor_velocities[k], rtol=1e-12, atol=0)
        np.testing.assert_allclose(m.effort, result.motor_torques[k], rtol=1e-12, atol=0)
    # without the flag: no /motors/feedforward; the text form has the motor table
    assert cli.main(argv[:-1] + [str(tmp_path / 'plain')]) == 0
    text = capsys.readouterr().out
    assert 'U margin [deg]' in text and 'peak |F| [N]' in text
    with AnyReader([tmp_path / 'plain']) as r:
        assert '/motors/feedforward' not in {c.topic for c in r.connections}


def test_sizing_json_is_plain_data(result, config):
    legs = sizing_report(result.lengths, result.rates, result.forces)
    doc = sizing_json(legs, [], config.limits)
    assert json.loads(json.dumps(doc))['legs'][0]['leg'] == 1
