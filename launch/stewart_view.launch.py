"""
Bring up the machine to look at (ROS 2 Jazzy): the node, robot_state_publisher and RViz.

* ``stewart_feedforward`` (``feedforward_node``) with ``params_file`` and the robot-state outputs
  on (``outputs.setpoint_joint_states``, ``outputs.markers``);
* ``robot_state_publisher`` with ``robot_description`` generated from the same parameter file by
  ``stewart-dynamics urdf`` (a ``Command`` substitution: the URDF never disagrees with the model),
  fed the node's ``setpoint/joint_states`` (remapped from ``joint_states``), with ``frame_prefix``
  (default empty; e.g. ``setpoint/`` to draw the commanded machine beside the real robot's TF);
* ``rviz2`` with the shipped ``rviz/stewart_view.rviz`` (RobotModel, TF, legs/markers), unless
  ``rviz:=false``.

Arguments: ``namespace``, ``params_file``, ``use_sim_time``, ``frame_prefix``, ``rviz``. Example::

    ros2 launch stewart_dynamics stewart_view.launch.py namespace:=robot

docs/visualization.md says how to run it beside a real robot and how to view a bag.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import Command, LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackagePrefix, FindPackageShare

PACKAGE = 'stewart_dynamics'
NODE_NAME = 'stewart_feedforward'
PLAIN_EXECUTABLE = 'feedforward_node'
URDF_EXECUTABLE = 'stewart-dynamics'
PARAMS_FILE = 'stewart_platform.yaml'
RVIZ_CONFIG = 'stewart_view.rviz'


def generate_launch_description():
    """Return the launch description: five arguments, the node, robot_state_publisher, RViz."""
    namespace = LaunchConfiguration('namespace')
    params_file = LaunchConfiguration('params_file')
    sim_time = ParameterValue(LaunchConfiguration('use_sim_time'), value_type=bool)
    urdf_tool = PathJoinSubstitution(
        [FindPackagePrefix(PACKAGE), 'lib', PACKAGE, URDF_EXECUTABLE]
    )
    robot_description = ParameterValue(
        Command([urdf_tool, ' urdf --params ', params_file]), value_type=str
    )
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='', description='Namespace.'),
        DeclareLaunchArgument(
            'params_file',
            default_value=PathJoinSubstitution([FindPackageShare(PACKAGE), 'config', PARAMS_FILE]),
            description='ROS 2 parameter file of the node (and of the URDF).',
        ),
        DeclareLaunchArgument(
            'use_sim_time', default_value='false', description='Use the /clock topic time.'
        ),
        DeclareLaunchArgument(
            'frame_prefix', default_value='',
            description="robot_state_publisher's frame_prefix (e.g. setpoint/).",
        ),
        DeclareLaunchArgument('rviz', default_value='true', description='Start RViz.'),
        Node(
            package=PACKAGE,
            executable=PLAIN_EXECUTABLE,
            name=NODE_NAME,
            namespace=namespace,
            parameters=[
                params_file,
                {
                    'use_sim_time': sim_time,
                    'outputs.setpoint_joint_states': True,
                    'outputs.markers': True,
                },
            ],
            output='screen',
        ),
        Node(
            package='robot_state_publisher',
            executable='robot_state_publisher',
            namespace=namespace,
            parameters=[{
                'robot_description': robot_description,
                'frame_prefix': LaunchConfiguration('frame_prefix'),
                'use_sim_time': sim_time,
            }],
            remappings=[('joint_states', 'setpoint/joint_states')],
            output='screen',
        ),
        Node(
            package='rviz2',
            executable='rviz2',
            namespace=namespace,
            arguments=[
                '-d', PathJoinSubstitution([FindPackageShare(PACKAGE), 'rviz', RVIZ_CONFIG])
            ],
            parameters=[{'use_sim_time': sim_time}],
            condition=IfCondition(LaunchConfiguration('rviz')),
            output='screen',
        ),
    ])
