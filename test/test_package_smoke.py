"""
Quick checks that the package is installed and usable.

Marked ``colcon_smoke``: test/test_colcon.py runs exactly these under
``colcon test`` in a fresh workspace.  They run in the normal suite too.
"""
import importlib.metadata
import os
from pathlib import Path
import subprocess
import sys
import sysconfig
import textwrap

import pytest
import yaml

pytestmark = pytest.mark.colcon_smoke

PACKAGE = 'cable_hexapod_planner'
CONSOLE_SCRIPTS = {
    'cable-hexapod-planner': 'cable_hexapod_planner.cli.main:main',
    'cable-hexapod-planner-node': 'cable_hexapod_planner.ros.node:main',
    'cable-hexapod-plan': 'cable_hexapod_planner.ros.client:main',
}
CONFIGS = ('robot1_slice.yaml', 'robot2_sphere.yaml')


def _colcon_prefix():
    """Return the colcon install prefix holding this package, if we run under one."""
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        marker = Path(prefix, 'share', 'ament_index', 'resource_index',
                      'packages', PACKAGE)
        if prefix and marker.is_file():
            return Path(prefix)
    return None


def test_package_and_every_subpackage_import():
    import cable_hexapod_planner
    root = Path(cable_hexapod_planner.__path__[0])
    subpackages = sorted(p.parent.name for p in root.glob('*/__init__.py'))
    assert {'model', 'manifold', 'atlas', 'planning', 'ros', 'cli', 'viz', 'files'} <= set(
        subpackages)
    for sub in subpackages:
        module = importlib.import_module(f'{PACKAGE}.{sub}')
        assert module.__doc__, f'{sub}/__init__.py says what lives there'


def test_console_scripts_declared():
    eps = {ep.name: ep.value
           for ep in importlib.metadata.distribution(PACKAGE).entry_points
           if ep.group == 'console_scripts'}
    for name, target in CONSOLE_SCRIPTS.items():
        assert eps.get(name) == target, (name, eps)


def test_console_scripts_installed():
    prefix = _colcon_prefix()
    if prefix is not None:
        # where `ros2 run cable_hexapod_planner <exe>` looks (setup.cfg)
        script_dir = prefix / 'lib' / PACKAGE
    else:
        script_dir = Path(sysconfig.get_path('scripts'))
    for name in CONSOLE_SCRIPTS:
        exe = script_dir / name
        assert exe.is_file() and os.access(exe, os.X_OK), f'{exe} missing'


def _config_candidates(name):
    """Where a shipped config is, per install mode (see setup.py)."""
    import cable_hexapod_planner
    here = Path(cable_hexapod_planner.__path__[0]).resolve()
    return [here / 'config' / name,          # pip install ., colcon build
            here.parent / 'config' / name]   # source tree, pip install -e


@pytest.mark.parametrize('name', CONFIGS)
def test_config_reachable(name):
    found = [p for p in _config_candidates(name) if p.is_file()]
    assert found, f'{name} in none of {_config_candidates(name)}'
    assert isinstance(yaml.safe_load(found[0].read_text()), dict)


@pytest.mark.parametrize('name', CONFIGS)
def test_shipped_config_path(name):
    from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
    path = Path(shipped_config_path(name))
    assert path.is_file() and path.name == name
    assert load_config(path).queries, 'a shipped config names its query poses'


def test_rclpy_context_and_node():
    """
    The rclpy library loads with the FastDDS RMW and makes a node, discovery OFF.

    In a subprocess, so this test process never imports rclpy (other tests
    assert that the planning core works without it).
    """
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'OFF'
    code = textwrap.dedent('''
        import os
        import rclpy
        from rclpy.context import Context
        assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'OFF'
        import std_srvs.srv, nav_msgs.msg, geometry_msgs.msg  # noqa
        import trajectory_msgs.msg, std_msgs.msg, diagnostic_msgs.msg  # noqa
        ctx = Context()
        rclpy.init(context=ctx)
        try:
            node = rclpy.create_node('cable_hexapod_smoke', context=ctx)
            assert node.get_name() == 'cable_hexapod_smoke'
            print(rclpy.get_rmw_implementation_identifier())
            node.destroy_node()
        finally:
            rclpy.shutdown(context=ctx)
    ''')
    out = subprocess.run([sys.executable, '-c', code], env=dict(os.environ),
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.strip().splitlines()[-1] == 'rmw_fastrtps_cpp'
