"""Scenario specifications: the four scenarios exist, carry the thesis' numbers, and refuse
malformed settings when built."""

from __future__ import annotations

import math

import pytest

from mode_switch.relays import HysteresisRelay
from mode_switch.scenarios import SCENARIOS, RelaySpec, make_supervisor


def test_four_scenarios_with_thesis_numbers():
    assert set(SCENARIOS) == {'paper-d-003', 'paper-d-007', 'e41', 'e42'}
    d3, d7, e41, e42 = (SCENARIOS[k] for k in ('paper-d-003', 'paper-d-007', 'e41', 'e42'))
    assert (d3.position.slope, d3.force.level) == (0.03, 3500.0)
    assert (d7.position.slope, d7.force.level) == (0.07, 7000.0)
    assert d3.gains == 'paper_d' and not d3.gain_set().has_feed_forward
    assert e41.gain_set().position.ff == 190.0
    assert (e41.position.slope, e41.position.return_slope) == (0.03, -0.03)
    assert e41.force.level == 3500.0
    assert e42.force.levels == (3375.0, 4500.0, 3150.0) and e42.position.t_ramp == 1.5
    for s in SCENARIOS.values():
        assert (s.relay.alpha, s.relay.beta, s.relay.offset) == (1500.0, -1500.0, 2000.0)
        assert s.lpf_cutoff_hz == 100.0 and s.force_noise == 350.0


def test_factories_build_fresh_objects():
    a, b = make_supervisor('e41'), make_supervisor('e41')
    assert isinstance(a.relay, HysteresisRelay) and a.relay is not b.relay
    assert a.position_plan is not b.position_plan
    assert not SCENARIOS['e41'].replace(feed_forward=False).gain_set().has_feed_forward


@pytest.mark.parametrize('changes, match', [
    (dict(relay=None), None),
    (dict(lpf_cutoff_hz=1000.0), 'Nyquist'),
    (dict(gains='nope'), 'unknown gain preset'),
    (dict(t_end=-1.0), 't_end must be > 0'),
])
def test_bad_spec_refused(changes, match):
    if match is None:
        with pytest.raises(ValueError, match='alpha must be above beta'):
            RelaySpec(alpha=-1500.0, beta=1500.0)
        with pytest.raises(ValueError, match='alpha must be finite'):
            RelaySpec(alpha=math.nan)
        with pytest.raises(ValueError, match='kind must be'):
            RelaySpec('bang-bang')
        return
    with pytest.raises(ValueError, match=match):
        SCENARIOS['e41'].replace(**changes)
