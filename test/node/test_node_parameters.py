"""
DDS tests of the node's runtime parameters through rclpy's parameter service clients (no CLI).

Valid change -> outputs change as the core predicts; invalid -> refused with a reason naming the
parameter, outputs unchanged; atomic batches; integers for doubles; read-only QoS depth;
descriptors. One node subprocess for the module; every wait bounded.
"""

from node_helpers import (
    assert_matches_core,
    core_result,
    make_setpoint,
    NODE_NAME,
    PARAMS_FILE,
    running_node,
    StampClock,
)
import numpy as np
import pytest


@pytest.fixture(scope='module')
def system():
    with running_node(client_name='stewart_param_test_client') as (node, client):
        yield node, client


@pytest.fixture(scope='module')
def stamps():
    return StampClock()


def model_for(**changes):
    from stewart_dynamics import PlatformModel, PlatformParameters

    return PlatformModel(PlatformParameters.from_yaml(PARAMS_FILE, NODE_NAME).replace(**changes))


def roundtrip(client, stamps, k=0.4):
    (s,) = stamps.take(1)
    sp = make_setpoint(s, k)
    client.publish_parts(sp)
    (msg,) = client.wait_joint_states([s])
    return sp, msg


def test_valid_change_takes_effect(system, stamps):
    _, client = system
    base = model_for()
    sp, msg = roundtrip(client, stamps)
    assert_matches_core(msg, core_result(base, sp), base.params.joint_names)
    (res,) = client.set_parameters({'piston.mass': 2.5})
    assert res.successful, res.reason
    new = model_for(piston_mass=2.5)
    sp, msg = roundtrip(client, stamps)
    assert_matches_core(msg, core_result(new, sp), new.params.joint_names)
    assert not np.allclose(core_result(new, sp).forces, core_result(base, sp).forces)
    (res,) = client.set_parameters({'piston.mass': 1.0})  # restore (float)
    assert res.successful, res.reason


def test_integer_accepted_for_double(system, stamps):
    _, client = system
    (res,) = client.set_parameters({'platform.mass': 4})  # an INTEGER parameter value
    assert res.successful, res.reason
    sp, msg = roundtrip(client, stamps)
    m = model_for(platform_mass=4.0)
    assert_matches_core(msg, core_result(m, sp), m.params.joint_names)
    assert client.set_parameters({'platform.mass': 3.0})[0].successful


@pytest.mark.parametrize(
    'name,value',
    [
        ('piston.mass', -1.0),
        ('piston.mass', 0.0),
        ('cylinder.inertia', [1e-3, 2e-3]),
        ('platform.inertia', [0.1, 0.0, 0.1]),
        ('joint_names', ['a', 'b', 'c', 'd', 'e', 'e']),
        ('piston.mass', 'heavy'),
        ('leg_length_limits', [1.0, 0.5]),
        ('max_condition_number', 0.5),
        ('sync.queue_size', 0),
        ('sync.timeout', -1.0),
    ],
)
def test_invalid_change_refused_outputs_unchanged(system, stamps, name, value):
    _, client = system
    (res,) = client.set_parameters({name: value})
    assert not res.successful
    assert name in res.reason, res.reason
    base = model_for()
    sp, msg = roundtrip(client, stamps)
    assert_matches_core(msg, core_result(base, sp), base.params.joint_names)


def test_atomic_batch_refused_as_a_whole(system, stamps):
    _, client = system
    (res,) = client.set_parameters(
        {'platform.mass': 10.0, 'piston.inertia': [1.0, -1.0, 1.0]}, atomically=True
    )
    assert not res.successful and 'piston.inertia' in res.reason
    assert client.get_parameters(['platform.mass']) == [3.0]
    base = model_for()
    sp, msg = roundtrip(client, stamps)
    assert_matches_core(msg, core_result(base, sp), base.params.joint_names)


def test_atomic_geometry_change(system, stamps):
    _, client = system
    from stewart_dynamics.model.parameters import PlatformParameters

    p = PlatformParameters.from_yaml(PARAMS_FILE, NODE_NAME)
    A = (p.base_anchors * 1.1).reshape(-1).tolist()
    b = (p.platform_anchors * 0.9).reshape(-1).tolist()
    (res,) = client.set_parameters(
        {'geometry.base_anchors': A, 'geometry.platform_anchors': b}, atomically=True
    )
    assert res.successful, res.reason
    m = model_for(
        base_anchors=np.array(A).reshape(6, 3), platform_anchors=np.array(b).reshape(6, 3)
    )
    sp, msg = roundtrip(client, stamps)
    assert_matches_core(msg, core_result(m, sp), m.params.joint_names)
    (res,) = client.set_parameters(
        {
            'geometry.base_anchors': p.base_anchors.reshape(-1).tolist(),
            'geometry.platform_anchors': p.platform_anchors.reshape(-1).tolist(),
        },
        atomically=True,
    )
    assert res.successful, res.reason


