"""
The streamed setpoint reader and figure equal the in-memory ones; a long run is decimated.

``setpoint_chunks`` must give ``read_setpoints``' batch (three topics, trajectory messages, both,
a namespace, small chunks: many releases) and its refusals (unpaired, duplicate, malformed);
the streamed figure arrays must equal ``figure_data``'s when nothing is decimated, and a long run
keeps a bounded number of rows.
"""

from pathlib import Path

import numpy as np
import pytest

from stewart_dynamics import bags
from stewart_dynamics.bags.setpoint_stream import setpoint_chunks
from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.feedforward.setpoints import SetpointBatch
from stewart_dynamics.offline.plot_stream import _streamed, Decimator
from stewart_dynamics.offline.plotting import figure_data
from stewart_dynamics.offline.replay import replay_bag
from stewart_dynamics.trajectories.paper import paper_trajectory

PARAMS = Path(__file__).resolve().parents[2] / 'config' / 'stewart_platform.yaml'
PARTS = bags.topic_map(topics.SETPOINT_PARTS)
TRAJ = bags.topic_map((topics.TRAJECTORY,))


@pytest.fixture(scope='module')
def config():
    return load_config(PARAMS)


def joined(path, ns=''):
    chunks = list(setpoint_chunks(path, ns, chunk_records=50))
    assert len(chunks) > 1
    return SetpointBatch(
        np.concatenate([c.stamps for c in chunks]),
        np.concatenate([c.values for c in chunks]),
        chunks[0].frame_id,
    )


def assert_batches_equal(a, b):
    np.testing.assert_array_equal(a.stamps, b.stamps)
    np.testing.assert_array_equal(a.values, b.values)
    assert a.frame_id == b.frame_id


def test_the_stream_is_read_setpoints(tmp_path):
    s = paper_trajectory(200.0, 2.0)
    three = bags.write_bag(tmp_path / 'three', PARTS, bags.setpoint_messages(s))
    traj = bags.write_bag(tmp_path / 't.mcap', TRAJ, bags.multidof_messages(s, 13))
    mixed = bags.write_bag(
        tmp_path / 'mixed',
        {**PARTS, **TRAJ},
        list(bags.setpoint_messages(s.select(slice(0, 150))))
        + list(bags.multidof_messages(s.select(slice(150, None)), 9)),
    )
    ns = bags.write_bag(
        tmp_path / 'ns',
        bags.topic_map(topics.SETPOINT_PARTS, '/hexapod'),
        bags.setpoint_messages(s, namespace='/hexapod'),
    )
    zero = paper_trajectory(100.0, 0.3, start_ns=0)
    (topic, _, msg), = bags.multidof_messages(zero)
    at = 1_800_000_000 * 10**9
    zero_bag = bags.write_bag(tmp_path / 'zero.mcap', TRAJ, [(topic, at, msg)])
    for bag in (three, traj, mixed):
        assert_batches_equal(joined(bag), bags.read_setpoints(bag))
    assert_batches_equal(joined(ns, '/hexapod'), bags.read_setpoints(ns, '/hexapod'))
    got = np.concatenate([c.stamps for c in setpoint_chunks(zero_bag)])
    assert got.tolist() == (zero.stamps + at).tolist()


def test_the_stream_refuses_what_read_setpoints_refuses(tmp_path):
    s = paper_trajectory(100.0, 0.5)
    msgs = [m for m in bags.setpoint_messages(s) if not (m[0].endswith('twist_setpoint')
                                                         and m[1] % 30_000_000 == 0)]
    unpaired = bags.write_bag(tmp_path / 'unpaired', PARTS, msgs)
    msgs = list(bags.setpoint_messages(s))
    dup = bags.write_bag(tmp_path / 'dup', PARTS, msgs[:30] + msgs[27:30] + msgs[30:])
    (topic, t, m), = bags.multidof_messages(s)
    del m['points'][4]['velocities'][0]
    malformed = bags.write_bag(tmp_path / 'bad.mcap', TRAJ, [(topic, t, m)])
    empty = bags.write_bag(tmp_path / 'empty.mcap', PARTS, [])
    for bag in (unpaired, dup, malformed, empty):
        with pytest.raises(bags.BagError) as a:
            list(setpoint_chunks(bag, chunk_records=20))
        with pytest.raises(bags.BagError) as b:
            bags.read_setpoints(bag)
        assert str(a.value).split(': ')[-1] == str(b.value).split(': ')[-1], bag


def test_the_streamed_figure_is_figure_data(tmp_path, config):
    s = paper_trajectory(200.0, 3.0)
    bag = bags.write_bag(tmp_path / 'in', PARTS, bags.setpoint_messages(s))
    replay_bag(bag, config, tmp_path / 'ff')
    for ff in (None, tmp_path / 'ff'):
        got = _streamed(bag, ff, config.model, '', 10**6)
        want = figure_data(
            bags.read_setpoints(bag),
            bags.read_feedforward(ff) if ff else None,
            config.model,
        )
        assert got.pop('decimation') == (1, 1)
        assert got.keys() == want.keys()
        for k, v in want.items():
            if isinstance(v, str):
                assert got[k] == v
            else:
                np.testing.assert_array_equal(got[k], v, err_msg=k)


def test_a_long_run_is_decimated(tmp_path, config):
    s = paper_trajectory(1000.0, 30.0)
    bag = bags.write_bag(tmp_path / 'long.mcap', PARTS, bags.setpoint_messages(s))
    got = _streamed(bag, None, config.model, '', 2000)
    stride = got['decimation'][0]
    assert 2000 <= got['t'].size <= 4000 and stride > 1
    np.testing.assert_array_equal(got['position'], s.position[::stride])
    d = Decimator(3)
    for k in range(0, 40, 7):
        d.add(x=np.arange(k, min(k + 7, 40)))
    assert d.column('x').tolist() == list(range(0, 40, d.stride))
