"""Step-response figures of recorded signals (rise, settling, overshoot); pure, generic.

A recorded run holds a controlled output ``y(t)`` and its reference ``r(t)``. Every jump of
``r`` starts one step segment (up to the next jump); a constant reference gives one segment
from the first sample (the response from the initial state). On each segment the response is
shifted to start at 0 and handed to python-control's ``step_info`` (the textbook
definitions: rise time between 10 % and 90 % of the step, settling time to within 2 % of the
final value, overshoot in percent of the step), with the final value taken as the segment's
reference (what the loop was asked to reach), or the segment's last sample if
``final='last'``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

__all__ = ['StepMetrics', 'step_metrics', 'step_responses', 'step_segments']


@dataclass(frozen=True)
class StepMetrics:
    """One step of a recorded response (times in the unit of ``t``, from the step)."""

    t_step: float            # time of the reference jump
    y_start: float           # output at the jump
    y_final: float           # target (reference) or last sample
    step: float              # y_final - y_start
    rise_time: float         # 10 % -> 90 % of the step (nan: never reached)
    settling_time: float     # from the jump until |y - y_final| stays < 2 % |step|
    overshoot_pct: float     # max excursion beyond y_final, % of |step|
    peak_time: float         # from the jump to the largest excursion
    duration: float          # length of the segment

    def as_dict(self) -> dict[str, float]:
        """Plain dict (JSON)."""
        return asdict(self)


def step_segments(t: np.ndarray, ref: np.ndarray, rel_tol: float = 1e-6,
                  min_samples: int = 5) -> list[tuple[int, int]]:
    """``[(i0, i1), ...]``: index ranges of constant reference after each jump.

    A jump is a change of ``ref`` larger than ``rel_tol`` times its range (a ramp sampled
    finely has no jump); segments shorter than ``min_samples`` are dropped. A reference that
    never jumps gives the whole record as one segment.
    """
    t = np.asarray(t, dtype=float)
    ref = np.asarray(ref, dtype=float)
    if t.shape != ref.shape or t.ndim != 1:
        raise ValueError(f'step_segments: t and ref must be 1-D of one length, got '
                         f'{t.shape} and {ref.shape}')
    ok = np.isfinite(ref)
    if t.size < min_samples or not ok.any():
        return []
    span = float(np.ptp(ref[ok]))
    jumps = np.flatnonzero(np.abs(np.diff(ref)) > rel_tol * max(span, 1e-300)) + 1 \
        if span > 0 else np.zeros(0, int)
    starts = [0, *jumps.tolist()]
    ends = [*jumps.tolist(), t.size]
    segs = [(a, b) for a, b in zip(starts, ends) if b - a >= min_samples]
    # a ramp: every sample is a "jump"; no segment is long enough -> none
    return segs


def step_metrics(t: np.ndarray, y: np.ndarray, y_final: float | None = None,
                 settling: float = 0.02, rise: tuple[float, float] = (0.1, 0.9)
                 ) -> StepMetrics:
    """Figures of one step response ``y(t)`` starting at ``t[0]``, ``y[0]``.

    ``y_final`` defaults to the last sample. ``settling`` and ``rise`` are fractions of the
    step (python-control's ``SettlingTimeThreshold`` and ``RiseTimeLimits``).
    """
    import control

    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.shape != y.shape or t.ndim != 1 or t.size < 2:
        raise ValueError(f'step_metrics: t and y must be 1-D of one length >= 2, got '
                         f'{t.shape} and {y.shape}')
    y0 = float(y[0])
    yf = float(y[-1]) if y_final is None else float(y_final)
    step = yf - y0
    nan = math.nan
    tt = t - t[0]
    if not (math.isfinite(step) and step != 0 and np.isfinite(y).all()):
        return StepMetrics(float(t[0]), y0, yf, step, nan, nan, nan, nan, float(tt[-1]))
    yn = (y - y0) / step           # unit step, rising
    try:
        info = control.step_info(yn, tt, yfinal=1.0, SettlingTimeThreshold=settling,
                                 RiseTimeLimits=rise)
        rise_time = info['RiseTime']
        overshoot = info['Overshoot']
    except IndexError:             # never reaches the rise limits
        rise_time, overshoot = nan, max(0.0, 100.0 * (float(yn.max()) - 1.0))
    outside = np.flatnonzero(np.abs(yn - 1.0) >= settling)
    settled = 0 if outside.size == 0 else int(outside[-1]) + 1
    settling_time = float(tt[settled]) if settled < tt.size else nan
    peak = int(np.argmax(yn))
    return StepMetrics(float(t[0]), y0, yf, step, float(rise_time), settling_time,
                       float(overshoot), float(tt[peak]), float(tt[-1]))


def step_responses(t: np.ndarray, ref: np.ndarray, y: np.ndarray, final: str = 'reference',
                   **kw) -> list[StepMetrics]:
    """:func:`step_metrics` of ``y`` on every :func:`step_segments` segment of ``ref``.

    ``final``: 'reference' (the segment's reference value is the target) or 'last'.
    """
    if final not in ('reference', 'last'):
        raise ValueError(f"step_responses: final must be 'reference' or 'last', got {final!r}")
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    ref = np.asarray(ref, dtype=float)
    out = []
    for i0, i1 in step_segments(t, ref):
        yf = float(ref[i1 - 1]) if final == 'reference' else None
        out.append(step_metrics(t[i0:i1], y[i0:i1], yf, **kw))
    return out
