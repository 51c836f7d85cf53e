"""Gain presets: the thesis' tables, FF rule, and refusal of malformed gains."""

from __future__ import annotations

import math

import pytest
from numpy.testing import assert_allclose

from pwa_controller.gains import GAIN_PRESETS, GainSet, ModeGains


def test_paper_e_preset_is_table_e2_with_ff():
    g = GAIN_PRESETS['paper_e']
    assert_allclose(g.position.vector, (190.0, 9.019e-4, 30.539e-9, 0.0, 5000.0), rtol=1e-12)
    assert_allclose(g.force.vector, (0.0, 2.5e-4, 5.9e-8, 5e-5, 1.2e-3), rtol=1e-12)
    # (E.22): FF = K1 in position, FF = K4 in force
    assert g.position.ff == 190.0
    assert g.force.ff == 5e-5
    assert 'E.2' in g.source


def test_paper_d_preset_is_table_d1_without_ff():
    g = GAIN_PRESETS['paper_d']
    assert_allclose(g.position.vector, (73.3, 9e-4, 1.65e-8, 0.0, 5e3), rtol=1e-12)
    assert_allclose(g.force.vector, (0.0, 3.1e-4, 5e-8, 2.5e-9, 0.0014), rtol=1e-12)
    assert g.position.ff == 0.0 and g.force.ff == 0.0
    assert not g.has_feed_forward
    assert 'D.1' in g.source


def test_without_feed_forward_keeps_gains():
    g = GAIN_PRESETS['paper_e'].without_feed_forward()
    assert g.position.ff == 0.0 and g.force.ff == 0.0
    assert g.position.vector == GAIN_PRESETS['paper_e'].position.vector
    assert GAIN_PRESETS['paper_d'].with_paper_e_feed_forward().position.ff == 73.3


@pytest.mark.parametrize('k, match', [
    ((1.0, 2.0, 3.0), 'must have 4 gains'),
    ((1.0, 2.0, 3.0, 4.0, 5.0), 'must have 4 gains'),
    ((1.0, math.nan, 3.0, 4.0), 'K2 must be finite'),
    ((1.0, 2.0, math.inf, 4.0), 'K3 must be finite'),
    ((1.0, 'a', 3.0, 4.0), 'K2 must be a number'),
])
def test_malformed_gains_refused(k, match):
    with pytest.raises(ValueError, match=match):
        ModeGains(k=k, ki=1.0)


def test_nan_ki_and_ff_refused():
    with pytest.raises(ValueError, match='Ki must be finite'):
        ModeGains(k=(0, 0, 0, 0), ki=math.nan)
    with pytest.raises(ValueError, match='FF must be finite'):
        ModeGains(k=(0, 0, 0, 0), ki=1.0, ff=math.nan)
    with pytest.raises(ValueError, match='need 5 gains'):
        ModeGains.from_vector((1, 2, 3, 4))


def test_mapping_errors_name_the_field():
    with pytest.raises(ValueError, match="missing 'force'"):
        GainSet.from_mapping('x', {'position': {'K1': 1, 'K2': 0, 'K3': 0, 'K4': 0, 'Ki': 1}})
    with pytest.raises(ValueError, match=r"miss \['Ki'\]"):
        GainSet.from_mapping('x', {'position': {'K1': 1, 'K2': 0, 'K3': 0, 'K4': 0},
                                   'force': {'K1': 1, 'K2': 0, 'K3': 0, 'K4': 0, 'Ki': 1}})
    with pytest.raises(ValueError, match='mode must be -1'):
        GAIN_PRESETS['paper_e'].for_mode(0)
