"""
The live closed loop of ``demo``: feedforward node -> plant node -> recording (issue 11, part 4).

* :func:`read_plant_log` reads the plant's three topics back by header stamp, whatever the order
  of the names, and refuses topics whose stamps differ.
* :func:`run_live_loop` over DDS (the session's domain and namespace, test/conftest.py): every
  setpoint of a 0.3 s paper trajectory reaches the plant, the recording equals the offline
  ``simulate`` of the same setpoints started at rest to round-off (the lock-step plant runs the
  same loop, and the node's motor feedforward is the offline model's), the feedforward cuts the
  leg error, ``plant`` is the machine (a 30 % heavier payload gives the heavier plant's
  ``simulate``), and both nodes are stopped.
"""

import os
import re

from node_helpers import NAMESPACE
import numpy as np
import pytest

from stewart_dynamics import bags
from stewart_dynamics.bags.setpoints import write_setpoint_bag
from stewart_dynamics.errors import LiveError
from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.identification.log import write_parameters
from stewart_dynamics.live.closed_loop import (
    node_overrides,
    read_plant_log,
    run_live_loop,
)
from stewart_dynamics.paths import default_params
from stewart_dynamics.simulation.comparison import heavier_payload
from stewart_dynamics.simulation.drives import default_gains, ServoGains
from stewart_dynamics.simulation.simulate import (
    LEG_STATES_TOPIC,
    MOTOR_STATES_TOPIC,
    PLATFORM_POSE_TOPIC,
    simulate,
    write_simulation_bag,
)
from stewart_dynamics.trajectories.paper import paper_trajectory

PARAMS = load_config(default_params()).params


@pytest.fixture(scope='module')
def short():
    return paper_trajectory(1000.0, 0.3)


def test_read_plant_log_is_the_simulation_log(short, tmp_path):
    r = simulate(short.select(slice(0, 50)), PARAMS)
    log = read_plant_log(write_simulation_bag(tmp_path / 'sim', r), PARAMS)
    np.testing.assert_array_equal(log.stamps, r.stamps)
    for got, want in ((log.motor_positions, r.motor_positions),
                      (log.motor_velocities, r.motor_velocities),
                      (log.motor_torques, r.motor_torques), (log.leg_lengths, r.leg_lengths),
                      (log.leg_rates, r.leg_rates), (log.leg_forces, r.leg_forces),
                      (log.position, r.platform_position),
                      (log.orientation, r.platform_orientation)):
        np.testing.assert_array_equal(got, want)  # float64 through CDR: bit for bit


def _plant_bag(path, r, perm_every_other=None, skip_leg=None):
    """Write ``r`` as the plant's topics; motor names permuted in every other message."""
    types = {MOTOR_STATES_TOPIC: topics.JOINT_STATE.type,
             LEG_STATES_TOPIC: topics.JOINT_STATE.type, PLATFORM_POSE_TOPIC: topics.POSE.type}
    with bags.BagWriter(path, types) as w:
        for k in range(len(r)):
            s = int(r.stamps[k])
            header = {'stamp': bags.time_dict(s), 'frame_id': r.frame_id}
            order = list(range(6))
            if perm_every_other is not None and k % 2 == 0:
                order = perm_every_other
            w.write(MOTOR_STATES_TOPIC, s, {
                'header': header, 'name': [r.motor_names[i] for i in order],
                'position': r.motor_positions[k, order].tolist(),
                'velocity': r.motor_velocities[k, order].tolist(),
                'effort': r.motor_torques[k, order].tolist()})
            if k != skip_leg:
                w.write(LEG_STATES_TOPIC, s, {
                    'header': header, 'name': list(r.joint_names),
                    'position': r.leg_lengths[k].tolist(), 'velocity': r.leg_rates[k].tolist(),
                    'effort': r.leg_forces[k].tolist()})
            p, q = r.platform_position[k], r.platform_orientation[k]
            w.write(PLATFORM_POSE_TOPIC, s, {'header': header, 'pose': {
                'position': dict(zip('xyz', p.tolist())),
                'orientation': dict(zip('xyzw', q.tolist()))}})
    return w.path


def test_read_plant_log_reorders_names_and_refuses_missing_cycles(short, tmp_path):
    r = simulate(short.select(slice(0, 20)), PARAMS)
    log = read_plant_log(_plant_bag(tmp_path / 'shuffled', r, [3, 0, 5, 1, 4, 2]), PARAMS)
    np.testing.assert_array_equal(log.motor_positions, r.motor_positions)
    np.testing.assert_array_equal(log.motor_velocities, r.motor_velocities)
    np.testing.assert_array_equal(log.motor_torques, r.motor_torques)
    with pytest.raises(LiveError, match='do not carry the same stamps'):
        read_plant_log(_plant_bag(tmp_path / 'gap', r, skip_leg=7), PARAMS)


