"""``trajectory --home`` and the CSV import on a machine whose home is not the paper's."""

from pathlib import Path

import numpy as np
import pytest

from stewart_dynamics import cli
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.model.kinematics import bryan_quaternions
from stewart_dynamics.offline.replay import replay_bag
from stewart_dynamics.paths import default_params
from stewart_dynamics.trajectories.csv_setpoints import (
    derived_angular_velocity,
    read_csv_setpoints,
)
import yaml

#: A 0.45 m high hexapod: the paper's 0.78 m home is outside its stroke.
LOW = {'leg_length_limits': [0.4, 0.7], 'actuator.zero_length': 0.55}


def _low_machine(tmp_path: Path, home) -> Path:
    doc = yaml.safe_load(Path(default_params()).read_text())
    params = doc['/**/stewart_feedforward']['ros__parameters']
    params['leg_length_limits'] = LOW['leg_length_limits']
    params['actuator']['zero_length'] = LOW['actuator.zero_length']
    params['home'] = {'position': [0.0, 0.0, 0.45], 'orientation': list(home)}
    path = tmp_path / 'low.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


def _refused(summary) -> int:
    return summary.messages // 3 - summary.published


def test_trajectory_home_replays_without_refusals(tmp_path, capsys):
    params = _low_machine(tmp_path, [0.05, 0.0, 0.1])
    paper = tmp_path / 'paper.mcap'
    assert cli.main(['trajectory', '--duration', '1', '--rate', '200',
                     '--output', str(paper)]) == 0
    assert replay_bag(paper, params).published == 0  # the paper's home: all refused
    implied = tmp_path / 'implied.mcap'  # --params of another machine implies its home
    assert cli.main(['trajectory', '--params', str(params), '--duration', '1', '--rate', '200',
                     '--output', str(implied)]) == 0
    s = replay_bag(implied, params)
    assert s.published == 201 and _refused(s) == 0
    assert 0.4 < s.lengths.min() and s.lengths.max() < 0.7
    home = tmp_path / 'home.mcap'
    assert cli.main(['trajectory', '--params', str(params), '--duration', '1', '--rate', '200',
                     '--home', '--amplitude', '0.02', '0.02', '0.01',
                     '--output', str(home)]) == 0
    s = replay_bag(home, params)
    assert s.published == 201 and _refused(s) == 0
    assert s.lengths.min() > 0.4 and s.lengths.max() < 0.7


def test_excitation_moves_about_the_home_pose(tmp_path, capsys):
    params = _low_machine(tmp_path, [0.0, 0.0, 0.0])
    out = tmp_path / 'ex.mcap'
    assert cli.main(['trajectory', '--params', str(params), '--profile', 'excitation',
                     '--duration', '10', '--rate', '50', '--output', str(out)]) == 0
    s = replay_bag(out, params)
    assert s.published == 500 and _refused(s) == 0


def _circle_csv(path: Path, with_rates: bool, quaternion: bool) -> dict:
    t = np.linspace(0.0, 2.0, 401)
    w = np.pi  # [rad/s]
    pos = np.c_[0.01 * np.cos(w * t), 0.01 * np.sin(w * t), 0.45 + 0 * t]
    ang = np.c_[0.05 * np.sin(w * t), 0 * t, 0 * t]
    cols = {'t': t, 'x': pos[:, 0], 'y': pos[:, 1], 'z': pos[:, 2]}
    if quaternion:
        q = bryan_quaternions(*ang.T)
        cols.update(qx=q[:, 0], qy=q[:, 1], qz=q[:, 2], qw=q[:, 3])
    else:
        cols.update(alpha=ang[:, 0], beta=ang[:, 1], gamma=ang[:, 2])
    v = np.c_[-0.01 * w * np.sin(w * t), 0.01 * w * np.cos(w * t), 0 * t]
    om = np.c_[0.05 * w * np.cos(w * t), 0 * t, 0 * t]  # rotation about x only: omega = dalpha
    if with_rates:
        cols.update(vx=v[:, 0], vy=v[:, 1], vz=v[:, 2], wx=om[:, 0], wy=om[:, 1], wz=om[:, 2])
    names = list(cols)
    rows = [','.join(names)] + [
        ','.join(repr(float(cols[n][k])) for n in names) for k in range(len(t))
    ]
    path.write_text('\n'.join(rows) + '\n')
    return {'v': v, 'omega': om, 'a': -w * w * np.c_[pos[:, 0], pos[:, 1], 0 * t]}


