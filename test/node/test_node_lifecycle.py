"""
DDS test of the managed node ``feedforward_lifecycle_node`` (lifecycle services, bounded waits).

It starts unconfigured (no topics); a bad parameter fails ``configure`` with the reason logged;
only while ``active`` does it publish on ``legs/*`` (the model's result, as the plain node);
after ``deactivate`` setpoints are counted as ``rejected.inactive`` and nothing is published;
``cleanup`` removes its topics; ``shutdown`` finalizes it.
"""

from node_helpers import (
    assert_matches_core,
    core_result,
    make_setpoint,
    NAMESPACE,
    NODE_NAME,
    NodeProcess,
    PARAMS_FILE,
    StampClock,
    TestClient,
    WAIT_TIMEOUT_S,
)
from stewart_dynamics.feedforward.config import PARAMETERS_BY_NAME

#: Time for the node's process to import and declare its parameters [s].
START_TIMEOUT_S = 30.0


def _change_state(client, transition_id):
    from lifecycle_msgs.srv import ChangeState

    request = ChangeState.Request()
    request.transition.id = transition_id
    service = f'{NAMESPACE}/{NODE_NAME}/change_state'
    return client._call(ChangeState, service, request, timeout=START_TIMEOUT_S).success


def _state(client):
    from lifecycle_msgs.srv import GetState

    service = f'{NAMESPACE}/{NODE_NAME}/get_state'
    return client._call(GetState, service, GetState.Request(), START_TIMEOUT_S).current_state.label


def test_managed_node_publishes_only_while_active():
    from lifecycle_msgs.msg import Transition
    from stewart_dynamics import PlatformModel, PlatformParameters

    model = PlatformModel(PlatformParameters.from_yaml(PARAMS_FILE, NODE_NAME))
    limits = list(PARAMETERS_BY_NAME['leg_length_limits'].default)  # not in the file
    stamps = StampClock(start_ns=1_900_000_000 * 10**9)
    node = NodeProcess(module='stewart_dynamics.node.lifecycle_node')
    client = TestClient('stewart_lifecycle_test_client')
    client.node_log = node.log
    try:
        assert _state(client) == 'unconfigured'
        assert client.node.count_publishers(f'{NAMESPACE}/legs/feedforward') == 0
        # a bad value is accepted while unconfigured, and fails configure with the reason
        assert client.set_parameters({'leg_length_limits': [1.2, 0.6]})[0].successful
        assert not _change_state(client, Transition.TRANSITION_CONFIGURE)
        assert _state(client) == 'unconfigured'
        refused = "configure failed: invalid parameters, not starting: parameter 'leg_length_"
        assert refused in node.log(), node.log()
        assert client.set_parameters({'leg_length_limits': limits})[0].successful
        assert _change_state(client, Transition.TRANSITION_CONFIGURE)
        assert _state(client) == 'inactive'
        client.wait_connected()
        (s,) = stamps.take(1)
        client.publish_parts(make_setpoint(s, 0.2))  # configured, not active: not published
        client.wait_diagnostics(lambda d: d.get('rejected.inactive') == '1')
        assert client.joint_state_for(s) is None

        assert _change_state(client, Transition.TRANSITION_ACTIVATE)
        (s,) = stamps.take(1)
        sp = make_setpoint(s, 0.3)
        client.publish_parts(sp)
        (msg,) = client.wait_joint_states([s])
        assert_matches_core(msg, core_result(model, sp), model.params.joint_names)

        assert _change_state(client, Transition.TRANSITION_DEACTIVATE)
        (s,) = stamps.take(1)
        client.publish_parts(make_setpoint(s, 0.4))
        client.wait_diagnostics(lambda d: d.get('rejected.inactive') == '1')  # a new count
        client.spin_for(0.5)
        assert client.joint_state_for(s) is None

        assert _change_state(client, Transition.TRANSITION_CLEANUP)
        assert _state(client) == 'unconfigured'
        client.wait_for(
            lambda: client.node.count_publishers(f'{NAMESPACE}/legs/feedforward') == 0,
            WAIT_TIMEOUT_S,
            'the topics gone after cleanup',
        )
        assert _change_state(client, Transition.TRANSITION_UNCONFIGURED_SHUTDOWN)
        assert _state(client) == 'finalized'
        assert node.proc.poll() is None, node.log()
    finally:
        client.close()
        node.stop()
