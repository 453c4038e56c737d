#!/usr/bin/env bash
# Run the main job (python -m cable_hexapod_planner.main_job; extra arguments
# go to it) on the shipped default config, creating .venv first if needed.
# DDS discovery stays on this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)
# in a ROS_DOMAIN_ID of its own (derived from this shell's PID unless
# ROS_DOMAIN_ID is already set), and ROS logs go to a temporary folder.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/ensure_venv.sh"

unset _ROS_WHEELS_BOOTSTRAP_COMPLETE ROS_LOCALHOST_ONLY
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_STATIC_PEERS=""
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( 1 + $$ % 101 ))}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
ROS_LOG_DIR="$(mktemp -d "${TMPDIR:-/tmp}/cable_hexapod_ros_log.XXXXXX")"
export ROS_LOG_DIR
trap 'rm -rf "$ROS_LOG_DIR"' EXIT

cd "$ROOT"
"$ROOT/.venv/bin/python" -m cable_hexapod_planner.main_job "$@"
