"""
Vectorised CDR codec for the fixed-layout messages of the bag tools (NumPy, many messages at once).

The format is ROS 2 Jazzy's serialised message as rosbag2 stores it and Fast DDS puts it on the
wire: a 4-byte encapsulation header (``00 01 00 00``: plain CDR, XCDR1, little endian) followed by
the fields, every primitive aligned to its own size (8 at most) counted from the end of the header;
strings are a uint32 length that includes the terminating NUL, the bytes and the NUL; sequences a
uint32 count and the elements (a float64 sequence is 8-aligned only when it is not empty); up to 3
padding bytes may follow the last field.

Decoding groups the messages of a batch by byte length and then by *layout* (every string length
and sequence count, and so every field offset). Inside a group the offsets are the same for all
messages, so each field is one strided NumPy copy over the group; strings (frame ids, joint names)
are decoded once per distinct value. A message that does not fit (big endian, a malformed or
unusual layout, more than ``MAX_LAYOUTS`` layouts of one length) goes to the library:
``rosbags``' ``deserialize_cdr`` (Jazzy type store) decodes it, its ``serialize_cdr`` writes it
back canonically and that is read by the same layout code, so the arrays are the same either way.
Encoding builds one template per layout with ``rosbags``' serializer (zeros in the numbers) and
fills the numbers of all messages of the layout with NumPy.

Shapes are batch first (N messages). Stamps and durations become int64 nanoseconds
(``sec * 10**9 + nanosec``; on encoding ``sec = ns // 10**9`` and ``nanosec = ns % 10**9``, so
``sec`` must fit int32). The codec moves numbers and does not interpret them: no frames, units,
quaternion normalisation or finiteness checks; NaN and inf (any bit pattern) are carried bit for
bit. Strings are UTF-8 and returned as ``str`` in object arrays (one shared object per distinct
value).

Modules: :mod:`.batches` (the containers), :mod:`.layout` (walking one message, moving a field of
many), :mod:`.decoding` (:func:`decode`, :data:`FAST_TYPES`) and :mod:`.encoding` (the
``encode_*`` functions). Everything public is re-exported here.
"""

from stewart_dynamics.bags.cdr.batches import (
    AccelStampedBatch, Float64MultiArrayBatch, JointStateBatch, MultiDOFJointTrajectoryBatch,
    PoseStampedBatch, Ragged, TwistStampedBatch,
)
from stewart_dynamics.bags.cdr.decoding import decode, FAST_TYPES
from stewart_dynamics.bags.cdr.encoding import (
    encode, encode_accel_stamped, encode_float64_multi_array, encode_joint_state,
    encode_joint_trajectory, encode_messages, encode_multidof_joint_trajectory,
    encode_pose_stamped, encode_twist_stamped, JOINT_TRAJECTORY_TYPE, new_message,
)
from stewart_dynamics.bags.cdr.layout import CdrError, split_rows, typestore

__all__ = [
    'CdrError', 'Ragged', 'PoseStampedBatch', 'TwistStampedBatch', 'AccelStampedBatch',
    'JointStateBatch', 'Float64MultiArrayBatch', 'MultiDOFJointTrajectoryBatch', 'FAST_TYPES',
    'decode', 'encode', 'encode_pose_stamped', 'encode_twist_stamped', 'encode_accel_stamped',
    'encode_joint_state', 'encode_float64_multi_array', 'encode_multidof_joint_trajectory',
    'split_rows', 'typestore', 'new_message', 'encode_messages', 'encode_joint_trajectory',
    'JOINT_TRAJECTORY_TYPE',
]
