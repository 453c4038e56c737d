#!/usr/bin/env bash
# Run the whole test suite (extra arguments go to pytest), creating .venv first if needed.
# DDS never discovers beyond this process: ROS_AUTOMATIC_DISCOVERY_RANGE=OFF (tests that spawn
# several processes switch to LOCALHOST with their own ROS_DOMAIN_ID, see test/conftest.py),
# and ROS logs go to a temporary folder.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/ros_env.sh" OFF
"$ROOT/.venv/bin/python" -m pytest test "$@"
