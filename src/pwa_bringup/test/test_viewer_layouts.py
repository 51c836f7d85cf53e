"""The shipped PlotJuggler/Foxglove layouts: up to date with the topic specs, and well formed."""

import json
import xml.etree.ElementTree as ET

import pytest

from pwa_bringup import viewer_layouts as vl
from pwa_plant.topics import MEASUREMENT


def test_committed_layouts_equal_the_generated_ones():
    # regenerate with: python -m pwa_bringup.viewer_layouts --write
    files = vl.render_all()
    assert sorted(files) == sorted(p.name for p in vl.LAYOUT_DIR.iterdir())
    assert [n for n, text in files.items() if (vl.LAYOUT_DIR / n).read_text() != text] == []


@pytest.mark.parametrize('name', sorted(vl.LAYOUTS))
def test_plotjuggler_layout_curves_point_at_the_labelled_fields(name):
    root = ET.fromstring(vl.plotjuggler_layout(name))
    curves = [c.get('name') for c in root.iter('curve')]
    wanted = [f'/{s.name}/data[{s.fields.index(f)}]'
              for _, series in vl.LAYOUTS[name] for s, f in series]
    assert curves == wanted
    areas = [a.get('name') for a in root.iter('DockArea')]
    assert len(areas) == len(vl.LAYOUTS[name])


@pytest.mark.parametrize('name', sorted(vl.LAYOUTS))
def test_foxglove_layout_series_point_at_the_labelled_fields(name):
    doc = json.loads(vl.foxglove_layout(name))
    got = [(p['value'], p['label']) for cfg in doc['configById'].values() for p in cfg['paths']]
    wanted = [(f'/{s.name}.data[{s.fields.index(f)}]', f'{f} [{s.units[s.fields.index(f)]}]')
              for _, series in vl.LAYOUTS[name] for s, f in series]
    assert got == wanted
    # the split tree holds every panel exactly once
    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node['first']) + leaves(node['second'])
    assert sorted(leaves(doc['layout'])) == sorted(doc['configById'])


def test_position_series_is_the_x_field_in_both_tools():
    i = MEASUREMENT.fields.index('x')
    assert vl.series_path(MEASUREMENT, 'x', 'plotjuggler') == f'/measurement/data[{i}]'
    assert vl.series_path(MEASUREMENT, 'x', 'foxglove') == f'/measurement.data[{i}]'
    with pytest.raises(KeyError, match="no field 'xx'"):
        vl.series_path(MEASUREMENT, 'xx', 'foxglove')
