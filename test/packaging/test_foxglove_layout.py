"""
The shipped Foxglove layout (config/foxglove/puma_fuzzy_ctc.json) against the graph.

Every topic it names is one the graph publishes or the recorder writes (read from
`puma_fuzzy_ctc.wire` and the recorder's default topic list, not from a copied list);
each joint has its position-vs-reference, error and torque plot, indexed in the order of
the wire's joints; the 3D panel shows the robot description and follows the URDF's root
link; every panel of the layout tree is configured; setup.py installs the file.
"""

import json
import re
from pathlib import Path

import pytest

from puma_fuzzy_ctc.bags.recording import DEFAULT_TOPICS
from puma_fuzzy_ctc.model.kinematics import Kinematics
from puma_fuzzy_ctc.model.urdf import urdf_file
from puma_fuzzy_ctc.nodes.foxglove_view import VIEW_TOPICS
from puma_fuzzy_ctc.wire import (COMMAND_TOPIC, CONTROLLER_STATE_TOPICS, DEFAULT_JOINTS,
                                 DIAGNOSTICS_TOPIC, ROBOT_DESCRIPTION_TOPIC, STATE_TOPIC,
                                 TF_STATIC_TOPIC, TF_TOPIC, resolve)

ROOT = Path(__file__).resolve().parents[2]
LAYOUT = ROOT / 'config' / 'foxglove' / 'puma_fuzzy_ctc.json'
# Foxglove message paths: /topic.field[index]
PATH = re.compile(r'^(?P<topic>/[^.]+)\.(?P<field>\w+)\[(?P<index>\d+)\]$')


@pytest.fixture(scope='module')
def layout():
    return json.loads(LAYOUT.read_text())


def _panels_in_tree(node):
    if isinstance(node, str):
        return [node]
    return _panels_in_tree(node['first']) + _panels_in_tree(node['second'])


def _plot_paths(layout):
    return [p['value'] for key, cfg in layout['configById'].items()
            if key.startswith('Plot!') for p in cfg['paths']]


def test_every_topic_named_is_published_by_the_graph(layout):
    graph = {resolve(t) for t in DEFAULT_TOPICS} | {TF_TOPIC, TF_STATIC_TOPIC}
    live = {resolve(t) for t in VIEW_TOPICS} | {TF_TOPIC, TF_STATIC_TOPIC}
    named = {PATH.match(p).group('topic') for p in _plot_paths(layout)}
    for cfg in layout['configById'].values():
        named |= set(cfg.get('topics', {}))
        if 'topicToRender' in cfg:
            named.add(cfg['topicToRender'])
    assert named, 'the layout names no topic'
    assert named <= graph, named - graph
    assert named <= live, named - live   # the live view serves each of them too


def test_each_joint_has_position_reference_error_and_torque(layout):
    reference, error, output = (resolve(t) for t in CONTROLLER_STATE_TOPICS)
    wanted = {
        (resolve(STATE_TOPIC), 'position'), (reference, 'position'), (error, 'position'),
        (resolve(STATE_TOPIC), 'effort'), (resolve(COMMAND_TOPIC), 'data')}
    found = {}
    for path in _plot_paths(layout):
        m = PATH.match(path)
        assert m, path
        found.setdefault((m.group('topic'), m.group('field')), set()).add(int(m.group('index')))
    for key in wanted:
        assert found.get(key) == set(range(len(DEFAULT_JOINTS))), key
    # each joint's three plots are titled with its number, the one its index names
    for key, cfg in layout['configById'].items():
        if key.startswith('Plot!'):
            indices = {int(PATH.match(p['value']).group('index')) for p in cfg['paths']}
            assert len(indices) == 1
            assert f'joint {indices.pop() + 1}' in cfg['foxglovePanelTitle']


def test_3d_panel_shows_the_urdf_from_the_root_link_and_diagnostics_are_shown(layout):
    three_d = [cfg for key, cfg in layout['configById'].items() if key.startswith('3D!')]
    assert len(three_d) == 1
    assert three_d[0]['topics'][resolve(ROBOT_DESCRIPTION_TOPIC)]['visible'] is True
    assert three_d[0]['followTf'] == Kinematics.from_file(urdf_file()).root
    diag = [cfg for key, cfg in layout['configById'].items()
            if key.startswith('DiagnosticSummary!')]
    assert [d['topicToRender'] for d in diag] == [DIAGNOSTICS_TOPIC]


def test_layout_tree_and_panels_agree(layout):
    assert sorted(_panels_in_tree(layout['layout'])) == sorted(layout['configById'])


def test_setup_installs_the_layout():
    text = (ROOT / 'setup.py').read_text()
    assert "('share/' + PACKAGE + '/config/foxglove', glob('config/foxglove/*.json'))" in text
