"""
Parameter files as robots have them, /diagnostics under sim time, logged refusals (issue 8).

Pure part: the ``--params-file`` parser, rcl's section-key rules, the namespace-trap rule, the
``base_frame`` rule. DDS part (node subprocesses in the session's namespace, bounded waits): a
shared file with a ``/**`` section of other nodes' parameters starts and answers with ONE warning
listing them; a plain-keyed file in a namespace starts on the defaults with the warning naming the
fix; /diagnostics arrive under ``use_sim_time`` with no /clock; rclpy's own range refusals are
logged; a model warning is logged once per distinct value; the ready line shows resolved names.
"""

import re

from node_helpers import (
    assert_matches_core,
    core_result,
    make_setpoint,
    NAMESPACE,
    NODE_NAME,
    PARAMS_FILE,
    running_node,
    StampClock,
)
import pytest
from stewart_dynamics.feedforward import topics
from stewart_dynamics.model.param_files import key_matches, params_file_warning, params_files
from stewart_dynamics.model.parameters import ParameterError, validate_parameters
import yaml

#: The section of the shipped file (keyed for any namespace).
SHIPPED_KEY = f'/**/{NODE_NAME}'
#: The piston-inertia warning of the shipped (Table 1) parameters.
PISTON_WARNING = "parameter 'piston.inertia': principal moment"


@pytest.fixture(scope='module')
def stamps():
    return StampClock(start_ns=1_800_000_000 * 10**9)


def _shipped_section():
    return yaml.safe_load(PARAMS_FILE.read_text())[SHIPPED_KEY]


def _roundtrip(client, stamps, model):
    (s,) = stamps.take(1)
    sp = make_setpoint(s, 0.3)
    client.publish_parts(sp)
    (msg,) = client.wait_joint_states([s])
    assert_matches_core(msg, core_result(model, sp), model.params.joint_names)


def _model(**changes):
    from stewart_dynamics import PlatformModel, PlatformParameters

    params = PlatformParameters.from_yaml(PARAMS_FILE, NODE_NAME)
    return PlatformModel(params.replace(**changes) if changes else params)


# pure
# ------------------------------------------------------------------------------------------
def test_params_files_reads_only_ros_arguments():
    argv = ['prog', '--params-file', 'not_ros.yaml', '--ros-args', '-r', '__ns:=/a',
            '--params-file', 'a.yaml', '--', 'x', '--ros-args', '--params-file', 'b.yaml']
    assert params_files(argv) == ['a.yaml', 'b.yaml']
    assert params_files(['prog']) == []


@pytest.mark.parametrize(
    'key,fqn,matches',
    [
        ('/**', '/stewart_feedforward', True),
        ('/**', '/a/b/stewart_feedforward', True),
        ('/**/stewart_feedforward', '/stewart_feedforward', True),
        ('/**/stewart_feedforward', '/a/b/stewart_feedforward', True),
        ('stewart_feedforward', '/stewart_feedforward', True),
        ('stewart_feedforward', '/robot/stewart_feedforward', False),  # the namespace trap
        ('/robot/stewart_feedforward', '/robot/stewart_feedforward', True),
        ('/robot/stewart_feedforward', '/other/stewart_feedforward', False),
        ('/*/stewart_feedforward', '/robot/stewart_feedforward', True),
        ('/*/stewart_feedforward', '/a/b/stewart_feedforward', False),
        ('/*/stewart_feedforward', '/stewart_feedforward', False),
        ('/**/controller_manager', '/robot/stewart_feedforward', False),
    ],
)
def test_key_matches_rcl_rules(key, fqn, matches):
    assert key_matches(key, fqn) is matches


def test_namespace_trap_rule(tmp_path):
    own = {'piston.mass', 'base_frame'}
    plain = tmp_path / 'plain.yaml'
    plain.write_text(f'{NODE_NAME}:\n  ros__parameters:\n    piston:\n      mass: 2.0\n')
    shared = tmp_path / 'shared.yaml'
    shared.write_text('/**:\n  ros__parameters:\n    use_sim_time: true\n')
    fqn = f'/robot/{NODE_NAME}'
    text = params_file_warning([str(plain)], fqn, own)
    assert text is not None and f"'/**/{NODE_NAME}:'" in text and f"'{NODE_NAME}'" in text
    assert params_file_warning([str(plain)], f'/{NODE_NAME}', own) is None  # no namespace
    assert params_file_warning([], fqn, own) is None  # no file: defaults are intended
    # a /** section that sets none of the node's parameters does not hide the trap
    both = params_file_warning([str(shared), str(plain)], fqn, own)
    assert f"the section(s) '{NODE_NAME}' in {plain} do not match it" in both
    assert f"'/**/{NODE_NAME}:'" in both and str(shared) in both.split(' sets ')[0]
    assert params_file_warning([str(shared), str(PARAMS_FILE)], fqn, own) is None


