#!/usr/bin/env bash
# Make the README figures in docs/figures/: C-space maps (as Figs. 7 and 8 of Bohigas et al.)
# and tension envelopes of the paper's queries, planned by this package:
#   Robot 1, slice p = [0, 0, 0.35] m, sigma = 34 deg:  q_s -> q_g
#   Robot 2, sphere of Eq. 16:                          q1 -> q2 -> q3
#   Robot 2 among obstacles (robot2_obstacles.yaml):   q2 -> q3, old and new path
# Usage: bash docs/make_figures.sh [RESOLUTION]   (default 600: a 600 x 300 grid per map)
# Headless (matplotlib Agg); the path.json files go to a temporary folder.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
RES="${1:-600}"
OUT="$ROOT/docs/figures"
bash "$ROOT/scripts/ensure_venv.sh"
CLI="$ROOT/.venv/bin/cable-hexapod-planner"
export MPLBACKEND=Agg
TMP="$(mktemp -d "${TMPDIR:-/tmp}/cable_hexapod_figures.XXXXXX")"
trap 'rm -rf "$TMP"' EXIT
mkdir -p "$OUT"

R1="$ROOT/config/robot1_slice.yaml"
"$CLI" plan --config "$R1" --start q_s --goal q_g --atlas --output "$TMP/robot1_qs_qg.json"
"$CLI" map --config "$R1" --resolution "$RES" --path "$TMP/robot1_qs_qg.json" --straight --atlas \
    --out "$OUT/robot1_qs_qg_map.png" --envelope "$OUT/robot1_qs_qg_envelope.png"

R2="$ROOT/config/robot2_sphere.yaml"
"$CLI" plan --config "$R2" --start q1 --goal q2 --atlas --output "$TMP/robot2_q1_q2.json"
"$CLI" plan --config "$R2" --start q2 --goal q3 --atlas --output "$TMP/robot2_q2_q3.json"
"$CLI" map --config "$R2" --resolution "$RES" --path "$TMP/robot2_q1_q2.json" --path "$TMP/robot2_q2_q3.json" \
    --straight --atlas --out "$OUT/robot2_q1_q2_q3_map.png" --envelope "$OUT/robot2_q1_q2_q3_envelope.png"

# Robot 2 among obstacles (config/robot2_obstacles.yaml): today's q2 -> q3 path (planned without
# the obstacles) crosses the probe; the collision-aware path goes round it; q4 is walled off
R2O="$ROOT/config/robot2_obstacles.yaml"
"$CLI" plan --config "$R2O" --start q2 --goal q3 --output "$TMP/robot2_obstacles_q2_q3.json"
"$CLI" map --config "$R2O" --resolution "$RES" --path "$TMP/robot2_q2_q3.json" \
    --path "$TMP/robot2_obstacles_q2_q3.json" --straight \
    --out "$OUT/robot2_obstacles_q2_q3_map.png" --envelope "$OUT/robot2_obstacles_q2_q3_envelope.png"
