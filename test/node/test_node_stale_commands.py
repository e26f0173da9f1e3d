"""
DDS test of the stale-command policy (issue 18): ``commands.timeout`` holds, then zeroes once.

Its own node subprocess (no other node of the session publishes in its namespace meanwhile).
Every wait is bounded; ROS_DOMAIN_ID is isolated by conftest.py.
"""

import time

from node_helpers import running_node


def test_stale_effort_commands_are_zeroed_after_commands_timeout():
    """commands.timeout = 0.3 s: the last command holds 0.3 s, then one zero command, counted."""
    from node_helpers import make_setpoint, StampClock

    with running_node('commands.timeout:=0.3', 'outputs.motor_effort_command:=true') as (
        node, client,
    ):
        from std_msgs.msg import Float64MultiArray

        motors = client.subscribe_outputs(Float64MultiArray, ['motors/effort_command'])[
            'motors/effort_command']
        (stamp,) = StampClock().take(1)
        client.publish_parts(make_setpoint(stamp, 0.2))
        client.wait_for(lambda: len(client.efforts) >= 1 and len(motors) >= 1,
                        what='the commands of the setpoint')
        assert any(abs(x) > 1.0 for x in client.efforts[0].data)
        sent = time.monotonic()
        client.wait_for(lambda: len(client.efforts) >= 2 and len(motors) >= 2, timeout=5.0,
                        what='the zero commands')
        assert time.monotonic() - sent >= 0.25  # held for the timeout first
        assert list(client.efforts[1].data) == [0.0] * 6
        assert list(motors[1].data) == [0.0] * 6
        client.spin_for(1.0)
        assert len(client.efforts) == 2  # once
        client.wait_diagnostics(lambda d: d.get('zeroed_commands') == '1',
                                what='zeroed_commands = 1')


def test_refused_setpoints_do_not_keep_the_last_command_alive():
    """
    Setpoints the output checks refuse (legs beyond their limits) count as none answered.

    commands.timeout = 0.3 s; after one answered setpoint, a refused one every 50 ms for 1.2 s.
    The zero command must still come once the last answered one is 0.3 s old (a node that took a
    refused setpoint for an answered one would hold the last command as long as they keep coming).
    """
    import numpy as np
    from node_helpers import HOME, make_setpoint, StampClock

    with running_node('commands.timeout:=0.3') as (node, client):
        clock = StampClock()
        (stamp,) = clock.take(1)
        client.publish_parts(make_setpoint(stamp, 0.2))
        client.wait_for(lambda: len(client.efforts) >= 1, what='the command of the setpoint')
        sent = time.monotonic()
        far = HOME + np.array([0.0, 0.0, 2.0])  # every leg beyond leg_length_limits
        while time.monotonic() - sent < 1.2 and len(client.efforts) < 2:
            (stamp,) = clock.take(1)
            client.publish_parts(make_setpoint(stamp, 0.3, position=far))
            client.spin_for(0.05)
        client.wait_diagnostics(
            lambda d: any(k.startswith('rejected.') and int(v) >= 1 for k, v in d.items()),
            what='the far setpoints refused')
        assert len(client.efforts) >= 2, 'no zero command while refused setpoints came'
        assert list(client.efforts[1].data) == [0.0] * 6
        assert time.monotonic() - sent >= 0.25