def test_conditioning_limit_and_restore(system, stamps):
    _, client = system
    before = client.wait_diagnostics(lambda d: True)
    assert client.set_parameters({'max_condition_number': 1.01})[
        0
    ].successful  # every pose is above it
    (s,) = stamps.take(1)
    client.publish_parts(make_setpoint(s))
    client.wait_diagnostics(
        lambda d: int(d['rejected.conditioning']) >= int(before['rejected.conditioning']) + 1,
        what='rejected.conditioning',
    )
    assert client.joint_state_for(s) is None
    assert client.set_parameters({'max_condition_number': 100.0})[0].successful
    base = model_for()
    sp, msg = roundtrip(client, stamps)
    assert_matches_core(msg, core_result(base, sp), base.params.joint_names)


def test_joint_names_and_base_frame_change(system, stamps):
    _, client = system
    names = [f'actuator_{i}' for i in range(1, 7)]
    assert client.set_parameters(
        {'joint_names': names, 'base_frame': 'base_link'}, atomically=True
    )[0].successful
    (s,) = stamps.take(1)
    sp = make_setpoint(s, frame='base_link')
    client.publish_parts(sp)
    (msg,) = client.wait_joint_states([s])
    assert_matches_core(msg, core_result(model_for(), sp), names, 'base_link')
    assert client.set_parameters(
        {'joint_names': [f'leg_{i}' for i in range(1, 7)], 'base_frame': 'stewart_base'},
        atomically=True,
    )[0].successful


def test_output_enable_flag(system, stamps):
    _, client = system
    assert client.set_parameters({'outputs.effort_command': False})[0].successful
    n = len(client.efforts)
    roundtrip(client, stamps)
    client.spin_for(0.2)
    assert len(client.efforts) == n
    assert client.set_parameters({'outputs.effort_command': True})[0].successful
    roundtrip(client, stamps)
    client.wait_for(lambda: len(client.efforts) == n + 1, what='effort command back')


def test_read_only_qos_depth(system):
    _, client = system
    (res,) = client.set_parameters({'qos.setpoint_depth': 10})
    assert not res.successful and 'qos.setpoint_depth' in res.reason


def test_descriptors(system):
    _, client = system
    from stewart_dynamics.feedforward.config import ALL_PARAMETERS

    descs = client.describe_parameters([p.name for p in ALL_PARAMETERS])
    by_name = {d.name: d for d in descs}
    assert set(by_name) == {p.name for p in ALL_PARAMETERS}
    for p in ALL_PARAMETERS:
        d = by_name[p.name]
        assert d.description == p.description
        if p.kind == 'double' and p.min_value is not None:
            assert len(d.floating_point_range) == 1
            assert d.floating_point_range[0].from_value == p.min_value
    assert by_name['qos.setpoint_depth'].read_only
    assert '[kg]' in by_name['piston.mass'].description


def test_parameter_counters_in_diagnostics(system):
    """One accepted and one refused change of its own, each counted once (any test order)."""
    _, client = system
    # the baseline: a message published after every earlier change (the second one from now)
    n = len(client.diagnostics)
    client.wait_for(lambda: len(client.diagnostics) >= n + 2, what='two diagnostics messages')
    before = client.latest_diagnostics()
    updates, refusals = int(before['parameter updates']), int(before['parameter refusals'])
    assert client.set_parameters({'max_condition_number': 99.0})[0].successful
    # refused by the node's validator (rclpy's own range checks refuse before it, uncounted)
    assert not client.set_parameters({'leg_length_limits': [1.0, 0.5]})[0].successful
    d = client.wait_diagnostics(
        lambda d: d['max_condition_number'] == '99'
        and int(d['parameter refusals']) >= refusals + 1,
        what='the update and the refusal counted',
    )
    assert int(d['parameter updates']) == updates + 1
    assert int(d['parameter refusals']) == refusals + 1
    assert 'parameter warnings' in d
    assert client.set_parameters({'max_condition_number': 100.0})[0].successful
