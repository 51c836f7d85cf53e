"""The closed loop in one process: plant, controller and supervisor, no ROS.

Per sample ``k`` (period ``dt``, 2 kHz on the rig):

1. ``y = plant.measure()`` (with sensor noise if the plant has sensors),
2. ``mode, ref = supervisor.update(t, y)``,
3. ``u = controller.step(y, mode, ref, dt)``,
4. ``plant.step(u, dt)`` (zero-order hold of ``u`` over the period).

The ROS graph (issue 7) runs the same three objects in three nodes. The loop itself only
records; the per-step Python overhead here is a few list stores (the plant's step dominates).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

__all__ = ['LoopResult', 'run_loop', 'print_progress']


@dataclass
class LoopResult:
    """Time series of one closed-loop run (one row per control step).

    Attributes
    ----------
    t : ndarray (N,)
        Sample times [s] (the time of the measurement).
    y : ndarray (N, F)
        Measurements fed to the controller, columns ``fields``.
    y_true : ndarray (N, F) or None
        Noise-free outputs at the same instants.
    mode, ref, ref_position, ref_force : ndarray (N,)
        Mode (-1/+1), active reference, and both references [m], [N].
    u, u_c, e : ndarray (N,)
        Valve command, law output before compensation, integral error.
    fields : tuple of str
        Column names of ``y``.
    seconds : float
        Wall-clock time of the run.
    """

    t: np.ndarray
    y: np.ndarray
    y_true: np.ndarray | None
    mode: np.ndarray
    ref: np.ndarray
    ref_position: np.ndarray
    ref_force: np.ndarray
    u: np.ndarray
    u_c: np.ndarray
    e: np.ndarray
    fields: tuple[str, ...]
    seconds: float = 0.0
    meta: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        """Measured column by field name, e.g. ``res['f_l']``."""
        try:
            return self.y[:, self.fields.index(name)]
        except ValueError:
            raise KeyError(f'LoopResult: no field {name!r}; fields are {self.fields}') from None

    def true(self, name: str) -> np.ndarray:
        """Noise-free column by field name."""
        if self.y_true is None:
            raise KeyError('LoopResult: the run did not record noise-free outputs')
        return self.y_true[:, self.fields.index(name)]

    @property
    def steps_per_second(self) -> float:
        return self.t.size / self.seconds if self.seconds > 0 else float('nan')


def run_loop(plant, controller, supervisor, t_end: float, dt: float = 5e-4,
             record_true: bool = True, fields: tuple[str, ...] | None = None,
             progress: Callable[[float], None] | None = None) -> LoopResult:
    """Run the closed loop from ``plant.t`` for ``t_end - plant.t`` seconds.

    Parameters
    ----------
    plant
        ``step(u, dt)``, ``measure() -> array`` (or, used first, ``measure_values() ->
        list``), ``t``, ``true_output() -> array`` (``pwa_plant.hydraulics.HydraulicPlant``).
    controller
        ``step(y, mode, ref, dt) -> u`` (:class:`~pwa_controller.controller.HybridController`);
        ``u_c`` and ``e`` attributes are recorded when present.
    supervisor
        ``update(t, y) -> (mode, ref)`` (``mode_switch.supervisor.Supervisor``);
        ``ref_position`` / ``ref_force`` recorded when present.
    t_end : float
        End time [s].
    dt : float
        Control period [s].
    record_true : bool
        Also record ``plant.true_output()`` each step.
    fields : tuple of str, optional
        Column names; default ``pwa_plant.hydraulics.MEASUREMENT_FIELDS``.
    progress : callable, optional
        Called with the fraction done about every 10 % (e.g. to print).

    Returns
    -------
    LoopResult
    """
    if not dt > 0.0:
        raise ValueError(f'run_loop: dt must be > 0, got {dt!r}')
    t0 = float(plant.t)
    n = int(round((t_end - t0) / dt))
    if n < 1:
        raise ValueError(f'run_loop: t_end = {t_end} leaves no step after t = {t0}')
    if fields is None:
        from pwa_plant.hydraulics import MEASUREMENT_FIELDS as fields  # noqa: N811
    ts = t0 + dt * np.arange(n)
    # measure_values(): the list the loop needs, without building an array first
    measure = getattr(plant, 'measure_values', None)
    if measure is None:
        def measure(_m=plant.measure):
            return _m().tolist()
    pstep = plant.step
    true_output = plant.true_output if record_true else None
    sup_update, ctl_step = supervisor.update, controller.step
    has_uc = hasattr(controller, 'u_c')
    has_rp = hasattr(supervisor, 'ref_position')
    # per-step records go into Python lists (appending is cheaper than numpy item stores)
    ys: list = []
    yt: list = []
    rec: list = []
    ys_append, yt_append, rec_append = ys.append, yt.append, rec.append
    nan = float('nan')
    tick = max(n // 10, 1)
    wall = time.perf_counter()
    for k, t in enumerate(ts.tolist()):
        yl = measure()
        ys_append(yl)
        if true_output is not None:
            yt_append(true_output().tolist())
        h, r = sup_update(t, yl)
        u = ctl_step(yl, h, r, dt)
        pstep(u, dt)
        rec_append((h, r, u,
                    controller.u_c if has_uc else nan, controller.e if has_uc else nan,
                    supervisor.ref_position if has_rp else nan,
                    supervisor.ref_force if has_rp else nan))
        if progress is not None and (k + 1) % tick == 0:
            progress((k + 1) / n)
    wall = time.perf_counter() - wall
    cols = np.array(rec, dtype=float).T
    y_arr = np.array(ys, dtype=float)
    if y_arr.shape[1] != len(fields):
        raise ValueError(f'run_loop: the plant measures {y_arr.shape[1]} values, fields names '
                         f'{len(fields)}')
    return LoopResult(t=ts, y=y_arr, y_true=np.array(yt, dtype=float) if record_true else None,
                      mode=cols[0], ref=cols[1], ref_position=cols[5], ref_force=cols[6],
                      u=cols[2], u_c=cols[3], e=cols[4], fields=tuple(fields), seconds=wall)


def print_progress(label: str) -> Callable[[float], None]:
    """A ``progress`` callback that prints ``label: 40 %`` lines to stderr."""
    def _p(frac: float) -> None:
        print(f'{label}: {100 * frac:.0f} %', file=sys.stderr, flush=True)
    return _p