def test_node_overrides_start_the_plant_in_the_first_setpoint(short, tmp_path):
    gains = default_gains(PARAMS)
    o = node_overrides(tmp_path / 'plant.yaml', short, False, gains)
    assert o[:6] == [f'plant_file:={(tmp_path / "plant.yaml").resolve()}', 'clock:=feedforward',
                     'feedforward:=false', f'kp:={gains.kp!r}', f'kd:={gains.kd!r}',
                     'start:=pose']
    position = [float(v) for v in o[6].split(':=')[1].strip('[]').split(',')]
    orientation = [float(v) for v in o[7].split(':=')[1].strip('[]').split(',')]
    assert position == short.position[0].tolist()  # repr round-trips float64
    assert orientation == short.orientation[0].tolist()
    with pytest.raises(ValueError, match='one kp and one kd'):
        gains = ServoGains(kp=[1.0] * 5 + [2.0], kd=0.1)
        node_overrides(tmp_path / 'plant.yaml', short, False, gains)


def _gone(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_live_loop_equals_simulate_and_the_feedforward_cuts_the_error(short, tmp_path, capsys):
    bag = write_setpoint_bag(tmp_path / 'traj', short)
    heavy_file = write_parameters(tmp_path / 'heavy.yaml', default_params(),
                                  heavier_payload(PARAMS))
    runs = {}
    for ff, plant in ((False, None), (True, heavy_file)):
        runs[ff] = run_live_loop(default_params(), bag, tmp_path, plant=plant, feedforward=ff,
                                 namespace=NAMESPACE, rate_factor=0.5)
    said = capsys.readouterr().out
    pids = [int(p) for p in re.findall(r'\(pid (\d+)\)', said)]
    assert len(pids) == 4  # two nodes per run
    for pid in pids:
        assert _gone(pid), f'node {pid} still runs'
    n = len(short)
    for ff, plant in ((False, PARAMS), (True, heavier_payload(PARAMS))):
        r = runs[ff]
        assert r.missing == 0 and len(r.log) == n and r.play.received == n
        np.testing.assert_array_equal(r.log.stamps, short.stamps)
        offline = simulate(short, PARAMS, plant, feedforward=ff, start_at_rest=True)
        np.testing.assert_allclose(r.log.motor_positions, offline.motor_positions, rtol=0,
                                   atol=1e-12)
        np.testing.assert_allclose(r.log.motor_torques, offline.applied_torques, rtol=1e-12,
                                   atol=1e-9)
        np.testing.assert_allclose(r.log.position, offline.platform_position, rtol=0, atol=1e-12)
        assert r.offline_gap <= 1e-12
        assert r.errors.leg_rms == pytest.approx(offline.errors.leg_rms, rel=1e-9)
        found = bags.bag_topics(r.recording)
        assert set(found) == {topics.absolute(t, NAMESPACE) for t in topics.PLANT_OUTPUTS}
    # PD alone on the exact plant against PD + FF on the heavier one: the feedforward still wins
    assert runs[False].errors.leg_rms > 10 * runs[True].errors.leg_rms


def test_play_records_the_plant_of_a_hand_built_loop(short, tmp_path, capsys):
    """``play --plant-log``: the graph a user builds by hand, recorded as a robot's log."""
    from stewart_dynamics.cli import main
    from stewart_dynamics.live.processes import NodeProcess, SIM_NODE_MODULE
    from stewart_dynamics.simulation.drives import default_gains

    bag = write_setpoint_bag(tmp_path / 'traj', short.select(slice(0, 101)))
    nodes = [
        NodeProcess(default_params(), tmp_path / 'ff.log', namespace=NAMESPACE,
                    overrides=['outputs.motor_feedforward:=true']),
        NodeProcess(None, tmp_path / 'sim.log', namespace=NAMESPACE, module=SIM_NODE_MODULE,
                    overrides=node_overrides(default_params(), short, True,
                                             default_gains(PARAMS))),
    ]
    try:
        code = main(['play', str(bag), '--output', str(tmp_path / 'ff'), '--plant-log',
                     str(tmp_path / 'robot_log'), '--namespace', NAMESPACE, '--rate-factor',
                     '0.5', '--timeout', '30'])
    finally:
        for n in nodes:
            n.stop()
    out = capsys.readouterr().out
    assert code == 0, out + (tmp_path / 'sim.log').read_text()
    assert f'plant log: 101 {NAMESPACE}/motors/joint_states' in out, out
    log = read_plant_log(tmp_path / 'robot_log', PARAMS, NAMESPACE)
    np.testing.assert_array_equal(log.stamps, short.stamps[:101])
    offline = simulate(short.select(slice(0, 101)), PARAMS, start_at_rest=True)
    np.testing.assert_allclose(log.motor_positions, offline.motor_positions, rtol=0, atol=1e-12)


def test_play_plant_log_without_a_plant_node_exits_2(short, tmp_path, capsys):
    from stewart_dynamics.cli import main

    bag = write_setpoint_bag(tmp_path / 'traj', short.select(slice(0, 5)))
    code = main(['play', str(bag), '--output', str(tmp_path / 'ff'), '--plant-log',
                 str(tmp_path / 'robot_log'), '--namespace', f'{NAMESPACE}_noplant',
                 '--timeout', '1'])
    assert code == 2
    assert 'no plant node (stewart_sim_node) publishes' in capsys.readouterr().err
    assert not (tmp_path / 'robot_log').exists() and not (tmp_path / 'ff').exists()
    assert main(['play', str(bag), '--output', str(tmp_path / 'ff'), '--plant-log',
                 str(bag)]) == 2  # the input is not overwritten
    assert 'refused' in capsys.readouterr().err
