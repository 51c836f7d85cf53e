"""Switching functions of Chapter 3.4 on noisy signals (Figs. 3.3, 3.5, 3.6)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mode_switch.relays import DelayedRelay, HysteresisRelay, Relay


def run(relay, sig):
    out = [relay.reset(sig[0])]
    out += [relay.update(v) for v in sig[1:]]
    return np.array(out)


def n_switches(h):
    return int(np.count_nonzero(np.diff(h)))


def noisy_force(seed, n=8000, dt=5e-4):
    """F_L rising through the threshold band and back, noise peaks up to 1500 N (D.3.4)."""
    t = np.arange(n) * dt
    clean = 2000.0 - 3000.0 * np.cos(2 * np.pi * t / (n * dt))
    rng = np.random.default_rng(seed)
    noise = np.clip(rng.normal(0.0, 500.0, n), -1500.0, 1500.0)
    return clean, clean + noise


def test_e24_formula_cross_check():
    rng = np.random.default_rng(3)
    sig = 2000.0 + rng.normal(0.0, 2500.0, 5000)
    r = HysteresisRelay(1500.0, -1500.0, 2000.0)
    h = run(r, sig)
    # literal (E.24) with h(t-) the previous output
    ref = [h[0]]
    for v in sig[1:]:
        fh = v - 2000.0
        ref.append(min(np.sign(fh + 1500.0), max(ref[-1], np.sign(fh - 1500.0))))
    assert np.array_equal(h, np.array(ref))
    assert n_switches(h) > 100


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_relay_chatters_hysteresis_switches_once_per_crossing(seed):
    clean, sig = noisy_force(seed)
    crossings = n_switches(np.where(clean - 2000.0 >= 0, 1, -1))
    assert crossings == 2
    h_relay = run(Relay(0.0, 2000.0), sig)
    h_hyst = run(HysteresisRelay(1500.0, -1500.0, 2000.0), sig)
    h_del = run(DelayedRelay(40, 0.0, 2000.0), sig)
    assert n_switches(h_relay) > 20 * crossings
    assert n_switches(h_hyst) == crossings
    assert n_switches(h_del) < n_switches(h_relay) / 5
    # hysteresis switches only once the force is past the band (F_L >= 3500 N or <= 500 N)
    idx = np.flatnonzero(np.diff(h_hyst)) + 1
    assert sig[idx[0]] >= 3500.0 and sig[idx[1]] <= 500.0


def test_delayed_relay_waits_n_samples():
    r = DelayedRelay(5)
    assert r.reset(-1.0) == -1
    out = [r.update(v) for v in [1, 1, 1, 1, 1, 1]]
    assert out == [-1, -1, -1, -1, 1, 1]
    out = [r.update(v) for v in [-1, -1, 1, -1, -1, -1, -1, -1]]
    assert out == [1, 1, 1, 1, 1, 1, 1, -1]


def test_initial_state_rule_e25():
    r = HysteresisRelay()
    assert r.reset(3600.0) == 1      # F_H = 1600 > alpha
    assert r.reset(400.0) == -1      # F_H = -1600 < beta
    assert r.reset(2000.0) == -1     # inside: the chosen initial mode
    assert HysteresisRelay(initial=1).reset(2000.0) == 1


@pytest.mark.parametrize('kwargs, match', [
    (dict(alpha=-1500.0, beta=1500.0), 'alpha must be above beta'),
    (dict(alpha=1500.0, beta=1500.0), 'alpha must be above beta'),
    (dict(alpha=math.nan), 'alpha must be finite'),
    (dict(offset=math.inf), 'offset must be finite'),
    (dict(initial=0), 'initial must be -1'),
])
def test_hysteresis_bad_thresholds_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        HysteresisRelay(**kwargs)


def test_other_bad_input():
    with pytest.raises(ValueError, match='delay_samples'):
        DelayedRelay(0)
    with pytest.raises(ValueError, match='delay_samples'):
        DelayedRelay(2.5)
    with pytest.raises(ValueError, match='threshold must be finite'):
        Relay(math.nan)
