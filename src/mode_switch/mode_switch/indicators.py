"""Performance indicators of the hybrid runs (D.17), from plain arrays.

The one implementation that the in-process runs (:mod:`mode_switch.scenarios`) and the bag
analysis (``pwa_bringup``) both call. It takes time series only: ``t``, ``mode`` (-1/+1),
``ref`` (the reference of the active mode: m in position, N in force), ``x`` and ``f_l``.

Per mode, with the control error ``e = y - r`` (same sign as ``e_dot`` of the controller):

``ise``
    ``int e^2 dt`` (D.17), trapezoid-free rectangle sum ``sum(e_i^2) dt_i``; unit m^2 s or
    N^2 s.
``ise_sum``
    ``sum(e_i^2)`` without the sampling period. Table D.2's printed ISE equals its MSE times
    the number of samples, so the thesis evidently summed samples; this key is comparable.
``mse``
    ``mean(e_i^2)`` over the samples of the mode.
``sse``
    mean of ``e_i`` over the steady-state samples (D.17): by default the last
    ``sse_window`` seconds of each phase of the mode, leaving out the ``sse_guard`` seconds
    just before a switch (the contact transient).

Plus the switch times and counts, and the force overshoot at contact: the largest
``F_L - r`` within ``overshoot_window`` seconds after the first switch to force control.
"""

from __future__ import annotations

import numpy as np

__all__ = ['indicators', 'mode_errors', 'phases']


def _arrays(t, mode, ref, x, f_l):
    t = np.asarray(t, float)
    arrs = [np.asarray(a, float) for a in (mode, ref, x, f_l)]
    n = t.size
    if t.ndim != 1 or n < 2:
        raise ValueError(f'indicators: t must be 1-D with >= 2 samples, got shape {t.shape}')
    for name, a in zip(('mode', 'ref', 'x', 'f_l'), arrs):
        if a.shape != t.shape:
            raise ValueError(f'indicators: {name} has shape {a.shape}, t has {t.shape}')
    if np.any(np.diff(t) <= 0):
        raise ValueError('indicators: t must be strictly increasing')
    m = arrs[0]
    if not np.all(np.isin(m, (-1.0, 1.0))):
        bad = m[~np.isin(m, (-1.0, 1.0))][0]
        raise ValueError(f'indicators: mode must be -1 or +1, found {bad}')
    return t, m.astype(int), arrs[1], arrs[2], arrs[3]


def phases(mode) -> list[tuple[int, int, int]]:
    """Contiguous runs of one mode as ``(mode, first index, last index + 1)``."""
    m = np.asarray(mode)
    cuts = np.flatnonzero(np.diff(m)) + 1
    starts = np.concatenate([[0], cuts])
    ends = np.concatenate([cuts, [m.size]])
    return [(int(m[s]), int(s), int(e)) for s, e in zip(starts, ends)]


def mode_errors(t, mode, ref, x, f_l) -> tuple[np.ndarray, np.ndarray]:
    """Position error ``x - r`` and force error ``F_L - r``, NaN outside their mode."""
    t, m, r, x, f = _arrays(t, mode, ref, x, f_l)
    ep = np.where(m == -1, x - r, np.nan)
    ef = np.where(m == 1, f - r, np.nan)
    return ep, ef


def indicators(t, mode, ref, x, f_l, sse_window: float = 0.5, sse_guard: float = 0.05,
               overshoot_window: float = 0.5) -> dict[str, float | int | list[float]]:
    """(D.17) indicators and switching facts of one run.

    Parameters
    ----------
    t, mode, ref, x, f_l : array_like, same length
        Time [s], mode (-1/+1), active reference, position [m], load force [N].
    sse_window : float
        Length [s] of the steady-state window at the end of every phase.
    sse_guard : float
        Seconds left out before a switch.
    overshoot_window : float
        Seconds after the first switch to force in which the overshoot is taken.

    Returns
    -------
    dict
        Flat: ``sse_position``, ``ise_position``, ``ise_sum_position``, ``mse_position``,
        ``n_position`` and the same for ``force``; ``switches_to_force``,
        ``switches_to_position``, ``switch_times_s``, ``t_switch_force_s``,
        ``t_switch_position_s`` (first of each, NaN if none), ``overshoot_at_contact_n``,
        ``overshoot_at_contact_pct``, ``final_position_m``.
    """
    t, m, r, x, f = _arrays(t, mode, ref, x, f_l)
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2]))
    err = np.where(m == -1, x - r, f - r)
    out: dict[str, float | int | list[float]] = {}
    ph = phases(m)
    for label, h in (('position', -1), ('force', 1)):
        sel = m == h
        e = err[sel]
        out[f'n_{label}'] = int(sel.sum())
        if e.size == 0:
            for k in ('sse', 'ise', 'ise_sum', 'mse'):
                out[f'{k}_{label}'] = float('nan')
            continue
        out[f'ise_{label}'] = float(np.sum(e ** 2 * dt[sel]))
        out[f'ise_sum_{label}'] = float(np.sum(e ** 2))
        out[f'mse_{label}'] = float(np.mean(e ** 2))
        ss = np.zeros(t.size, bool)
        for hh, i0, i1 in ph:
            if hh != h:
                continue
            t_end = t[i1 - 1] - (sse_guard if i1 < t.size else 0.0)
            ss |= (t >= max(t_end - sse_window, t[i0])) & (t <= t_end) & \
                (np.arange(t.size) >= i0) & (np.arange(t.size) < i1)
        out[f'sse_{label}'] = float(np.mean(err[ss])) if ss.any() else float('nan')
    sw = np.flatnonzero(np.diff(m)) + 1
    to_force = [float(t[i]) for i in sw if m[i] == 1]
    to_pos = [float(t[i]) for i in sw if m[i] == -1]
    out['switches_to_force'] = len(to_force)
    out['switches_to_position'] = len(to_pos)
    out['switch_times_s'] = [float(t[i]) for i in sw]
    out['t_switch_force_s'] = to_force[0] if to_force else float('nan')
    out['t_switch_position_s'] = to_pos[0] if to_pos else float('nan')
    if to_force:
        i0 = int(sw[m[sw] == 1][0])
        win = (t >= t[i0]) & (t <= t[i0] + overshoot_window) & (m == 1)
        over = float(np.max(f[win] - r[win]))
        out['overshoot_at_contact_n'] = over
        out['overshoot_at_contact_pct'] = 100.0 * over / float(abs(r[i0])) if r[i0] else \
            float('nan')
    else:
        out['overshoot_at_contact_n'] = float('nan')
        out['overshoot_at_contact_pct'] = float('nan')
    out['final_position_m'] = float(x[-1])
    return out
