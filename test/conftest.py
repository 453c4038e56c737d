"""
Test-wide ROS 2 environment: no DDS discovery beyond this machine.

Executed by pytest before any test module is imported, so the variables below
are in os.environ before anything imports rclpy:

* ROS_AUTOMATIC_DISCOVERY_RANGE=OFF: a test inside one process talks only to
  itself; DDS's default range multicasts off the machine and is never used.
* ROS_LOG_DIR: a temporary folder, removed at exit.
* ROS_DOMAIN_ID: one of this run's own (derived from the PID).

Tests that spawn several processes which must talk to each other use
``ros_multiprocess_env()`` (a plain function, importable with
``from conftest import ros_multiprocess_env``) or the fixture of the same name
(which yields the dict): LOCALHOST discovery in a unique ROS_DOMAIN_ID.
"""
import atexit
import itertools
import os
import shutil
import tempfile

from cable_hexapod_planner.ros.environment import local_environment
import pytest

_ROS_LOG_DIR = tempfile.mkdtemp(prefix='cable_hexapod_ros_log_')
atexit.register(shutil.rmtree, _ROS_LOG_DIR, ignore_errors=True)

# Valid DDS domain ids on Linux: 0..101 (ports stay below the ephemeral range).
_BASE_DOMAIN_ID = 1 + os.getpid() % 101
_domain_counter = itertools.count()

os.environ.update(local_environment('OFF', _BASE_DOMAIN_ID), ROS_LOG_DIR=_ROS_LOG_DIR)


def ros_multiprocess_env(base=None):
    """
    Return an environment dict for processes that must discover each other.

    A copy of ``base`` (default: os.environ) with LOCALHOST discovery, no
    static peers, a temporary ROS_LOG_DIR and a ROS_DOMAIN_ID in 1..101 that
    differs from this process's own and from earlier calls (derived from the
    PID, so concurrent test runs are unlikely to share it).  Give every
    process of one test the same dict.
    """
    n = next(_domain_counter)
    domain_id = 1 + (_BASE_DOMAIN_ID + 37 * (n + 1)) % 101
    env = local_environment('LOCALHOST', domain_id, base)
    env['ROS_LOG_DIR'] = _ROS_LOG_DIR
    return env


@pytest.fixture(name='ros_multiprocess_env')
def _ros_multiprocess_env_fixture():
    """Return the dict of ``ros_multiprocess_env()`` for one test."""
    return ros_multiprocess_env()