@pytest.mark.parametrize('frame', ['', ' ', '/stewart_base', 'stewart_base '])
def test_base_frame_must_be_a_frame_id(frame):
    with pytest.raises(ParameterError, match="'base_frame'"):
        validate_parameters({'base_frame': frame})


# DDS
# ------------------------------------------------------------------------------------------
def test_shared_file_with_other_nodes_parameters_starts_and_answers(tmp_path, stamps):
    own = _shipped_section()['ros__parameters']
    own['piston'] = dict(own['piston'], mas=1.0)  # a typo: ignored with the others, not fatal
    doc = {
        '/**': {'ros__parameters': {'publish_rate': 100.0, 'robot_description': 'x'}},
        SHIPPED_KEY: {'ros__parameters': own},
        '/**/controller_manager': {'ros__parameters': {'update_rate': 1000}},
    }
    path = tmp_path / 'robot.yaml'
    path.write_text(yaml.safe_dump(doc))
    with running_node(params_file=path, rekey=False) as (node, client):
        _roundtrip(client, stamps, _model())
        log = node.log()
    ignored = [line for line in log.splitlines() if 'ignoring' in line]
    assert len(ignored) == 1, log
    assert ignored[0].endswith('piston.mas, publish_rate, robot_description'), log
    assert 'update_rate' not in log  # another node's section never reaches this node
    assert 'no section of the parameter file' not in log, log


def test_plain_key_in_a_namespace_warns_with_the_fix_and_runs_on_defaults(tmp_path, stamps):
    path = tmp_path / 'plain.yaml'
    path.write_text(f'{NODE_NAME}:\n  ros__parameters:\n    piston:\n      mass: 2.5\n')
    with running_node(params_file=path, rekey=False) as (node, client):
        _roundtrip(client, stamps, _model())  # the file's piston.mass = 2.5 did not apply
        assert client.get_parameters(['piston.mass']) == [1.0]
        log = node.log()
    assert f'no section of the parameter file(s) {path} sets a parameter of ' in log, log
    assert f"Key the section '/**/{NODE_NAME}:' (any namespace) or '{NAMESPACE}/{NODE_NAME}:'" in (
        log
    )


def test_diagnostics_under_sim_time_without_clock():
    with running_node('use_sim_time:=true') as (node, client):
        assert client.get_parameters(['use_sim_time']) == [True]
        client.wait_diagnostics(lambda d: True)  # no /clock is ever published


def test_refusals_logged_warning_once_and_resolved_ready_line(stamps):
    with running_node() as (node, client):
        # rclpy's own range check (sync.timeout <= 3600 s) never calls the node's callback
        (res,) = client.set_parameters({'sync.timeout': 1e6})
        assert not res.successful
        (res,) = client.set_parameters({'piston.mass': -1.0})  # the node's validation
        assert not res.successful
        for mass in (2.0, 3.0, 2.0):  # three model changes, same (Table 1) piston inertia
            assert client.set_parameters({'piston.mass': mass})[0].successful
        _roundtrip(client, stamps, _model(piston_mass=2.0))
        client.wait_diagnostics(lambda d: d.get('parameter refusals') == '2')
        log = node.log()
    refused = [line for line in log.splitlines() if 'parameter change refused' in line]
    assert len(refused) == 2, log
    assert 'sync.timeout' in refused[0] and 'piston.mass' in refused[1], log
    assert log.count(PISTON_WARNING) == 1, log
    (ready,) = [line for line in log.splitlines() if 'ready:' in line]
    for topic in topics.INPUTS + topics.OUTPUTS:
        if not topic.name.startswith('/'):
            assert re.search(f'{re.escape(NAMESPACE)}/{topic.name}\\b', ready), ready
    assert ' /diagnostics' in ready, ready


def test_ready_line_shows_remapped_names():
    import rclpy
    from stewart_dynamics.node.node import FeedforwardNode

    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = None
    try:
        remaps = ['platform/pose_setpoint:=/planner/pose',
                  'legs/effort_command:=/leg_effort_controller/commands']
        node = FeedforwardNode(
            argv=[], context=context, namespace=NAMESPACE,
            cli_args=['--ros-args'] + [a for r in remaps for a in ('-r', r)],
        )
        line = node.ready_line(node._subscriptions[:3], node._publishers)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert 'subscribed to /planner/pose, ' in line, line
    assert f'{NAMESPACE}/platform/twist_setpoint' in line, line
    assert ', /leg_effort_controller/commands, /diagnostics' in line, line
    # the motor outputs exist (switchable at run time) and say that they are off by default
    assert f'{NAMESPACE}/motors/feedforward (off: outputs.motor_feedforward)' in line, line
    assert f'{NAMESPACE}/legs/feedforward (off' not in line, line
