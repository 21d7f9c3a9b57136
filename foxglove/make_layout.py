"""Writes foxglove/leo_formation.json, the Foxglove layout of a run (``foxglove/README.md``).

    source scripts/_env.sh && python foxglove/make_layout.py      # rewrites the JSON

The panels' configurations are built with Foxglove's own layout models (``foxglove.layouts``
of foxglove-sdk, generated from the app's panel schemas, so every key is one the app reads)
and wrapped in the layout file the app exports and imports ("Layouts" -> "Import from
file"): ``configById`` (panel id -> config), ``layout`` (the split tree), ``globalVariables``,
``userNodes`` (user scripts), ``playbackConfig``. Topic names come from the nodes' own topic
functions, so a renamed topic changes the layout (tests/test_foxglove_layout.py checks the
committed file is this script's output).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import foxglove.layouts as fl

from leo_science.nodes.markers import MARKERS_FRAME, MARKERS_TOPIC
from leo_dynamics.nodes import absolute, applied_topic
from leo_science.brdf import SURFACES
from leo_science.nodes import ANGLES_TOPIC, FLUX_TOPIC
from leo_science.records import angle_names, flux_names

OUT = Path(__file__).resolve().with_name('leo_formation.json')
COMPANIONS = ('leo1', 'leo2', 'leo3')
#: The surfaces a run scores by default (the science node's ``surfaces`` parameter).
DEFAULT_SURFACES = ('ocean', 'vegetation', 'snow')
#: Series colours per spacecraft: the markers' (leo_science.markers.COLORS).
COLORS = {'leo1': '#f5423f', 'leo2': '#4db04f', 'leo3': '#2196f2'}
#: Where the cumulative-ΔV user script publishes.
DV_TOPIC = '/studio_script/cumulative_dv'

_FIELDS = ' '.join(f'{sc}: number;' for sc in COMPANIONS)
_ZEROS = ', '.join(f'{sc}: 0' for sc in COMPANIONS)
#: The topics as a run without a namespace records them (the nodes' names are relative).
APPLIED = [absolute(applied_topic(sc)) for sc in COMPANIONS]
_INPUT = ' | '.join(f'Input<"{topic}">' for topic in APPLIED)
DV_SCRIPT = f"""// Cumulative |dv| per spacecraft [m/s] from the applied burns (eci, m/s).
// Written by foxglove/make_layout.py.
import {{ Input }} from "./types";

export const inputs = {json.dumps(APPLIED)};
export const output = "{DV_TOPIC}";

type Output = {{ {_FIELDS} }};
const total: Output = {{ {_ZEROS} }};

export default function script(event: {_INPUT}): Output {{
  const sc = event.topic.split("/")[2] as keyof Output;
  const dv = event.message.vector;
  total[sc] += Math.sqrt(dv.x * dv.x + dv.y * dv.y + dv.z * dv.z);
  return {{ ...total }};
}}
"""


def _plot(title: str, series: list[tuple[str, str, str]], y_label: str) -> dict:
    """A time plot: ``series`` (message path, label, colour); x = each message's header
    stamp (sim time, the real UTC of the run)."""
    config = fl.PlotConfig(
        paths=[fl.PlotSeries(value=path, label=label, color=color, enabled=True,
                             timestamp_method='headerStamp')
               for path, label, color in series],
        show_legend=True, legend_display='floating', show_x_axis_labels=True,
        show_y_axis_labels=True, is_synced=True, x_axis_val='timestamp', y_axis_label=y_label)
    return {'title': title, **_dict(config)}


def _dict(model) -> dict:
    return json.loads(model.to_json())


def _element(topic: str, names: list, name: str, modifier: str = '') -> str:
    """The message path of the value ``name`` of a science record (sensor_msgs/JointState,
    leo_science.records): ``/science/angles.position[2]``, and ``.@degrees`` (Foxglove's
    message-path function, rad -> deg) for an angle."""
    return f'{absolute(topic)}.position[{names.index(name)}]{modifier}'


def panels() -> dict[str, dict]:
    """Panel id -> config (ids as the app writes them: ``Type!name``). The science
    records' indices are those of the default formation (``COMPANIONS``) and surfaces."""
    angles, flux = angle_names(COMPANIONS), flux_names(DEFAULT_SURFACES)

    def angle(quantity, symbol):
        return [(_element(ANGLES_TOPIC, angles, f'{sc}/{quantity}', '.@degrees'),
                 f'{sc} {symbol}', COLORS[sc]) for sc in COMPANIONS]
    markers = absolute(MARKERS_TOPIC)
    three_d = fl.ThreeDeeConfig(
        follow_tf=MARKERS_FRAME, follow_mode='follow-pose',
        camera_state=fl.ThreeDeeCameraState(distance=40_000.0, perspective=True, phi=60.0,
                                            theta_offset=45.0, fovy=45.0, near=10.0,
                                            far=3_000_000.0, target=(0.0, 0.0, 0.0)),
        topics={markers: fl.BaseRendererRosMarkerTopicSettings(visible=True)},
        scene=fl.BaseRendererSceneSettings(background_color='#10151c'),
        layers={'grid': fl.BaseRendererGridLayerSettings(
            layer_id='foxglove.Grid', visible=True, frame_id=MARKERS_FRAME, size=20_000.0,
            divisions=20, line_width=1.0, color='#3a4a5c')})
    return {
        '3D!formation': {'title': f'formation in {MARKERS_FRAME} (m)', **_dict(three_d)},
        'Plot!zenith': _plot('view zenith theta', angle('view_zenith', 'theta'), 'deg'),
        'Plot!azimuth': _plot('view azimuth phi (from the principal plane, Sun at 0)',
                              angle('view_azimuth', 'phi'), 'deg'),
        'Plot!dv': _plot('cumulative dv', [(f'{DV_TOPIC}.{sc}', sc, COLORS[sc])
                                           for sc in COMPANIONS], 'm/s'),
        'Plot!flux': _plot('flux relative error, formation and ideal array',
                           [(_element(FLUX_TOPIC, flux, f'{s}/{name}'), f'{s} {who}', None)
                            for s in DEFAULT_SURFACES
                            for name, who in (('formation_error', 'formation'),
                                              ('ideal_error', 'ideal'))],
                           'relative error'),
    }


def layout() -> dict:
    """The layout file's document."""
    assert set(DEFAULT_SURFACES) <= set(SURFACES)
    return {
        'configById': panels(),
        'globalVariables': {},
        'userNodes': {'cumulative-dv': {'name': 'cumulative dv', 'sourceCode': DV_SCRIPT}},
        'playbackConfig': {'speed': 1.0},
        'layout': {
            'direction': 'row', 'splitPercentage': 45, 'first': '3D!formation',
            'second': {
                'direction': 'column', 'splitPercentage': 50,
                'first': {'direction': 'column', 'splitPercentage': 50,
                          'first': 'Plot!zenith', 'second': 'Plot!azimuth'},
                'second': {'direction': 'column', 'splitPercentage': 50,
                           'first': 'Plot!dv', 'second': 'Plot!flux'}}},
    }


def render() -> str:
    return json.dumps(layout(), indent=2, sort_keys=False) + '\n'


if __name__ == '__main__':
    OUT.write_text(render())
    sys.stderr.write(f'wrote {OUT}\n')
