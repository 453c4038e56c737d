"""
The ROS 2 environment of every process here: DDS discovery never leaves this machine.

DDS's default discovery range multicasts off the machine, which is not allowed: one process
alone runs with ``ROS_AUTOMATIC_DISCOVERY_RANGE=OFF``, processes that must find each other with
``LOCALHOST`` in a ROS_DOMAIN_ID of their own; no static peers, the FastDDS middleware by
default.  ``scripts/ros_env.sh`` does the same for the shell commands of the README.  No rclpy
import here: the environment must be set before rclpy loads.
"""

from __future__ import annotations

from collections.abc import Mapping
import os

DISCOVERY_RANGES = ('OFF', 'LOCALHOST')
#: valid DDS domain ids on Linux whose ports stay below the ephemeral range
DOMAIN_IDS = range(1, 102)


def local_environment(discovery: str, domain_id: int | None = None,
                      base: Mapping[str, str] | None = None) -> dict[str, str]:
    """
    Return a copy of ``base`` (default: os.environ) with discovery kept on this machine.

    ``domain_id`` None keeps the base's ROS_DOMAIN_ID, or picks one from the PID.
    """
    if discovery not in DISCOVERY_RANGES:
        raise ValueError(f'discovery must be one of {DISCOVERY_RANGES}, got {discovery!r}')
    env = dict(os.environ if base is None else base)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = discovery
    env['ROS_STATIC_PEERS'] = ''
    env.pop('ROS_LOCALHOST_ONLY', None)
    if domain_id is not None:
        if domain_id not in DOMAIN_IDS:
            raise ValueError(f'ROS_DOMAIN_ID must be in 1..101, got {domain_id}')
        env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 101))
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    return env
