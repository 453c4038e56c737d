#!/usr/bin/env bash
# Run the main job (python -m cable_hexapod_planner.ros.main_job; extra arguments go to it) on the
# shipped default config, creating .venv first if needed.  Several processes talk over DDS,
# so discovery is LOCALHOST in a ROS_DOMAIN_ID of its own; ROS logs go to a temporary folder.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/ros_env.sh" LOCALHOST
"$ROOT/.venv/bin/python" -m cable_hexapod_planner.ros.main_job "$@"
