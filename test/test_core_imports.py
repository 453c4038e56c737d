"""The planning core imports without ROS: nothing pulls in rclpy."""

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CORE = ['orientation', 'robot', 'feasibility', 'constraints', 'manifold', 'navigation_manifold',
        'conditioned_manifold', 'polytope', 'chart', 'spatial_index', 'atlas', 'costs', 'search', 'path',
        'verification', 'cable_path', 'planner', 'pose_input', 'config', 'trajectory', 'maps',
        'cli', 'cmd_check', 'cmd_plan', 'cmd_map', 'kernels', 'polytope_kernels',
        'atlas_store']


def test_core_modules_import_without_rclpy():
    code = (
        'import importlib, sys\n'
        f'for name in {CORE!r}:\n'
        "    importlib.import_module('cable_hexapod_planner.' + name)\n"
        'import cable_hexapod_planner.cli as cli\n'
        'cli.build_parser()\n'
        "assert 'rclpy' not in sys.modules, 'rclpy was imported'\n"
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get('PYTHONPATH', '')]))
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
