"""
The streamed setpoint reader and figure equal plain in-memory ones; a long run is decimated.

``setpoint_chunks`` must give ``read_setpoints``' batch (the whole bag, sorted: three topics,
trajectory messages, both, a namespace, small chunks: many releases) and its refusals (unpaired,
duplicate, malformed); the streamed figure arrays must equal those computed here from the whole
bags (``read_setpoints``, ``read_feedforward``, the core, scipy's rotation vector) when nothing is
decimated, with the output bag's motors when it has them, and a long run keeps a bounded number
of rows.
"""

from pathlib import Path

from bag_messages import multidof_messages, setpoint_messages, write_bag
import numpy as np
import pytest

from stewart_dynamics import bags
from stewart_dynamics.bags.setpoints import setpoint_chunks
from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.feedforward.setpoints import SetpointBatch
from stewart_dynamics.offline.plot import Decimator, figure_data, rotation_vector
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
    three = write_bag(tmp_path / 'three', PARTS, setpoint_messages(s))
    traj = write_bag(tmp_path / 't.mcap', TRAJ, multidof_messages(s, 13))
    mixed = write_bag(
        tmp_path / 'mixed',
        {**PARTS, **TRAJ},
        list(setpoint_messages(s.select(slice(0, 150))))
        + list(multidof_messages(s.select(slice(150, None)), 9)),
    )
    ns = write_bag(
        tmp_path / 'ns',
        bags.topic_map(topics.SETPOINT_PARTS, '/hexapod'),
        setpoint_messages(s, namespace='/hexapod'),
    )
    zero = paper_trajectory(100.0, 0.3, start_ns=0)
    (topic, _, msg), = multidof_messages(zero)
    at = 1_800_000_000 * 10**9
    zero_bag = write_bag(tmp_path / 'zero.mcap', TRAJ, [(topic, at, msg)])
    for bag in (three, traj, mixed):
        assert_batches_equal(joined(bag), bags.read_setpoints(bag))
    assert_batches_equal(joined(ns, '/hexapod'), bags.read_setpoints(ns, '/hexapod'))
    got = np.concatenate([c.stamps for c in setpoint_chunks(zero_bag)])
    assert got.tolist() == (zero.stamps + at).tolist()


def test_the_stream_refuses_what_read_setpoints_refuses(tmp_path):
    s = paper_trajectory(100.0, 0.5)
    msgs = [m for m in setpoint_messages(s) if not (m[0].endswith('twist_setpoint')
                                                    and m[1] % 30_000_000 == 0)]
    unpaired = write_bag(tmp_path / 'unpaired', PARTS, msgs)
    msgs = list(setpoint_messages(s))
    dup = write_bag(tmp_path / 'dup', PARTS, msgs[:30] + msgs[27:30] + msgs[30:])
    (topic, t, m), = multidof_messages(s)
    del m['points'][4]['velocities'][0]
    malformed = write_bag(tmp_path / 'bad.mcap', TRAJ, [(topic, t, m)])
    empty = write_bag(tmp_path / 'empty.mcap', PARTS, [])
    for bag in (unpaired, dup, malformed, empty):
        with pytest.raises(bags.BagError) as a:
            list(setpoint_chunks(bag, chunk_records=20))
        with pytest.raises(bags.BagError) as b:
            bags.read_setpoints(bag)
        assert str(a.value).split(': ')[-1] == str(b.value).split(': ')[-1], bag


