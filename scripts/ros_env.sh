# Sourced by run_main.sh and run_tests.sh: create .venv if needed, keep DDS on this machine,
# send ROS logs to a temporary folder removed on exit.  Usage: source ros_env.sh OFF|LOCALHOST
# (LOCALHOST also picks a ROS_DOMAIN_ID of its own from this shell's PID unless one is set).
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/ensure_venv.sh"

unset _ROS_WHEELS_BOOTSTRAP_COMPLETE ROS_LOCALHOST_ONLY
export ROS_AUTOMATIC_DISCOVERY_RANGE="$1"
export ROS_STATIC_PEERS=""
if [ "$1" = LOCALHOST ]; then
    export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( 1 + $$ % 101 ))}"
fi
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
ROS_LOG_DIR="$(mktemp -d "${TMPDIR:-/tmp}/cable_hexapod_ros_log.XXXXXX")"
export ROS_LOG_DIR
trap 'rm -rf "$ROS_LOG_DIR"' EXIT
cd "$ROOT"
