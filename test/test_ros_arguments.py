"""ROS arguments read as rcl reads them: parameter files checked first, -p values typed."""
from cable_hexapod_planner.files.params_file import shipped_config_path
from cable_hexapod_planner.files.ros_arguments import (check_parameters_file,
                                                       command_line_parameters, parameter_files)
from cable_hexapod_planner.model.robot import ModelError
import pytest

NODE = 'cable_hexapod_planner'


def test_parameter_files_and_values_are_read_in_order():
    argv = ['prog', '--ros-args', '--params-file', 'a.yaml', '-p', 'x:=1', '-r', '__ns:=/r',
            '--param', 'y:=[0.1, 0.2]', '-p', 'x:=2.5', '--', 'other', '-p', 'z:=9',
            '--ros-args', '--params-file', 'b.yaml', '-p', f'{NODE}:w:=true',
            '-p', 'someone_else:v:=1', '-p', 's:=hello']
    assert parameter_files(argv) == ['a.yaml', 'b.yaml']
    assert command_line_parameters(argv, NODE) == {'x': 2.5, 'y': [0.1, 0.2], 'w': True,
                                                   's': 'hello'}


def test_a_parameter_without_its_value_is_refused():
    with pytest.raises(ValueError, match='give NAME:=VALUE'):
        command_line_parameters(['--ros-args', '-p', 'planner.strategy'], NODE)


def test_the_shipped_files_pass_the_check():
    for name in ('robot1_slice', 'robot2_sphere'):
        check_parameters_file(shipped_config_path(name))


@pytest.mark.parametrize('text, fragment', [
    ('/**:\n  ros__parameters:\n    a: [1, 2.0]\n', 'a mixes integers and reals'),
    ('/**:\n  ros__parameters:\n    a: [true, 1]\n', 'a mixes bool, int'),
    ('/**:\n  ros__parameters:\n    a: {b: [[1.0]]}\n', 'a.b is a nested list'),
    ('/**:\n  other: 1\n', 'ros__parameters'),
    ('- 1\n- 2\n', 'ros__parameters'),
    ('a: [\n', 'not valid YAML at line'),
])
def test_files_rcl_would_refuse_are_refused_with_the_reason(tmp_path, text, fragment):
    path = tmp_path / 'params.yaml'
    path.write_text(text)
    with pytest.raises(ModelError, match=fragment.replace('[', r'\[')):
        check_parameters_file(path)
