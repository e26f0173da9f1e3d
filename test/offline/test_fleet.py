"""
A fleet's logs: many bags replayed on a Dask cluster give the answers of one process.

* On a ``dask.distributed.LocalCluster`` of 2 worker processes (loopback, one thread each, no
  dashboard), 8 bags, one of them corrupt: every good bag's outputs equal, bit for bit, the
  single-process replay of that bag; the corrupt bag is named with its reason and the others
  complete.
* The merged report equals the report of the concatenated inputs (one bag holding the records of
  the seven good bags in order): totals, counts by reason, every extreme of the leg and motor
  sizing exactly, with the bag and stamp where it happened; the RMS to 1e-12 (a sum of squares
  in another order).
* The merge does not depend on the order the bags finish in; the worst cases of an analytic case
  are where they were put, a tie goes to the earlier bag.
* Output names after the inputs, the output guard per bag, clashing names refused.
"""

from pathlib import Path
import shutil

from bad_setpoints import bad_setpoint_bag
from bag_messages import resolve_mcap
from bag_shapes import as_series, input_names, records, three_topics, write_bagwriter
import numpy as np
import pytest

from stewart_dynamics import bags
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.offline.fleet import (
    expand_inputs,
    FleetError,
    merge_outcomes,
    output_paths,
    run_fleet,
)
from stewart_dynamics.offline.replay import replay_bag
from stewart_dynamics.offline.sizing import MotorSizingAccumulator, SizingAccumulator
from stewart_dynamics.paths import OutputPathError
from stewart_dynamics.trajectories.paper import paper_trajectory

REPO = Path(__file__).resolve().parents[2]
PARAMS = REPO / 'config' / 'stewart_platform.yaml'
S = 10**9
#: Seconds a cluster start, or a whole fleet run of these small bags, may take at most.
BOUND_S = 120.0
CORRUPT = 3  # its place in the list of 8


@pytest.fixture(scope='module')
def config():
    return load_config(PARAMS)


@pytest.fixture(scope='module')
def fleet(tmp_path_factory):
    """
    Return (the 8 bags, the bag of the 7 good ones concatenated).

    Six consecutive pieces of the paper trajectory (500 Hz, 6 s), the bag of bad setpoints 5 s
    after it (every refusal reason), and a corrupt copy of a piece in the middle of the list.
    """
    tmp = tmp_path_factory.mktemp('fleet')
    traj = paper_trajectory(500.0, 6.0)
    cuts = np.linspace(0, len(traj), 7).astype(int)
    good = []
    for k in range(6):
        piece = traj.select(slice(cuts[k], cuts[k + 1]))
        good.append(write_bagwriter(tmp / f'piece_{k}.mcap', records(as_series(piece)),
                                    three_topics()))
    bad, _ = bad_setpoint_bag(tmp / 'bad_setpoints', int(traj.stamps[-1]) + 5 * S)
    good.append(bad)
    data = bytearray(resolve_mcap(good[1]).read_bytes())
    data[len(data) // 2:len(data) // 2 + 100] = b'\xff' * 100
    corrupt = tmp / 'corrupt.mcap'
    corrupt.write_bytes(bytes(data))
    inputs = good[:CORRUPT] + [corrupt] + good[CORRUPT:]
    with bags.BagWriter(tmp / 'all.mcap', input_names()) as w:
        for bag in good:
            with bags.BagSource(bag) as src:
                for topic, t, raw in src.records():
                    w.write_raw(topic, t, bytes(raw))
    return inputs, tmp / 'all.mcap'


@pytest.fixture(scope='module')
def client():
    """Yield a client of a LocalCluster: 2 worker processes on loopback, 1 thread, no dashboard."""
    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host='127.0.0.1',
        dashboard_address=None,
        scheduler_kwargs={'dashboard_address': '127.0.0.1:0'},  # health routes only, loopback
        timeout=BOUND_S,
    )
    c = Client(cluster, timeout=BOUND_S)
    try:
        c.wait_for_workers(2, timeout=BOUND_S)
        yield c
    finally:
        c.close()
        cluster.close()


@pytest.fixture(scope='module')
def on_cluster(fleet, config, client, tmp_path_factory):
    inputs, _ = fleet
    out = tmp_path_factory.mktemp('cluster_out')
    report = run_fleet(inputs, config, out, scheduler=client, timeout=BOUND_S)
    return report, out


@pytest.fixture(scope='module')
def concatenated(fleet, config):
    _, whole = fleet
    return replay_bag(whole, config, keep_outputs=False)


def test_the_corrupt_bag_is_named_and_the_others_complete(fleet, on_cluster):
    inputs, _ = fleet
    report, out = on_cluster
    assert [b.bag for b in report.bags] == [str(p) for p in inputs]
    assert [b.ok for b in report.bags] == [k != CORRUPT for k in range(8)]
    (failed,) = report.failed
    assert failed.bag == str(inputs[CORRUPT]) and 'corrupt.mcap' in failed.failure()
    assert 'corrupt' in failed.error.lower() or 'mcap' in failed.error.lower()
    written = sorted(p.name for p in out.iterdir())
    assert written == sorted(Path(p).name for k, p in enumerate(inputs) if k != CORRUPT)


