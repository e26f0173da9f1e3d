"""
joint_trajectory_controller's acceptance rules for a JointTrajectory, as a plain Python check.

Transcribed from ``JointTrajectoryController::validate_trajectory_msg`` of ros2_controllers'
jazzy branch (joint_trajectory_controller/src/joint_trajectory_controller.cpp, version 4.42.1),
with ``allow_integration_in_goal_trajectories: false`` and ``allow_partial_joints_goal: false``:

* ``joint_names``: as many as the controller's joints, non-empty, each one of its joints;
* at least one point;
* ``allow_nonzero_velocity_at_trajectory_end: false``: the last point's velocities within float
  epsilon of zero (the chunks of a stream need it ``true``, docs/ros2_control.md);
* a non-zero ``header.stamp``: ``header.stamp + time_from_start`` of the last point not before
  the controller's now;
* ``time_from_start`` strictly increasing;
* per point: ``positions`` of the joints' size, ``velocities`` and ``accelerations`` empty or of
  that size (validate_trajectory_point_field);
* ``effort`` only with an ``effort`` command interface.

Works on rclpy messages and plain objects (attribute access). Returns the list of violations
(empty: JTC accepts the message); the node's values are also required to be finite, which JTC
does not check but a drive needs.
"""

import math

FLOAT_EPSILON = 1.1920928955078125e-07  # std::numeric_limits<float>::epsilon()


def _ns(duration):
    return int(duration.sec) * 1_000_000_000 + int(duration.nanosec)


def jtc_violations(msg, controller_joints, now_ns, has_effort_interface=True,
                   allow_nonzero_velocity_at_trajectory_end=True):
    """Return the rules of validate_trajectory_msg that ``msg`` breaks (module doc)."""
    out = []
    names = list(msg.joint_names)
    if len(names) != len(controller_joints):
        out.append(f'{len(names)} joint names for {len(controller_joints)} controller joints')
    if not names:
        out.append('empty joint names')
    points = list(msg.points)
    if not points:
        return out + ['empty trajectory']
    out += [f'joint {n} is not a controller joint' for n in names if n not in controller_joints]
    if not allow_nonzero_velocity_at_trajectory_end:
        out += [f'end velocity {v} of {n}' for n, v in zip(names, points[-1].velocities)
                if abs(v) > FLOAT_EPSILON]
    start_ns = _ns(msg.header.stamp)
    if start_ns != 0 and start_ns + _ns(points[-1].time_from_start) < now_ns:
        out.append('ends in the past')
    previous = 0
    for i, p in enumerate(points):
        t = _ns(p.time_from_start)
        if i > 0 and t <= previous:
            out.append(f'time_from_start of point {i} not after point {i - 1}')
        previous = t
        if len(p.positions) != len(names):
            out.append(f'point {i}: {len(p.positions)} positions')
        for field in ('velocities', 'accelerations'):
            n = len(getattr(p, field))
            if n not in (0, len(names)):
                out.append(f'point {i}: {n} {field}')
        if len(p.effort) and not has_effort_interface:
            out.append(f'point {i}: effort without an effort command interface')
        for field in ('positions', 'velocities', 'accelerations', 'effort'):
            if not all(math.isfinite(x) for x in getattr(p, field)):
                out.append(f'point {i}: non-finite {field}')
    return out
