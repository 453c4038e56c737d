"""
The layering of the package.

The planning core imports no adapter, and each outside library is imported by its own
adapter only.

Statically (every import statement of every module, relative imports resolved) and at run
time (importing the core and the command line in a fresh interpreter pulls none of them in).
One outside library is a lazily loaded dependency of the core: toppra (TOPP-RA, which imports
matplotlib.pyplot when it loads) is imported by planning/time_optimal.py alone, inside a
function, on the first time-optimal timing; importing any layer never loads it.  The compiler
of the core's kernels, numba, is imported by model/jit.py alone, which hides yaml from it while
it loads (numba would otherwise import yaml to look for a config file).
"""
import ast
import os
from pathlib import Path
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = 'cable_hexapod_planner'
CORE = ('model', 'manifold', 'atlas', 'planning')
ADAPTERS = ('ros', 'cli', 'viz', 'files')
#: outside libraries and the only subpackage allowed to import each
OWNERS = {'rclpy': 'ros', 'rerun': 'viz', 'matplotlib': 'viz', 'yaml': 'files'}
#: the references of the tests and benches, which no module of the package imports
REFERENCES = ('toppra', 'ompl')
#: the compiler of the core's kernels, and the one module that may import it
COMPILER = ('numba', f'{PACKAGE}.model.jit')
#: ROS message and client packages: the ros adapter's alone
ROS_PACKAGES = ('rclpy', 'rcl_interfaces', 'builtin_interfaces', 'std_msgs', 'std_srvs',
                'geometry_msgs', 'nav_msgs', 'trajectory_msgs', 'diagnostic_msgs',
                'visualization_msgs', 'shape_msgs', 'ament_index_python')


def _modules():
    """(subpackage, dotted module name, path) of every module of the package."""
    for path in sorted((REPO / PACKAGE).rglob('*.py')):
        rel = path.relative_to(REPO).with_suffix('')
        parts = rel.parts[:-1] if rel.name == '__init__' else rel.parts
        sub = parts[1] if len(parts) > 1 and (REPO / PACKAGE / parts[1]).is_dir() else ''
        yield sub, '.'.join(parts), path


def _imports(dotted: str, path: Path) -> set[str]:
    """Absolute names of everything a module imports (relative imports resolved)."""
    is_package = path.name == '__init__.py'
    package = dotted.split('.') if is_package else dotted.split('.')[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                module = '.'.join(base + ([node.module] if node.module else []))
                if node.module is None:   # from .. import x: x may be a module
                    found.update(f'{module}.{alias.name}' for alias in node.names)
            else:
                module = node.module
            found.add(module)
    return found


MODULES = list(_modules())


def test_the_tree_has_the_pipeline_subpackages():
    subs = {sub for sub, _, _ in MODULES if sub}
    assert subs == set(CORE) | set(ADAPTERS)


@pytest.mark.parametrize('sub,dotted,path', [m for m in MODULES if m[0] in CORE],
                         ids=[m[1] for m in MODULES if m[0] in CORE])
def test_core_imports_no_adapter_and_no_outside_library(sub, dotted, path):
    forbidden = [f'{PACKAGE}.{a}' for a in ADAPTERS] + list(OWNERS) + list(ROS_PACKAGES)
    bad = sorted(name for name in _imports(dotted, path)
                 if any(name == f or name.startswith(f + '.') for f in forbidden))
    assert not bad, f'{dotted} imports {bad}'


@pytest.mark.parametrize('library,owner', sorted(OWNERS.items()))
def test_each_library_is_imported_by_its_adapter_only(library, owner):
    users = sorted(dotted for sub, dotted, path in MODULES
                   if any(n == library or n.startswith(library + '.')
                          for n in _imports(dotted, path)))
    assert users, f'nothing imports {library}'
    assert all(u.startswith(f'{PACKAGE}.{owner}.') for u in users), users


def test_the_kernel_compiler_is_imported_by_one_module():
    library, owner = COMPILER
    users = sorted(dotted for _, dotted, path in MODULES
                   if any(n == library or n.startswith(library + '.')
                          for n in _imports(dotted, path)))
    assert users == [owner]


def test_ros_packages_are_imported_by_the_ros_adapter_only():
    users = sorted(dotted for sub, dotted, path in MODULES if sub != 'ros'
                   and any(n.split('.')[0] in ROS_PACKAGES for n in _imports(dotted, path)
                           if n.split('.')[0] != 'ament_index_python'))
    assert not users


@pytest.mark.parametrize('layers,allowed', [(CORE, ()), (('cli',), ('yaml',))])
def test_loading_a_layer_pulls_in_no_outside_library(layers, allowed):
    """
    At run time too, transitive imports included.

    The core loads none of the adapters' libraries, the command line none but YAML (ROS and
    drawing load only when used).
    """
    names = [dotted for sub, dotted, _ in MODULES
             if sub in layers and not dotted.endswith('__main__')]
    watched = [lib for lib in (*OWNERS, *REFERENCES) if lib not in allowed]
    code = (
        'import importlib, sys\n'
        f'for name in {names!r}:\n'
        '    importlib.import_module(name)\n'
        f'print(sorted(m for m in {watched!r} if m in sys.modules))\n'
    )
    env = dict(os.environ,
               PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get('PYTHONPATH', '')]))
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == '[]'


@pytest.mark.parametrize('library', REFERENCES)
def test_no_module_of_the_package_imports_a_reference(library):
    users = sorted(dotted for _, dotted, path in MODULES
                   if any(n == library or n.startswith(library + '.')
                          for n in _imports(dotted, path)))
    assert not users
