"""
Session-wide test setup for stewart_dynamics.

A unique ROS_DOMAIN_ID is put into os.environ at import time (before any
test imports rclpy), so that in-process rclpy and subprocess nodes started by
the same pytest session share one DDS domain, while parallel sessions on the
same machine (e.g. `make test` and `colcon test`) do not see each other.

It also registers the ``regression`` marker. A test with it compares the package with its own
earlier output (the golden bag bags/paper_feedforward): it detects a change, not an error. The
physics is checked against independent formulations (test/reference_model.py). ``pytest -m
regression`` runs the regression tests alone, ``-m 'not regression'`` the others.
"""

import os

_MARKER = '_STEWART_DYNAMICS_TEST_DOMAIN_SET'

if os.environ.get(_MARKER) != str(os.getpid()):
    # Domain ids 100..199: valid for Fast DDS (0..232) and away from 0.
    os.environ['ROS_DOMAIN_ID'] = str(100 + os.getpid() % 100)
    os.environ[_MARKER] = str(os.getpid())


def pytest_configure(config):
    """Register the markers used by the suite."""
    config.addinivalue_line(
        'markers',
        "regression: compares with the package's own earlier output (the golden bag), "
        'not with an independent model',
    )
