"""
The message definitions a bag embeds: ros2msg schema texts, type hashes and the recorded QoS.

Pure data, no ROS import. :data:`MSGDEFS` holds, per ROS 2 type of the topic table
(:mod:`stewart_dynamics.feedforward.topics`), the rosbag2 schema text: the top-level definition
followed by every dependency as a ``MSG: pkg/Type`` section, so that any rosbag2/MCAP reader
decodes the messages without the message packages. :data:`TYPE_HASHES` are the RIHS01 hashes of the
Jazzy definitions (``type_description_hash`` in metadata.yaml); test/bags/test_bags.py checks both
against rosbags' Jazzy type store.
"""

from __future__ import annotations

from typing import Dict, List, Sequence

from stewart_dynamics.feedforward import topics

__all__ = ['MSGDEFS', 'TYPE_HASHES', 'OFFERED_QOS', 'message_definition']

_SEP = '=' * 80 + '\n'

_DEF = {
    'std_msgs/Header': 'builtin_interfaces/Time stamp\nstring frame_id\n',
    'builtin_interfaces/Time': 'int32 sec\nuint32 nanosec\n',
    'builtin_interfaces/Duration': 'int32 sec\nuint32 nanosec\n',
    'geometry_msgs/Pose': 'geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n',
    'geometry_msgs/Point': 'float64 x\nfloat64 y\nfloat64 z\n',
    'geometry_msgs/Quaternion': 'float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n',
    'geometry_msgs/Vector3': 'float64 x\nfloat64 y\nfloat64 z\n',
    'geometry_msgs/Twist': 'geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n',
    'geometry_msgs/Accel': 'geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n',
    'geometry_msgs/Transform': (
        'geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n'
    ),
    'trajectory_msgs/MultiDOFJointTrajectoryPoint': (
        'geometry_msgs/Transform[] transforms\ngeometry_msgs/Twist[] velocities\n'
        'geometry_msgs/Twist[] accelerations\nbuiltin_interfaces/Duration time_from_start\n'
    ),
    'std_msgs/MultiArrayLayout': 'std_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n',
    'std_msgs/MultiArrayDimension': 'string label\nuint32 size\nuint32 stride\n',
    'trajectory_msgs/JointTrajectoryPoint': (
        'float64[] positions\nfloat64[] velocities\nfloat64[] accelerations\nfloat64[] effort\n'
        'builtin_interfaces/Duration time_from_start\n'
    ),
}


def _msgdef(top: str, deps: Sequence[str]) -> str:
    return top + ''.join(f'{_SEP}MSG: {d}\n{_DEF[d]}' for d in deps)


#: ros2msg schema text per ROS 2 type (top-level definition, then every dependency).
MSGDEFS: Dict[str, str] = {
    topics.POSE.type: _msgdef(
        'std_msgs/Header header\ngeometry_msgs/Pose pose\n',
        [
            'std_msgs/Header',
            'builtin_interfaces/Time',
            'geometry_msgs/Pose',
            'geometry_msgs/Point',
            'geometry_msgs/Quaternion',
        ],
    ),
    topics.TWIST.type: _msgdef(
        'std_msgs/Header header\ngeometry_msgs/Twist twist\n',
        [
            'std_msgs/Header',
            'builtin_interfaces/Time',
            'geometry_msgs/Twist',
            'geometry_msgs/Vector3',
        ],
    ),
    topics.ACCEL.type: _msgdef(
        'std_msgs/Header header\ngeometry_msgs/Accel accel\n',
        [
            'std_msgs/Header',
            'builtin_interfaces/Time',
            'geometry_msgs/Accel',
            'geometry_msgs/Vector3',
        ],
    ),
    topics.TRAJECTORY.type: _msgdef(
        'std_msgs/Header header\nstring[] joint_names\n'
        'trajectory_msgs/MultiDOFJointTrajectoryPoint[] points\n',
        [
            'std_msgs/Header',
            'builtin_interfaces/Time',
            'trajectory_msgs/MultiDOFJointTrajectoryPoint',
            'geometry_msgs/Transform',
            'geometry_msgs/Vector3',
            'geometry_msgs/Quaternion',
            'geometry_msgs/Twist',
            'builtin_interfaces/Duration',
        ],
    ),
    topics.JOINT_STATE.type: _msgdef(
        'std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n'
        'float64[] effort\n',
        ['std_msgs/Header', 'builtin_interfaces/Time'],
    ),
    topics.EFFORT_COMMAND.type: _msgdef(
        'std_msgs/MultiArrayLayout layout\nfloat64[] data\n',
        ['std_msgs/MultiArrayLayout', 'std_msgs/MultiArrayDimension'],
    ),
    topics.LEG_TRAJECTORY.type: _msgdef(
        'std_msgs/Header header\nstring[] joint_names\n'
        'trajectory_msgs/JointTrajectoryPoint[] points\n',
        [
            'std_msgs/Header',
            'builtin_interfaces/Time',
            'trajectory_msgs/JointTrajectoryPoint',
            'builtin_interfaces/Duration',
        ],
    ),
}

#: RIHS01 type hashes of the Jazzy definitions (metadata.yaml ``type_description_hash``; rosbags
#: checks them against the embedded schemas).
TYPE_HASHES: Dict[str, str] = {
    topics.POSE.type: 'RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8',
    topics.TWIST.type: 'RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64',
    topics.ACCEL.type: 'RIHS01_ef1df9eabae0a708cc049a061ebcddc4e2a5f745730100ba680e086a9698b165',
    topics.TRAJECTORY.type: (
        'RIHS01_3a18fd095292a65cfde8833c72985a30af981f3ec44494655c6267262b443a4a'
    ),
    topics.JOINT_STATE.type: (
        'RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e'
    ),
    topics.EFFORT_COMMAND.type: (
        'RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f'
    ),
    topics.LEG_TRAJECTORY.type: (
        'RIHS01_179b33eba59d676f6d967ac71fe35e7ca2f64b2f3928f4a018cec115e213796e'
    ),
}

#: QoS recorded in metadata.yaml for every topic: RELIABLE, VOLATILE, KEEP_LAST 1000 (what a
#: recorder would have offered; what the node uses is up to the node).
OFFERED_QOS: List[dict] = [
    {
        'history': 'keep_last',
        'depth': 1000,
        'reliability': 'reliable',
        'durability': 'volatile',
        'deadline': {'sec': 9223372036, 'nsec': 854775807},
        'lifespan': {'sec': 9223372036, 'nsec': 854775807},
        'liveliness': 'automatic',
        'liveliness_lease_duration': {'sec': 9223372036, 'nsec': 854775807},
        'avoid_ros_namespace_conventions': False,
    }
]


def message_definition(msgtype: str) -> tuple[str, str]:
    """
    Return ``(schema text, RIHS01 hash)`` of ``msgtype``: :data:`MSGDEFS`, else rosbags' store.

    The fallback serves the types the robot-state outputs write (``visualization_msgs/msg/
    MarkerArray``, ``std_msgs/msg/String``), whose definitions rosbags holds; raises KeyError for
    a type neither knows.
    """
    if msgtype in MSGDEFS:
        return MSGDEFS[msgtype], TYPE_HASHES[msgtype]
    from stewart_dynamics.bags.cdr.layout import typestore

    store = typestore()  # the codec's one cached Jazzy store
    if msgtype not in store.fielddefs:
        raise KeyError(msgtype)
    return store.generate_msgdef(msgtype, ros_version=2)[0], store.hash_rihs01(msgtype)
