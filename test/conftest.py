"""Session-wide test setup for stewart_dynamics.

A unique ROS_DOMAIN_ID is put into os.environ at import time (before any
test imports rclpy), so that in-process rclpy and subprocess nodes started by
the same pytest session share one DDS domain, while parallel sessions on the
same machine (e.g. `make test` and `colcon test`) do not see each other.
"""

import os

_MARKER = '_STEWART_DYNAMICS_TEST_DOMAIN_SET'

if os.environ.get(_MARKER) != str(os.getpid()):
    # Domain ids 100..199: valid for Fast DDS (0..232) and away from 0.
    os.environ['ROS_DOMAIN_ID'] = str(100 + os.getpid() % 100)
    os.environ[_MARKER] = str(os.getpid())
