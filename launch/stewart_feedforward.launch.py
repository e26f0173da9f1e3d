"""
Launch the ``stewart_feedforward`` node with the package's parameter file (ROS 2 Jazzy).

Arguments: ``namespace`` (default empty), ``params_file`` (default the installed
``config/stewart_platform.yaml``, keyed ``/**/stewart_feedforward:`` so that it applies in any
namespace), ``use_sim_time`` (default false) and ``managed`` (default false: the plain
``feedforward_node``; true: ``feedforward_lifecycle_node``, a managed node that starts unconfigured
and that a lifecycle manager configures and activates). Example::

    ros2 launch stewart_dynamics stewart_feedforward.launch.py namespace:=robot use_sim_time:=true

Remap the topics with ``remappings`` in a copy of this file (docs/ros2_control.md shows the remap
of ``legs/effort_command`` to a ``forward_command_controller``).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import LifecycleNode, Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'stewart_dynamics'
NODE_NAME = 'stewart_feedforward'
PLAIN_EXECUTABLE = 'feedforward_node'
MANAGED_EXECUTABLE = 'feedforward_lifecycle_node'
PARAMS_FILE = 'stewart_platform.yaml'


def generate_launch_description():
    """Return the launch description: four arguments, the plain or the managed node."""
    namespace = LaunchConfiguration('namespace')
    managed = LaunchConfiguration('managed')
    parameters = [
        LaunchConfiguration('params_file'),
        {'use_sim_time': ParameterValue(LaunchConfiguration('use_sim_time'), value_type=bool)},
    ]
    common = {
        'package': PACKAGE,
        'name': NODE_NAME,
        'namespace': namespace,
        'parameters': parameters,
        'output': 'screen',
    }
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='', description='Node namespace.'),
        DeclareLaunchArgument(
            'params_file',
            default_value=PathJoinSubstitution([FindPackageShare(PACKAGE), 'config', PARAMS_FILE]),
            description='ROS 2 parameter file of the node.',
        ),
        DeclareLaunchArgument(
            'use_sim_time', default_value='false', description='Use the /clock topic time.'
        ),
        DeclareLaunchArgument(
            'managed', default_value='false', description='Start the lifecycle (managed) node.'
        ),
        Node(executable=PLAIN_EXECUTABLE, condition=UnlessCondition(managed), **common),
        LifecycleNode(executable=MANAGED_EXECUTABLE, condition=IfCondition(managed), **common),
    ])
