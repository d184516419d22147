"""`check_params_file`: a params file is checked before any node starts (no ROS process)."""

import re
from pathlib import Path

import pytest

from puma_fuzzy_ctc.errors import LaunchError
from puma_fuzzy_ctc.graph import params_file
from puma_fuzzy_ctc.graph.params_file import check_params_file, node_parameters
from puma_fuzzy_ctc.resources import config_path


def _file(tmp_path, text):
    path = tmp_path / 'params.yaml'
    path.write_text(text)
    return path


def _refused(path):
    with pytest.raises(LaunchError) as exc:
        check_params_file(path)
    text = str(exc.value)
    assert '\n' not in text and str(path) in text
    return text


@pytest.mark.parametrize('name', ['puma_fuzzy_ctc.yaml', 'ros2_controllers.yaml',
                                  'puma560_hardware.yaml'])
def test_the_package_params_files_pass(name):
    check_params_file(config_path(name))  # ros2_controllers.yaml: other programs' nodes


def test_a_misspelt_name_is_refused_with_the_nearest_one(tmp_path):
    text = _refused(_file(tmp_path, '/**/controller:\n  ros__parameters:\n'
                                    '    gains_pd_kp: [1.0, 2.0, 3.0]\n'))
    assert "'/**/controller' sets 'gains_pd_kp'" in text
    assert "did you mean 'gains.pd.kp'?" in text


def test_nested_names_are_read_as_rcl_reads_them(tmp_path):
    check_params_file(_file(tmp_path, '/**/controller:\n  ros__parameters:\n    gains:\n'
                                      '      pd:\n        kp: [1.0, 2.0, 3.0]\n'
                                      '    use_sim_time: true\n'
                                      '    qos_overrides:\n      /joint_states:\n'
                                      '        subscription:\n          depth: 5\n'))
    text = _refused(_file(tmp_path, 'controller:\n  ros__parameters:\n    gains:\n'
                                    '      pd:\n        kq: [1.0, 2.0, 3.0]\n'))
    assert "'gains.pd.kq'" in text


def test_a_name_a_node_lacks_is_refused_for_that_node_only(tmp_path):
    # the plant's rate_hz is no controller parameter
    text = _refused(_file(tmp_path, '/arm1/controller:\n  ros__parameters:\n'
                                    '    rate_hz: 1000.0\n'))
    assert 'the controller does not declare' in text
    check_params_file(_file(tmp_path, '/arm1/plant:\n  ros__parameters:\n'
                                      '    rate_hz: 1000.0\n'))


def test_a_wildcard_section_takes_any_node_s_names_only(tmp_path):
    check_params_file(_file(tmp_path, '/**:\n  ros__parameters:\n    rate_hz: 1000.0\n'
                                      '    mode: pd\n'))
    text = _refused(_file(tmp_path, '/**:\n  ros__parameters:\n    rate_khz: 1.0\n'))
    assert 'none of the nodes (controller, plant, recorder, reference)' in text


def test_another_program_s_section_is_not_checked(tmp_path):
    check_params_file(_file(tmp_path, 'controller_manager:\n  ros__parameters:\n'
                                      '    update_rate: 1000\n'))


@pytest.mark.parametrize('text, needle', [
    ('plant:\n  ros__parameters:\n    joints: [a, b\n', 'is not valid YAML'),
    ('plant: [1, 2]\n', "section 'plant' has no ros__parameters mapping"),
    ('plant:\n  rate_hz: 1000.0\n', "section 'plant' has no ros__parameters mapping"),
    ('just text\n', 'it holds a str'),
    ('', 'it holds a NoneType'),
])
def test_a_file_of_another_layout_is_refused(tmp_path, text, needle):
    assert needle in _refused(_file(tmp_path, text))


def test_a_yaml_error_names_its_line(tmp_path):
    text = _refused(_file(tmp_path, 'plant:\n  ros__parameters:\n    a: 1\n   b: 2\n'))
    assert 'at line 4' in text


def test_an_unreadable_file_is_one_line(tmp_path):
    assert 'No such file or directory' in _refused(tmp_path / 'missing.yaml')


def test_the_recorder_s_names_are_those_it_declares():
    source = (Path(params_file.__file__).parent.parent / 'nodes'
              / 'recorder_settings.py').read_text()
    declared = set(re.findall(r"_declare\(node, '(\w+)'", source))
    assert declared == set(params_file.RECORDER_PARAMETERS)
    assert set(node_parameters()) == {'plant', 'controller', 'reference', 'recorder'}
    assert 'gains.pd.kp' in node_parameters()['controller']
