"""
The many-bag verbs: `replay BAG... --output-dir`, `replay --sizing-only`, `sizing`.

Patterns expand, each output is named after its input, the corrupt bag is reported on stderr with
its reason while the others are written, and the exit status says a bag failed (2). ``--jobs 2``
(a local Dask cluster) prints the report of one process. The single-bag form is test_cli.py's.
"""

import json
from pathlib import Path

from bag_shapes import as_series, records, three_topics, write_bagwriter
import numpy as np
import pytest

from stewart_dynamics import bags, cli
from stewart_dynamics.trajectories.paper import paper_trajectory

REPO = Path(__file__).resolve().parents[2]
PARAMS = REPO / 'config' / 'stewart_platform.yaml'


def run(*argv):
    return cli.main([str(a) for a in argv])


@pytest.fixture(scope='module')
def logs(tmp_path_factory):
    """Three bags of pieces of the paper trajectory and one corrupt bag, in one directory."""
    tmp = tmp_path_factory.mktemp('logs')
    traj = paper_trajectory(200.0, 3.0)
    for k in range(3):
        p = traj.select(slice(200 * k, 200 * (k + 1)))
        write_bagwriter(tmp / f'run_{k}.mcap', records(as_series(p)), three_topics())
    (tmp / 'run_x.mcap').write_bytes(b'not an mcap file at all')
    return tmp


def test_replay_many_bags_to_an_output_dir(tmp_path, logs, capsys):
    out = tmp_path / 'out'
    out.mkdir()
    capsys.readouterr()
    assert run('replay', logs / 'run_*.mcap', '--params', PARAMS, '--output-dir', out) == 2
    cap = capsys.readouterr()
    assert sorted(p.name for p in out.iterdir()) == ['run_0.mcap', 'run_1.mcap', 'run_2.mcap']
    (err,) = cap.err.strip().splitlines()
    assert err.startswith('stewart-dynamics replay: error: ') and 'run_x.mcap' in err
    assert 'not an MCAP file' in err
    assert 'replay: 4 bags, 3 replayed, 1 failed; 600 setpoints' in cap.out
    for k in range(3):
        single = tmp_path / f'single_{k}.mcap'
        assert run('replay', logs / f'run_{k}.mcap', '--params', PARAMS, '--output', single) == 0
        a, b = bags.read_feedforward(single), bags.read_feedforward(out / f'run_{k}.mcap')
        np.testing.assert_array_equal(a.stamps, b.stamps)
        np.testing.assert_array_equal(a.forces, b.forces)


def test_sizing_verb_json_sequential_equals_two_jobs(logs, capsys):
    good = [logs / f'run_{k}.mcap' for k in range(3)]
    capsys.readouterr()
    assert run('sizing', *good, '--params', PARAMS, '--json') == 0
    seq = json.loads(capsys.readouterr().out)
    assert run('sizing', *good, '--params', PARAMS, '--json', '--jobs', 2) == 0
    par = json.loads(capsys.readouterr().out)
    assert seq == par and seq['failed'] == [] and seq['setpoints'] == 600
    assert seq['outputs'] == []
    bag_of = {w['bag'] for w in seq['worst_cases']['legs']['peak_force']}
    assert bag_of <= {str(p) for p in good}
    assert run('replay', *good, '--params', PARAMS, '--sizing-only', '--json') == 0
    assert json.loads(capsys.readouterr().out) == seq


@pytest.mark.parametrize(
    'argv, message',
    [
        (['--output', 'o.mcap'], '--output takes one bag'),
        ([], 'need --output-dir'),
        (['--sizing-only', '--output-dir', '.'], '--sizing-only writes no output'),
    ],
)
def test_many_bag_usage_errors(logs, argv, message, capsys):
    capsys.readouterr()
    two = [logs / 'run_0.mcap', logs / 'run_1.mcap']
    assert run('replay', *two, '--params', PARAMS, *argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err


def test_bad_scheduler_address_is_a_usage_error(logs, capsys):
    with pytest.raises(SystemExit) as exc:
        run('sizing', logs / 'run_0.mcap', '--scheduler', 'not an address')
    assert exc.value.code == 2
    assert 'not a scheduler address' in capsys.readouterr().err