@pytest.mark.parametrize('with_rates, quaternion', [(True, True), (False, False)])
def test_csv_import_given_or_derived(tmp_path, with_rates, quaternion):
    path = tmp_path / 'c.csv'
    exact = _circle_csv(path, with_rates, quaternion)
    b = read_csv_setpoints(path, 10**18, 'stewart_base')
    assert len(b) == 401 and b.stamps[1] - b.stamps[0] == 5_000_000
    inner = slice(2, -2)  # one-sided differences at the ends are first order
    tol = 1e-12 if with_rates else 2e-5 * np.pi
    np.testing.assert_allclose(b.linear_velocity[inner], exact['v'][inner], rtol=0, atol=tol)
    np.testing.assert_allclose(b.angular_velocity[inner], exact['omega'][inner], rtol=0,
                               atol=5 * tol)
    np.testing.assert_allclose(b.linear_acceleration[inner], exact['a'][inner], rtol=0,
                               atol=2e-3)


def test_csv_trajectory_replays_without_refusals(tmp_path, capsys):
    params = _low_machine(tmp_path, [0.0, 0.0, 0.0])
    path = tmp_path / 'c.csv'
    _circle_csv(path, False, False)
    out = tmp_path / 'csv.mcap'
    assert cli.main(['trajectory', '--params', str(params), '--csv', str(path),
                     '--output', str(out)]) == 0
    assert 'trajectory: 401 setpoints at 200 Hz over 2 s' in capsys.readouterr().out
    s = replay_bag(out, params)
    assert s.published == 401 and _refused(s) == 0
    config = load_config(params)
    assert config.params.home_position[2] == 0.45


def test_csv_errors_name_the_problem(tmp_path):
    path = tmp_path / 'bad.csv'
    path.write_text('t,x,y\n0,0,0\n1,0,0\n2,0,0\n')
    with pytest.raises(ValueError, match='missing column'):
        read_csv_setpoints(path, 0)
    path.write_text('t,x,y,z,alpha,beta,gamma\n0,0,0,0,0,0,0\n0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n')
    with pytest.raises(ValueError, match='strictly increasing'):
        read_csv_setpoints(path, 0)


def test_derived_angular_velocity_of_a_steady_spin():
    t = np.linspace(0, 1, 101)
    q = np.c_[0 * t, 0 * t, np.sin(0.5 * 2.0 * t), np.cos(0.5 * 2.0 * t)]  # 2 rad/s about z
    q[50:] *= -1.0  # a sign flip of the same rotations
    w = derived_angular_velocity(t, q)
    np.testing.assert_allclose(w, np.tile([0, 0, 2.0], (101, 1)), rtol=0, atol=1e-3)


def test_the_package_file_named_explicitly_gives_the_paper_stream(tmp_path):
    """--params config/stewart_platform.yaml is the default: the paper's pose, not the home."""
    a, b = tmp_path / 'a.mcap', tmp_path / 'b.mcap'
    assert cli.main(['trajectory', '--duration', '0.5', '--output', str(a)]) == 0
    assert cli.main(['trajectory', '--params', str(default_params()), '--duration', '0.5',
                     '--output', str(b)]) == 0
    from stewart_dynamics import bags

    np.testing.assert_array_equal(bags.read_setpoints(a).values, bags.read_setpoints(b).values)


def test_the_excitation_is_whole_periods_by_default(tmp_path, capsys):
    """Without --duration the excitation is 40 s: four periods, not the paper's 4 s."""
    out = tmp_path / 'ex.mcap'
    assert cli.main(['trajectory', '--profile', 'excitation', '--rate', '20',
                     '--output', str(out)]) == 0
    assert 'trajectory: 800 setpoints at 20 Hz over 40 s' in capsys.readouterr().out
