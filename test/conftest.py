"""
Session-wide DDS isolation of the test suite.

Set in ``os.environ`` at import time, before any test imports rclpy, so that the in-process rclpy
clients and the node subprocesses of one pytest session share one DDS domain and nothing else:

* ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``: discovery stays on this machine (without it, a
  session could discover, and talk to, a node on another host of the same network and domain);
  ``ROS_STATIC_PEERS`` is removed for the same reason.
* ``ROS_DOMAIN_ID``: one per session, derived from the pid over the valid Fast DDS range 0..232
  (the ports of a domain id above 232 overflow), without 0 (every ROS process that sets nothing)
  and 77 (the benchmarks' default). Whether a domain is already in use cannot be checked before
  joining it, so two sessions can still draw the same id (1 in 231 for two sessions); the
  namespace below keeps them apart then.
* ``STEWART_TEST_NAMESPACE``: a namespace unique to the session (``/stewart_test_<pid>``); every
  DDS test runs its node and client in it (test/support/node_helpers.py), so even two sessions on
  one domain do not see each other's topics or parameter services.

It also registers the markers: ``regression`` (a test that compares the package with its own
earlier output, the golden bag bags/paper_feedforward: it detects a change, not an error; the
physics is checked against independent formulations, test/support/reference_model.py; ``pytest -m
regression`` runs them alone, ``-m 'not regression'`` the others) and the ROS 2 linter markers
``linter``, ``flake8`` and ``pep257`` of test_flake8.py and test_pep257.py.
"""

import os
from pathlib import Path
import sys

#: The suite's shared helpers (reference models, bag shapes, DDS helpers) import by their names.
SUPPORT = str(Path(__file__).resolve().parent / 'support')
if SUPPORT not in sys.path:
    sys.path.insert(0, SUPPORT)

_MARKER = '_STEWART_DYNAMICS_TEST_DOMAIN_SET'
#: Domain ids a session may draw: Fast DDS's valid range without 0 and 77 (see above).
DOMAIN_IDS = tuple(d for d in range(0, 233) if d not in (0, 77))

if os.environ.get(_MARKER) != str(os.getpid()):
    os.environ['ROS_DOMAIN_ID'] = str(DOMAIN_IDS[os.getpid() % len(DOMAIN_IDS)])
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_STATIC_PEERS', None)  # static peers would reach beyond localhost
    os.environ['STEWART_TEST_NAMESPACE'] = f'/stewart_test_{os.getpid()}'
    os.environ[_MARKER] = str(os.getpid())


def pytest_configure(config):
    """Register the markers used by the suite."""
    config.addinivalue_line(
        'markers',
        "regression: compares with the package's own earlier output (the golden bag), "
        'not with an independent model',
    )
    for name in ('linter', 'flake8', 'pep257'):
        config.addinivalue_line('markers', f'{name}: ROS 2 code style check (ament_{name})')
