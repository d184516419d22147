"""The nodes' parameter schema (puma_fuzzy_ctc.graph.schema): defaults, checks, YAML file."""

import dataclasses
import subprocess
import sys

import pytest
import yaml

from puma_fuzzy_ctc.control.gains import load_gains
from puma_fuzzy_ctc.control.laws import MODES, default_gains
from puma_fuzzy_ctc.graph.schema import ControllerConfig, ParamSpec, PlantConfig, ReferenceConfig
from puma_fuzzy_ctc.wire import parse_stamp_tag, stamp_tag
from puma_fuzzy_ctc.resources import config_path

CONFIGS = (PlantConfig, ControllerConfig, ReferenceConfig)


@pytest.mark.parametrize('cls', CONFIGS)
def test_defaults_validate_and_round_trip(cls):
    cfg = cls.from_parameters()
    assert cfg == cls().validate()
    assert cls.from_parameters(cfg.to_parameters()) == cfg


@pytest.mark.parametrize('cls', CONFIGS)
def test_every_field_has_one_parameter(cls):
    names = [p.name.replace('.', '_') for p in cls.PARAMETERS]
    assert len(names) == len(set(names))
    assert set(names) == {f.name for f in dataclasses.fields(cls)}


def test_config_is_frozen():
    cfg = ControllerConfig()
    with pytest.raises(AttributeError):
        cfg.mode = 'pd'


def test_params_file_matches_schema():
    """config/puma_fuzzy_ctc.yaml names only schema parameters, with valid values."""
    data = yaml.safe_load(config_path('puma_fuzzy_ctc.yaml').read_text())
    assert '/**' not in data  # it would decide against command-line -p values
    for node, cls in (('plant', PlantConfig), ('controller', ControllerConfig),
                      ('reference', ReferenceConfig)):
        flat = {}

        def walk(prefix, tree):
            for k, v in tree.items():
                if isinstance(v, dict):
                    walk(f'{prefix}{k}.', v)
                else:
                    flat[prefix + k] = tuple(v) if isinstance(v, list) else v
        walk('', data['/**/' + node]['ros__parameters'])
        cfg = cls.from_parameters(flat)
        assert cfg.to_parameters() == {**cls.defaults(), **flat}


@pytest.mark.parametrize('mode', MODES)
def test_controller_gains_per_mode(mode):
    cfg = ControllerConfig.from_parameters({'mode': mode})
    assert cfg.gains_for(mode) == default_gains(mode)


def test_invalid_mode_lists_the_valid_ones():
    with pytest.raises(ValueError, match=r"'mode' must be one of pd, flc, lyapunov; got 'x'"):
        ControllerConfig.from_parameters({'mode': 'x'})


def test_runtime_change_keeps_old_on_error():
    cfg = ControllerConfig.from_parameters()
    assert cfg.with_changes({'mode': 'pd'}).mode == 'pd'
    with pytest.raises(ValueError, match='must be one of'):
        cfg.with_changes({'mode': 'nope'})
    assert cfg.mode == 'lyapunov'


@pytest.mark.parametrize('name, value, match', [
    ('torque_limits', (1.0, 2.0), 'needs 3 values'),
    ('torque_limits', (1.0, -2.0, 3.0), r'within \['),
    ('gains.pd.kp', (1.0, float('nan'), 1.0), 'finite'),
    ('gains.flc.ku', (0.0, 1.0, 1.0), r'within \['),
    ('joints', ('a', 'a', 'b'), '3 distinct joints'),
    ('executor', 'multi', 'one of events, single_threaded'),
    ('mode', 3, 'type str'),
    ('hold_rate_hz', 5.0, r'within \[10.0, 200.0\]'),   # issue 20: at least 10 Hz
])
def test_controller_rejects(name, value, match):
    with pytest.raises(ValueError, match=match):
        ControllerConfig.from_parameters({name: value})


@pytest.mark.parametrize('name, value, match', [
    ('clock', 'fast', 'one of realtime, lockstep'),
    ('rate_hz', 0.5, r'within \[1.0, 10000.0\]'),
    ('substeps', 2.5, 'type int'),
    ('command_timeout', 0.0, r'within \['),
    ('initial_position', (0.0, 0.0), 'needs 3 values'),
    ('autostart', 1, 'type bool'),
    ('configure_at_start', 'yes', 'type bool'),
    ('command_semantics', 'hold', 'one of drive, forward'),
])
def test_plant_rejects(name, value, match):
    with pytest.raises(ValueError, match=match):
        PlantConfig.from_parameters({name: value})


def test_forward_semantics_need_the_realtime_clock():
    """ros2_control runs on its own clock: a lockstep forward plant is refused."""
    assert PlantConfig.from_parameters({'command_semantics': 'forward'}).clock == 'realtime'
    with pytest.raises(ValueError, match='forward needs clock realtime'):
        PlantConfig.from_parameters({'command_semantics': 'forward', 'clock': 'lockstep'})


def test_unknown_parameter_is_refused():
    with pytest.raises(ValueError, match=r"unknown parameters \['modee'\]"):
        ControllerConfig.from_parameters({'modee': 'pd'})


def test_gains_file_overrides_its_modes(tmp_path):
    path = tmp_path / 'gains.yaml'
    path.write_text(yaml.safe_dump({'gains': {'pd': {'kp': [1.0, 2.0, 3.0],
                                                     'kd': [4.0, 5.0, 6.0]}}}))
    cfg = ControllerConfig.from_parameters({'gains_file': str(path)})
    assert cfg.gains_for('pd').kp == (1.0, 2.0, 3.0)
    assert cfg.gains_for('flc') == default_gains('flc')