def reference_figure(bag, ff, model, motors_bag=None):
    """Return the figure's arrays from the whole bags, in memory (legs at the output stamps)."""
    from scipy.spatial.transform import Rotation

    raw = bags.read_setpoints(bag)
    t = (raw.stamps - raw.stamps[0]) / 1e9
    out = bags.read_feedforward(ff) if ff else None
    index = {int(x): k for k, x in enumerate(raw.stamps)}
    sel = np.array([index[int(x)] for x in out.stamps]) if ff else np.arange(len(raw))
    r = model.inverse_dynamics(*(c[sel] for c in raw.model_inputs()))
    want = {
        't': t, 'position': raw.position, 'velocity': raw.linear_velocity,
        'acceleration': raw.linear_acceleration,
        'orientation': Rotation.from_quat(raw.orientation).as_rotvec(),
        't_legs': t[sel], 'lengths': out.lengths if ff else r.lengths,
        'rates': out.rates if ff else r.rates, 'forces': out.forces if ff else r.forces,
        'accelerations': r.accelerations, 'source': 'output bag' if ff else 'recomputed',
        't_motors': t[sel], 'motor_positions': r.motor_positions,
        'motor_velocities': r.motor_velocities, 'motor_torques': r.motor_torques,
        'motor_source': 'recomputed',
    }
    if motors_bag is not None:
        js = [m.msg for m in bags.read_messages(motors_bag, [topics.absolute(
            topics.MOTOR_FEEDFORWARD)])]
        want['motor_source'] = 'output bag'
        for key, field in (('motor_positions', 'position'), ('motor_velocities', 'velocity'),
                           ('motor_torques', 'effort')):
            want[key] = np.array([getattr(m, field) for m in js])
    return want


def test_the_streamed_figure_is_the_whole_one(tmp_path, config):
    s = paper_trajectory(200.0, 3.0)
    bag = write_bag(tmp_path / 'in', PARTS, setpoint_messages(s))
    replay_bag(bag, config, tmp_path / 'ff')
    replay_bag(bag, config, tmp_path / 'motors', motor_feedforward=True)
    for ff, motors in ((None, None), (tmp_path / 'ff', None),
                       (tmp_path / 'motors', tmp_path / 'motors')):
        got = figure_data(bag, ff, config.model, '', 10**6)
        want = reference_figure(bag, ff, config.model, motors)
        assert got.pop('decimation') == (1, 1, 1)
        assert got.keys() == want.keys()
        for k, v in want.items():
            if isinstance(v, str):
                assert got[k] == v, k
            elif k == 'orientation':
                np.testing.assert_allclose(got[k], v, rtol=0, atol=1e-12, err_msg=k)
            else:
                np.testing.assert_array_equal(got[k], v, err_msg=k)
    # the bags read whole (the path of bags out of stamp order) give the same figure
    whole = figure_data(bag, tmp_path / 'motors', config.model, '', 10**6, whole=True)
    streamed = figure_data(bag, tmp_path / 'motors', config.model, '', 10**6)
    for k, v in streamed.items():
        np.testing.assert_array_equal(whole[k], v, err_msg=k)


def test_rotation_vector_of_analytic_rotations():
    half = np.radians([30.0, 90.0, 179.0]) / 2  # about x, y and z; and no rotation
    q = np.array([[np.sin(half[0]), 0, 0, np.cos(half[0])],
                  [0, -np.sin(half[1]), 0, -np.cos(half[1])],  # -q: the same rotation
                  [0, 0, np.sin(half[2]), np.cos(half[2])],
                  [0, 0, 0, 1.0]])
    want = np.array([[np.radians(30.0), 0, 0], [0, np.radians(90.0), 0],
                     [0, 0, np.radians(179.0)], [0, 0, 0]])
    np.testing.assert_allclose(rotation_vector(q), want, rtol=0, atol=1e-15)


def test_a_long_run_is_decimated(tmp_path, config):
    s = paper_trajectory(1000.0, 30.0)
    bag = write_bag(tmp_path / 'long.mcap', PARTS, setpoint_messages(s))
    got = figure_data(bag, None, config.model, '', 2000)
    stride = got['decimation'][0]
    assert 2000 <= got['t'].size <= 4000 and stride > 1
    np.testing.assert_array_equal(got['position'], s.position[::stride])
    d = Decimator(3)
    for k in range(0, 40, 7):
        d.add(x=np.arange(k, min(k + 7, 40)))
    assert d.column('x').tolist() == list(range(0, 40, d.stride))
