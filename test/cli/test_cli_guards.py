"""
Outputs that would destroy a user's data: ``simulate``, ``identify``, ``trajectory`` refuse them.

Each refusal is one line on stderr, exit 2, and leaves every file as it was (compared by digest):
an output that is an input (the setpoint bag, a parameter file, a log), inside one or containing
one (``check_output_path``, the rule of ``replay``/``play``/``plot``); ``identify`` also refuses
an existing directory; ``trajectory`` writes its default output (the package's own bag) only for
the default stream and otherwise requires ``--output``. The trajectory help states the setpoint
count of each profile, checked against what the verb writes.
"""

import hashlib
import os
from pathlib import Path
import shutil

from bag_messages import setpoint_messages, write_bag
import numpy as np
import pytest

from stewart_dynamics import bags, cli
from stewart_dynamics.cli import trajectory as trajectory_cli
from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.identification.log import write_parameters
from stewart_dynamics.paths import check_output_path, default_file, default_params, OutputPathError
from stewart_dynamics.trajectories.paper import paper_trajectory

REFUSED = 'refused (input untouched)'


def run(*argv):
    return cli.main([str(a) for a in argv])


def digest(path: Path) -> str:
    """Return a digest of the file ``path`` or of every file under the directory ``path``."""
    h = hashlib.sha256()
    files = [path] if path.is_file() else sorted(p for p in path.rglob('*') if p.is_file())
    for f in files:
        h.update(str(f.relative_to(path.parent)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def refused(capsys, verb, argv, text=REFUSED):
    """Run ``verb argv``; assert exit 2 and one line on stderr holding ``text``."""
    capsys.readouterr()
    assert run(verb, *argv) == 2, argv
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f'stewart-dynamics {verb}: error: ') and text in err, err


@pytest.fixture
def setup(tmp_path):
    """Return a setpoint bag directory under ``bags/`` and two copies of the parameter file."""
    (tmp_path / 'bags').mkdir()
    bag = write_bag(
        tmp_path / 'bags' / 'exc4',
        bags.topic_map(topics.SETPOINT_PARTS),
        setpoint_messages(paper_trajectory(1000.0, 0.3)),
    )
    params = tmp_path / 'model.yaml'
    plant = tmp_path / 'plant.yaml'
    shutil.copy(default_params(), params)
    shutil.copy(default_params(), plant)
    assert '#' in params.read_text()  # comments that a rewrite would lose
    return bag, params, plant


def test_simulate_refuses_an_output_that_is_an_input(setup, tmp_path, capsys):
    bag, params, plant = setup
    paths = (bag, params, plant)
    before = [digest(p) for p in paths]
    common = ['--params', params, '--plant', plant, '--output']
    for out in (bag, bag / 'log', bag / 'exc4_0.mcap', tmp_path / 'bags', params, plant):
        refused(capsys, 'simulate', [bag, *common, out])
        assert [digest(p) for p in paths] == before, out
    assert sorted(os.listdir(tmp_path / 'bags')) == ['exc4']  # no temporary left behind
    # the model file alone (no --plant) is an input too
    refused(capsys, 'simulate', [bag, '--params', params, '--output', params])
    assert [digest(p) for p in paths] == before


@pytest.fixture
def log(tmp_path):
    """Return a regular motor log, a rosbag2 directory (the refusals come before reading it)."""
    names = list(load_config(default_params()).params.actuator_joint_names)
    path = tmp_path / 'log'
    with bags.BagWriter(path, {'/motors/joint_states': 'sensor_msgs/msg/JointState'}) as w:
        for k in range(50):
            s = 1_000_000_000 + 2_000_000 * k
            v = [0.1 * k] * 6
            w.write('/motors/joint_states', s, {
                'header': {'stamp': bags.time_dict(s), 'frame_id': ''}, 'name': names,
                'position': v, 'velocity': v, 'effort': v})
    return path


def test_identify_refuses_an_output_that_is_an_input_or_a_directory(
    setup, log, tmp_path, capsys
):
    _, start, validate = setup
    other = tmp_path / 'other_log'
    shutil.copytree(log, other)
    paths = (start, log, other)
    before = [digest(p) for p in paths]
    argv = [log, '--params', start, '--validate', other, '--output']
    for out in (start, log, log / 'x.yaml', tmp_path, other, other / 'metadata.yaml'):
        refused(capsys, 'identify', [*argv, out])
        assert [digest(p) for p in paths] == before, out
    existing = tmp_path / 'results'
    existing.mkdir()
    (existing / 'keep.txt').write_text('data')
    refused(capsys, 'identify', [*argv, existing], 'is an existing directory')
    assert (existing / 'keep.txt').read_text() == 'data'
    assert sorted(os.listdir(existing)) == ['keep.txt']
    # the library writer refuses a directory too, instead of failing in os.replace
    params = load_config(start).params
    with pytest.raises(OutputPathError, match='existing directory'):
        write_parameters(existing, start, params)
    assert sorted(os.listdir(existing)) == ['keep.txt']
    assert [digest(p) for p in paths] == before


@pytest.mark.parametrize('argv, changed', [
    (['--profile', 'excitation', '--duration', '2'], '--profile, --duration'),
    (['--rate', '500'], '--rate'),
    (['--message', 'trajectory'], '--message'),
    (['--frame-id', 'world'], '--frame-id'),
])
def test_trajectory_without_output_refuses_any_other_stream(argv, changed, tmp_path, capsys,
                                                            monkeypatch):
    """Without --output only the package's own bag may be written: never another stream."""
    # The package's bag is redirected to a copy, so that a regression cannot touch the real one.
    repo = tmp_path / 'checkout'
    shutil.copytree(default_file('bags/paper_trajectory'), repo / 'bags' / 'paper_trajectory')
    monkeypatch.setattr(trajectory_cli, 'default_file', lambda rel: repo / rel)
    before = digest(repo / 'bags' / 'paper_trajectory')
    cwd = tmp_path / 'elsewhere'
    cwd.mkdir()
    monkeypatch.chdir(cwd)  # from any directory
    refused(capsys, 'trajectory', argv, f'--output is required with {changed}')
    assert digest(repo / 'bags' / 'paper_trajectory') == before
    assert os.listdir(cwd) == [] and os.listdir(repo / 'bags') == ['paper_trajectory']


def test_trajectory_default_output_is_the_packages_bag_as_it_is(tmp_path):
    """The default (no option) targets bags/paper_trajectory and writes the same setpoints."""
    args = cli.build_parser().parse_args(['trajectory'])
    assert trajectory_cli._output(args) == str(default_file('bags/paper_trajectory'))
    out = tmp_path / 'again'
    assert run('trajectory', '--output', out) == 0
    got = bags.read_setpoints(out)
    ref = bags.read_setpoints(default_file('bags/paper_trajectory'))
    np.testing.assert_array_equal(got.stamps, ref.stamps)
    # the tracked bag was written on another CPU: numpy's sin/cos may round the last bit otherwise
    np.testing.assert_allclose(got.values, ref.values, rtol=1e-12, atol=1e-15)
    assert got.frame_id == ref.frame_id
    assert bags.bag_topics(out) == bags.bag_topics(default_file('bags/paper_trajectory'))


def test_trajectory_refuses_its_params_file_as_output(setup, capsys):
    _, params, _ = setup
    before = digest(params)
    refused(capsys, 'trajectory', ['--profile', 'excitation', '--params', params,
                                   '--output', params])
    assert digest(params) == before


def test_trajectory_help_states_the_count_of_each_profile(tmp_path, capsys):
    with pytest.raises(SystemExit):
        cli.main(['trajectory', '--help'])
    text = ' '.join(capsys.readouterr().out.split())
    assert 'paper: round(rate*duration)+1 setpoints' in text
    assert 'excitation: round(rate*duration)' in text
    rate, duration = 100.0, 10.0
    for profile, expected in (('paper', 1001), ('excitation', 1000)):
        out = tmp_path / profile
        assert run('trajectory', '--profile', profile, '--rate', rate, '--duration', duration,
                   '--output', out) == 0
        assert expected == round(rate * duration) + (profile == 'paper')
        assert len(bags.read_setpoints(out)) == expected
        assert f'trajectory: {expected} setpoints' in capsys.readouterr().out


def test_every_writing_verb_refuses_an_output_of_the_wrong_kind(setup, tmp_path, capsys):
    """An existing file where a bag directory goes, a directory for a file: one line, exit 2."""
    bag, params, plant = setup
    notes = tmp_path / 'notes.txt'
    notes.write_text('my notes')
    before = digest(notes), digest(bag)
    kind = 'is an existing file, not a bag directory'
    refused(capsys, 'replay', [bag, '--params', params, '--output', notes], kind)
    refused(capsys, 'trajectory', ['--duration', 0.01, '--output', notes], kind)
    refused(capsys, 'simulate', [bag, '--params', params, '--output', notes], kind)
    (tmp_path / 'figures').mkdir()
    refused(capsys, 'plot', [bag, '--params', params, '--output', tmp_path / 'figures'],
            'is an existing directory, not a file')
    refused(capsys, 'replay', [bag, '--params', params, '--output', notes / 'ff'],
            'is not a directory')
    assert (digest(notes), digest(bag)) == before
    left = ['bags', 'figures', 'model.yaml', 'notes.txt', 'plant.yaml']
    assert sorted(os.listdir(tmp_path)) == left
    assert os.listdir(tmp_path / 'figures') == []


def test_an_output_through_a_symbolic_link_is_what_the_link_names(setup, tmp_path, capsys):
    """The guard resolves links: a link to the input, or into it, is the input."""
    bag, params, _ = setup
    before = digest(bag)
    (tmp_path / 'link').symlink_to(bag, target_is_directory=True)
    (tmp_path / 'params_link.yaml').symlink_to(params)
    refused(capsys, 'replay', [bag, '--params', params, '--output', tmp_path / 'link'])
    refused(capsys, 'replay', [bag, '--params', params, '--output', tmp_path / 'link' / 'x'])
    refused(capsys, 'identify', [bag, '--params', params, '--output',
                                 tmp_path / 'params_link.yaml'])
    assert digest(bag) == before
    with pytest.raises(OutputPathError, match='is the input'):
        check_output_path(tmp_path / 'link', [bag])


def test_play_refuses_an_output_that_is_an_input_or_of_the_wrong_kind(setup, tmp_path, capsys):
    """``play``'s guard comes before DDS: one line, exit 2, the bag untouched, no node needed."""
    bag, _, _ = setup
    notes = tmp_path / 'notes.txt'
    notes.write_text('my notes')
    before = digest(bag), digest(notes)
    live = ['--timeout', 1, '--namespace', '/stewart_guard_nobody']
    for out in (bag, bag / 'ff', bag / 'exc4_0.mcap', tmp_path / 'bags'):
        refused(capsys, 'play', [bag, '--output', out, *live])
    refused(capsys, 'play', [bag, '--output', notes, *live],
            'is an existing file, not a bag directory')
    refused(capsys, 'play', [bag, '--output', tmp_path / 'ff', '--plant-log', bag, *live])
    assert (digest(bag), digest(notes)) == before
    assert sorted(os.listdir(tmp_path)) == ['bags', 'model.yaml', 'notes.txt', 'plant.yaml']
