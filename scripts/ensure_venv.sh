#!/usr/bin/env bash
# Create or refresh the project's virtual environment at <repo>/.venv.
#
# Idempotent and fast when up to date: a stamp file records a hash of
# requirements.txt, setup.py, the repo path and the interpreter; only when it
# differs (or the venv is missing/broken) are requirements reinstalled and the
# package installed in editable mode.  Quiet unless it has to install (one
# status line on stderr) or fails (the install log's tail on stderr).
#
# Interpreter: $PYTHON if set, else python3.11 (the ROS 2 Jazzy wheels are
# built for CPython 3.11).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
STAMP="$VENV/.cable_hexapod_planner.stamp"
PY="${PYTHON:-python3.11}"

# A guard variable of the ROS wheels' bootstrapper (it re-execs Python with
# LD_LIBRARY_PATH set): inherited from another venv's process it would stop
# this venv's Python from setting up its own library path.
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE

if ! command -v "$PY" >/dev/null 2>&1; then
    echo "ensure_venv: '$PY' not found; install Python 3.11 or set PYTHON=/path/to/python3.11" >&2
    exit 1
fi

want_stamp() {
    {
        echo "root=$ROOT"
        "$PY" -c 'import sys; print(sys.version)'
        sha256sum "$ROOT/requirements.txt" "$ROOT/setup.py"
    } | sha256sum | cut -d' ' -f1
}

venv_ok() {
    [ -x "$VENV/bin/python" ] &&
        "$VENV/bin/python" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' >/dev/null 2>&1
}

WANT="$(want_stamp)"
if venv_ok && [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$WANT" ]; then
    exit 0
fi

mkdir -p "$VENV"
# Serialise concurrent runs (e.g. run_tests.sh and run_main.sh started together).
exec 9>"$VENV/.ensure_venv.lock"
if command -v flock >/dev/null 2>&1; then
    flock 9
fi
# Another run may have finished the job while we waited.
if venv_ok && [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$(want_stamp)" ]; then
    exit 0
fi

LOG="$VENV/.ensure_venv.log"
echo "ensure_venv: installing dependencies into $VENV (first run takes a few minutes; log: $LOG)" >&2
rm -f "$STAMP"
fail() {
    echo "ensure_venv: FAILED: $1 (last lines of $LOG follow)" >&2
    tail -n 40 "$LOG" >&2
    exit 1
}
{
    if ! venv_ok; then
        # keep the lock and log files, remove everything else of a broken venv
        find "$VENV" -mindepth 1 -maxdepth 1 ! -name .ensure_venv.lock ! -name .ensure_venv.log -exec rm -rf {} +
        "$PY" -m venv "$VENV"
    fi
} >"$LOG" 2>&1 || fail "could not create the venv with $PY"

PIP=("$VENV/bin/python" -m pip --disable-pip-version-check --no-input)
"${PIP[@]}" install -r "$ROOT/requirements.txt" >>"$LOG" 2>&1 ||
    fail "pip install -r requirements.txt"
# --use-pep517: without it pip (with setuptools+wheel present and no
# pyproject.toml) falls back to `setup.py develop`, which honours setup.cfg's
# [develop] script_dir (console scripts would land in .venv/lib/..., not in
# .venv/bin) and ignores the package_dir mapping of config/.
"${PIP[@]}" install --no-build-isolation --use-pep517 --no-deps -e "$ROOT" >>"$LOG" 2>&1 ||
    fail "pip install -e ."
"${PIP[@]}" check >>"$LOG" 2>&1 || fail "pip check"
# numba compiles the kernels on first use and caches them in the package's __pycache__: one
# plan of the shipped default config, timed and checked, compiles every kernel the main job
# calls (about 40 s), so that the node's first request is as fast as the next.  Only a speed-up:
# if it fails, the kernels compile on first use and the tests say what is wrong.
"$VENV/bin/cable-hexapod-planner" plan --start q1 --goal q2 --output "$VENV/.warm_up_path.json" \
    >>"$LOG" 2>&1 ||
    echo "ensure_venv: warning: the plan that compiles the kernels failed (see $LOG)" >&2

want_stamp >"$STAMP"
