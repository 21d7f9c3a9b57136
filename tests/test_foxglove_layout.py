"""The Foxglove layout (foxglove/leo_formation.json) is make_layout.py's output, its split tree
holds exactly its panels, and every plotted message path names a field of the type the topic
is documented with (src/leo_science/TOPICS.md's table); an element of a science record
(sensor_msgs/JointState ``position[i]``) is the value its series is labelled with."""

import importlib.util
import json
import re
from pathlib import Path

from leo_bringup.recorder import message_class
from leo_science.records import angle_names, flux_names

ROOT = Path(__file__).resolve().parents[1]


def _make_layout():
    spec = importlib.util.spec_from_file_location('make_layout',
                                                  ROOT / 'foxglove' / 'make_layout.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _leaves(node):
    if isinstance(node, str):
        return [node]
    return _leaves(node['first']) + _leaves(node['second'])


def _documented_types() -> dict[str, str]:
    """Topic pattern (regex) -> pkg/msg/Type from the TOPICS.md table."""
    out = {}
    for line in (ROOT / 'src' / 'leo_science' / 'TOPICS.md').read_text().splitlines():
        m = re.match(r'\| `([^`]+)` \| (\w+)/(\w+) \|', line)
        if m:
            pattern = re.sub(r'<\w+>', r'[a-z0-9_]+', m.group(1))
            out[pattern] = f'{m.group(2)}/msg/{m.group(3)}'
    return out


def _check_element(topic: str, index: int, label: str) -> None:
    """The element ``index`` of a science record is what the series' label names (the
    default formation leo1..3 and surfaces ocean, vegetation, snow)."""
    sc_or_surface, what = label.split(' ')
    if topic == '/science/angles':
        names = angle_names(['leo1', 'leo2', 'leo3'])
        wanted = f'{sc_or_surface}/' + {'theta': 'view_zenith', 'phi': 'view_azimuth'}[what]
    else:
        assert topic == '/science/flux', topic
        names = flux_names(['ocean', 'vegetation', 'snow'])
        wanted = f'{sc_or_surface}/{what}_error'
    assert names[index] == wanted, (topic, index, label)


def test_committed_layout_is_the_generated_one():
    make_layout = _make_layout()
    assert (ROOT / 'foxglove' / 'leo_formation.json').read_text() == make_layout.render(), (
        'foxglove/leo_formation.json is stale: run python foxglove/make_layout.py')


def test_layout_tree_and_paths():
    document = json.loads((ROOT / 'foxglove' / 'leo_formation.json').read_text())
    panels = document['configById']
    assert sorted(_leaves(document['layout'])) == sorted(panels)
    three_d = panels['3D!formation']
    assert three_d['followTf'] == 'ref/rtn' and '/formation/markers' in three_d['topics']
    documented = _documented_types()
    checked = 0
    for panel_id, config in panels.items():
        for series in config.get('paths', []):
            topic, _, field = series['value'].partition('.')
            if topic.startswith('/studio_script/'):
                continue                         # the user script's own output
            types = [t for pattern, t in documented.items() if re.fullmatch(pattern, topic)]
            assert len(types) == 1, (panel_id, topic)
            value = message_class(types[0])()
            for part in field.split('.'):
                if part == '@degrees':           # Foxglove's rad -> deg function
                    assert topic == '/science/angles', series['value']
                    continue
                name, index = re.fullmatch(r'(\w+)(?:\[(\d+)\])?', part).groups()
                value = getattr(value, name)     # AttributeError: no such field
                if index is not None:
                    assert value.typecode == 'd', series['value']   # float64[]
                    _check_element(topic, int(index), series['label'])
                    value = 0.0
            assert isinstance(value, float), series['value']
            checked += 1
    assert checked >= 12                         # 3 zenith + 3 azimuth + 6 flux series
    script = document['userNodes']['cumulative-dv']['sourceCode']
    assert 'export const output = "/studio_script/cumulative_dv"' in script
