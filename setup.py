"""ament_python setup for cable_hexapod_planner.

Works three ways:
  * colcon build (ament_python): data_files install the ament resource marker,
    package.xml and config/*.yaml under share/cable_hexapod_planner/.
  * pip install . (and plain colcon build): the same YAML files also land in
    the package directory, <site-packages>/cable_hexapod_planner/config/, by
    declaring the source folder config/ (data only, no __init__.py) as the
    sub-package ``cable_hexapod_planner.config`` through package_dir.
  * pip install -e .: pip installs no data_files; the code finds the YAML
    files in the source tree (<repo>/config/).
files.params_file.shipped_config_path() tries these places in turn.
"""
from glob import glob

from setuptools import find_packages, setup

package_name = 'cable_hexapod_planner'

setup(
    name=package_name,
    version='0.1.0',
    # '.config': data only (the YAML files), see the docstring
    packages=(find_packages(include=[package_name, package_name + '.*'])
              + [package_name + '.config']),
    package_dir={package_name + '.config': 'config'},
    package_data={package_name + '.config': ['*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages',
            ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', sorted(glob('config/*.yaml'))),
    ],
    python_requires='>=3.10',
    install_requires=['numpy', 'scipy', 'numba', 'pyyaml', 'matplotlib'],
    zip_safe=False,
    maintainer='cable_hexapod_planner maintainers',
    maintainer_email='maintainer@example.com',
    description='Wrench-feasible path planning for cable-driven hexapods '
                'on the navigation manifold, with a ROS 2 node.',
    license='Apache-2.0',
    extras_require={'test': ['pytest'], 'rerun': ['rerun-sdk']},
    entry_points={
        'console_scripts': [
            'cable-hexapod-planner = cable_hexapod_planner.cli.main:main',
            'cable-hexapod-planner-node = cable_hexapod_planner.ros.node:main',
            'cable-hexapod-plan = cable_hexapod_planner.ros.client:main',
        ],
    },
)
