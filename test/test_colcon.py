"""
Packaging: a wheel carries the configs; colcon builds and tests the package.

test_colcon_build_and_test: the package builds and tests under colcon in a
fresh workspace.

Copies the package into <tmp>/src/cable_hexapod_planner, then, with the
venv's colcon (colcon-common-extensions + ros-jazzy-ament-package):
``colcon build``, ``colcon test --pytest-args -m colcon_smoke`` (only the
quick smoke tests, never this file again) and ``colcon test-result
--verbose``, which must report tests and no failures.
"""
import os
from pathlib import Path
import re
import shutil
import subprocess
import sys
import time

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = 'cable_hexapod_planner'
BIN = Path(sys.executable).parent
COLCON = BIN / 'colcon'

COPY_IGNORE = shutil.ignore_patterns(
    '.git', '.venv', 'build', 'install', 'log', '*.egg-info', '__pycache__',
    '.pytest_cache', '*.pyc', '.ci')


def _run(cmd, cwd, env, timeout):
    t0 = time.monotonic()
    out = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True,
                         text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    elapsed = time.monotonic() - t0
    print(f'$ {" ".join(map(str, cmd))}  ({elapsed:.1f} s, rc={out.returncode})')
    return out


def _tail(out, n=60):
    text = (out.stdout or '') + (out.stderr or '')
    return '\n'.join(text.splitlines()[-n:])


def test_colcon_build_and_test(tmp_path):
    assert COLCON.is_file(), f'{COLCON} missing: pip install -r requirements.txt'
    ws = tmp_path / 'ws'
    src = ws / 'src' / PACKAGE
    shutil.copytree(ROOT, src, ignore=COPY_IGNORE, symlinks=True)

    env = dict(os.environ)
    for var in ('AMENT_PREFIX_PATH', 'COLCON_PREFIX_PATH', 'PYTHONPATH',
                'CMAKE_PREFIX_PATH', 'PYTEST_ADDOPTS'):
        env.pop(var, None)
    env['COLCON_HOME'] = str(tmp_path / 'colcon_home')  # no user defaults
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'OFF'
    env['ROS_LOG_DIR'] = str(tmp_path / 'ros_log')
    env['PATH'] = str(BIN) + os.pathsep + env.get('PATH', '')
    handlers = ['--event-handlers', 'desktop_notification-']

    t0 = time.monotonic()
    build = _run([COLCON, 'build', *handlers], ws, env, timeout=600)
    assert build.returncode == 0, _tail(build)

    install = ws / 'install' / PACKAGE
    for exe in ('cable-hexapod-planner', 'cable-hexapod-planner-node',
                'cable-hexapod-plan'):
        assert (install / 'lib' / PACKAGE / exe).is_file(), exe
    share = install / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / PACKAGE).is_file()
    assert (share / PACKAGE / 'package.xml').is_file()
    assert (share / PACKAGE / 'config' / 'robot2_sphere.yaml').is_file()
    site = install / 'lib' / f'python{sys.version_info[0]}.{sys.version_info[1]}' / 'site-packages'
    assert (site / PACKAGE / 'config' / 'robot2_sphere.yaml').is_file()
    for sub in _subpackages():
        assert (site / PACKAGE / sub / '__init__.py').is_file(), sub

    test = _run([COLCON, 'test', *handlers, '--pytest-args', '-m', 'colcon_smoke'],
                ws, env, timeout=600)
    assert test.returncode == 0, _tail(test)

    result = _run([COLCON, 'test-result', '--verbose', '--test-result-base',
                   'build'], ws, env, timeout=120)
    elapsed = time.monotonic() - t0
    print(f'colcon build + test + test-result: {elapsed:.1f} s')
    report = result.stdout + result.stderr
    print(report)
    assert result.returncode == 0, report
    m = re.search(r'Summary: (\d+) tests?, (\d+) errors?, (\d+) failures?', report)
    assert m, report
    tests, errors, failures = map(int, m.groups())
    assert (tests, errors, failures)[1:] == (0, 0), report
    assert tests > 0, report


def _subpackages():
    """Return the code subpackages of the source tree (model, manifold, ...)."""
    return sorted(p.parent.name for p in (ROOT / PACKAGE).glob('*/__init__.py'))


def test_wheel_ships_configs(tmp_path):
    """A non-editable install (a wheel) has the YAMLs as package data and in share/."""
    import zipfile
    src = tmp_path / 'src'
    shutil.copytree(ROOT, src, ignore=COPY_IGNORE, symlinks=True)
    out = _run([sys.executable, '-m', 'pip', 'wheel', '--no-deps',
                '--no-build-isolation', '--use-pep517', '-w', tmp_path / 'dist', src],
               tmp_path, dict(os.environ), timeout=300)
    assert out.returncode == 0, _tail(out)
    wheel, = (tmp_path / 'dist').glob('cable_hexapod_planner-*.whl')
    names = set(zipfile.ZipFile(wheel).namelist())
    configs = sorted(p.name for p in (ROOT / 'config').glob('*.yaml'))
    assert configs
    data = next(n.split('/')[0] for n in names if '.data/' in n)
    for name in configs:
        assert f'{PACKAGE}/config/{name}' in names, sorted(names)
        assert f'{data}/data/share/{PACKAGE}/config/{name}' in names, sorted(names)
    for sub in _subpackages():
        assert f'{PACKAGE}/{sub}/__init__.py' in names, sub
    assert f'{PACKAGE}/config/__init__.py' not in names, 'config/ holds data only'
