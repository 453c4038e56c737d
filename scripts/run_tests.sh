#!/usr/bin/env bash
# Run the whole test suite (extra arguments go to pytest), creating .venv first if needed.
# DDS never discovers beyond this process: ROS_AUTOMATIC_DISCOVERY_RANGE=OFF
# (tests that spawn several processes switch to LOCALHOST with their own
# ROS_DOMAIN_ID, see test/conftest.py), and ROS logs go to a temporary folder.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/ensure_venv.sh"

unset _ROS_WHEELS_BOOTSTRAP_COMPLETE ROS_LOCALHOST_ONLY
export ROS_AUTOMATIC_DISCOVERY_RANGE=OFF
export ROS_STATIC_PEERS=""
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
ROS_LOG_DIR="$(mktemp -d "${TMPDIR:-/tmp}/cable_hexapod_ros_log.XXXXXX")"
export ROS_LOG_DIR
trap 'rm -rf "$ROS_LOG_DIR"' EXIT

cd "$ROOT"
"$ROOT/.venv/bin/python" -m pytest test "$@"