def test_a_flat_gains_file_applies_to_every_mode_as_load_gains_reads_it(tmp_path):
    # issue 23: load_gains (compare --gains) took a flat kp/kd/ku file, the node refused it
    path = tmp_path / 'flat.yaml'
    path.write_text(yaml.safe_dump({'kp': [1.0, 2.0, 3.0], 'kd': [4.0, 5.0, 6.0],
                                    'ku': [7.0, 8.0, 9.0]}))
    cfg = ControllerConfig.from_parameters({'gains_file': str(path)})
    for mode in MODES:
        assert cfg.gains_for(mode) == load_gains(path, mode)
        assert cfg.gains_for(mode).ku == (7.0, 8.0, 9.0)


@pytest.mark.parametrize('text, match', [
    ('gains: {sliding: {kp: 1, kd: 1}}', 'unknown modes'),
    ('kp: [1, 2]', 'gains_file'),
    ('gains: {pd: {kp: [1, 2]}}', 'missing'),
    (': : :', 'not valid YAML'),
])
def test_bad_gains_file(tmp_path, text, match):
    path = tmp_path / 'g.yaml'
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        ControllerConfig.from_parameters({'gains_file': str(path)})


def test_missing_gains_file():
    with pytest.raises(ValueError, match='cannot read'):
        ControllerConfig.from_parameters({'gains_file': '/nonexistent/gains.yaml'})


def test_reference_from_scenario_or_parameters():
    assert ReferenceConfig.from_parameters({'scenario': 'ramp'}).scenario_object().kind == 'ramp'
    ref = ReferenceConfig.from_parameters({'scenario': '', 'kind': 'step', 't_step': 0.5,
                                           'target': (0.1, 0.2, 0.3)}).scenario_object()
    q, _, _ = ref.reference.sample(1.0)
    assert q.tolist() == [0.1, 0.2, 0.3]
    with pytest.raises(ValueError, match="unknown scenario 'nope'"):
        ReferenceConfig.from_parameters({'scenario': 'nope'})


def test_read_only_marks():
    assert PlantConfig.spec('clock').read_only
    assert not ControllerConfig.spec('mode').read_only
    assert not ControllerConfig.spec('gains.pd.kp').read_only


def test_param_spec_kinds():
    assert ParamSpec('a', 1.0, '').kind == 'float'
    assert ParamSpec('a', 1, '').kind == 'int'
    assert ParamSpec('a', True, '').kind == 'bool'
    assert ParamSpec('a', ('x',), '').kind == 'str[]'
    assert ParamSpec('a', (1.0,), '').kind == 'float[]'
    assert ParamSpec('a', 1.0, '').check(2) == 2.0


def test_stamp_tag_round_trip():
    assert parse_stamp_tag(stamp_tag(1_234_567_890_123)) == 1_234_567_890_123
    assert parse_stamp_tag('') is None
    assert parse_stamp_tag('state_stamp_ns=x') is None


def test_schema_does_not_import_rclpy():
    code = ('import sys, puma_fuzzy_ctc.graph.schema, puma_fuzzy_ctc.graph.launcher; '
            'sys.exit(1 if "rclpy" in sys.modules else 0)')
    assert subprocess.run([sys.executable, '-c', code]).returncode == 0


@pytest.mark.parametrize('value, expected', [(1, (1,)), ([0, 1], (0, 1)), ([], ()),
                                             (None, ())])
def test_cpu_affinity_takes_an_integer_or_a_list(value, expected):
    """
    Accept ``cpu_affinity: 1`` or ``[0, 1]``, as ros2_control_node does.

    Empty (or a params file's ``[]``, which rcl gives as no value) means any CPU.
    """
    assert ControllerConfig.from_parameters({'cpu_affinity': value}).cpu_affinity == expected
    assert PlantConfig.from_parameters({'cpu_affinity': value}).cpu_affinity == expected


@pytest.mark.parametrize('value', [[0.5], [True], 'x', [-1]])
def test_cpu_affinity_refuses_what_is_not_a_cpu_number(value):
    with pytest.raises(ValueError, match='cpu_affinity'):
        ControllerConfig.from_parameters({'cpu_affinity': value})


def test_joint_signs_must_be_plus_or_minus_one():
    with pytest.raises(ValueError, match=r"'joint_signs' must be \+1.0 or -1.0"):
        ControllerConfig.from_parameters({'joint_signs': [1.0, 0.5, -1.0]})


def test_rules_file_is_checked_with_row_and_column(tmp_path):
    from puma_fuzzy_ctc.control.rules import format_rules_yaml, rule_table_for
    good = tmp_path / 'good.yaml'
    good.write_text(format_rules_yaml(rule_table_for('lyapunov'), 'lyapunov'))
    cfg = ControllerConfig.from_parameters({'mode': 'flc', 'rules_file': str(good)})
    assert (cfg.rule_table() == rule_table_for('lyapunov')).all()
    bad = tmp_path / 'bad.yaml'
    bad.write_text(good.read_text().replace('PB: [Z, Z, Z, PS, PB, PB, PB]',
                                            'PB: [Z, Z, Z, PS, XX, PB, PB]'))
    assert bad.read_text() != good.read_text()
    with pytest.raises(ValueError, match='PB.*column|row PB') as err:
        ControllerConfig.from_parameters({'rules_file': str(bad)})
    assert len(str(err.value).splitlines()) == 1
    with pytest.raises(ValueError, match='cannot read'):
        ControllerConfig.from_parameters({'rules_file': str(tmp_path / 'missing.yaml')})