def test_every_bag_equals_its_single_process_replay(fleet, config, on_cluster, tmp_path):
    inputs, _ = fleet
    report, _ = on_cluster
    for k, bag in enumerate(inputs):
        if k == CORRUPT:
            continue
        single = replay_bag(bag, config, tmp_path / f'single_{k}.mcap', keep_outputs=False)
        got = report.bags[k]
        ref, ff = bags.read_feedforward(single.output), bags.read_feedforward(got.output)
        np.testing.assert_array_equal(ff.stamps, ref.stamps)
        for name in ('lengths', 'rates', 'forces', 'effort_commands'):
            np.testing.assert_array_equal(getattr(ff, name), getattr(ref, name))
        s = got.summary
        assert (s.messages, s.setpoints, s.published) == (
            single.messages, single.setpoints, single.published
        )
        assert s.counts == single.counts and s.examples == single.examples
        assert s.sizing() == single.sizing()
        assert s.motor_sizing(config.limits) == single.motor_sizing(config.limits)


def test_the_merged_report_is_the_report_of_the_concatenated_inputs(
    fleet, config, on_cluster, concatenated
):
    inputs, _ = fleet
    report, _ = on_cluster
    whole = concatenated
    published = {
        k: set(replay_bag(p, config).stamps.tolist()) for k, p in enumerate(inputs) if k != CORRUPT
    }
    assert (report.messages, report.setpoints, report.published) == (
        whole.messages, whole.setpoints, whole.published
    )
    assert report.counts == whole.counts and report.reasons() == whole.reasons()
    assert report.rejected == whole.rejected > 0 and report.dropped == whole.dropped > 0
    for merged, single, rms in (
        (report.sizing, whole.sizing_acc, 'rms_force'),
        (report.motor_sizing, whole.motor_sizing_acc, 'rms_torque'),
    ):
        assert merged.n == single.n == whole.published
        a = merged.report() if isinstance(merged, SizingAccumulator) else merged.report(
            config.limits)
        b = single.report() if isinstance(single, SizingAccumulator) else single.report(
            config.limits)
        for ra, rb in zip(a, b):
            da, db = vars(ra), vars(rb)
            np.testing.assert_allclose(da.pop(rms), db.pop(rms), rtol=1e-12, atol=0)
            assert da == db  # every extreme exactly
        # where: the stamps of the whole bag; the bag is the one that published that stamp
        for name, rows in merged.where().items():
            for (bag, stamp), (_, whole_stamp) in zip(rows, single.where()[name]):
                assert stamp == whole_stamp and stamp in published[bag]


def test_one_process_gives_the_same_report_and_the_merge_any_order(fleet, config, on_cluster):
    inputs, _ = fleet
    report, _ = on_cluster
    seq = run_fleet(inputs, config)  # no dask: one bag after the other here, no outputs
    assert seq.json(config) == dict(report.json(config), outputs=[])
    shuffled = merge_outcomes(report.bags[::-1][3:] + report.bags[::-1][:3])
    assert shuffled.json(config) == report.json(config)
    assert shuffled.sizing.report() == report.sizing.report()  # RMS bit for bit too


def test_worst_cases_of_an_analytic_case_and_ties_go_to_the_earlier_bag():
    n = 5
    lengths = np.full((n, 6), 0.8)
    rates = np.zeros((n, 6))
    forces = np.zeros((n, 6))
    lengths[3, 0], lengths[1, 0] = 0.9, 0.7  # leg 1: max at row 3, min at row 1
    forces[2, 4] = -50.0  # leg 5: |F| peak at row 2
    forces[0, 4] = 50.0  # the same |F| earlier: the first one is kept
    rates[:, 2] = [0.1, -0.3, 0.3, 0.0, 0.0]  # leg 3: a tie in one bag, row 1 first
    st = 1000 + np.arange(n, dtype=np.int64)
    acc = SizingAccumulator()
    acc.add(lengths, rates, forces, st)
    w = acc.where()
    assert w['length_max'][0] == (0, 1003) and w['length_min'][0] == (0, 1001)
    assert w['peak_force'][4] == (0, 1000) and w['peak_rate'][2] == (0, 1001)
    (rep,) = [r for r in acc.report() if r.leg == 5]
    assert rep.peak_force == 50.0 and rep.rms_force == pytest.approx(np.sqrt(5000 / 5), abs=1e-12)
    later = SizingAccumulator()  # the same figures in a second bag, at earlier stamps
    later.add(lengths, rates, forces, st - 500)
    ab, ba = SizingAccumulator(), SizingAccumulator()
    ab.merge(acc, bag=0)
    ab.merge(later, bag=1)
    ba.merge(later, bag=1)
    ba.merge(acc, bag=0)
    assert ab.where() == ba.where() == acc.where()  # ties: bag 0 before bag 1's earlier stamps
    assert ab.report() == ba.report() and ab.n == 2 * n
    assert MotorSizingAccumulator().report(None) == []


def test_output_names_the_guard_and_clashes(tmp_path, fleet):
    inputs, _ = fleet
    bag_dir = inputs[-1]  # a rosbag2 directory
    names = [p.name for p in output_paths([inputs[0], bag_dir], tmp_path / 'o')]
    assert names == ['piece_0.mcap', 'bad_setpoints']
    with pytest.raises(OutputPathError, match='inside the input'):
        output_paths([bag_dir], Path(bag_dir))
    other = tmp_path / 'elsewhere'
    other.mkdir()
    shutil.copy(inputs[0], other / 'piece_0.mcap')
    with pytest.raises(FleetError, match='would both be written'):
        output_paths([inputs[0], other / 'piece_0.mcap'], tmp_path / 'o')
    pattern = str(Path(inputs[0]).parent / 'piece_*.mcap')
    assert [p.name for p in expand_inputs([pattern, str(inputs[0])])] == [
        f'piece_{k}.mcap' for k in range(6)
    ]
