"""Multiple Lyapunov functions (4.2, E.3.6): the candidate (E.36) along periodic switching.

The two linearised closed loops (E.27) are run alternately, position then force, each for
a fixed time, with the integral error reset to zero at every switch (E.3.4). The analysis
is local "in the vicinity to the switching point" (E.3.6): the state is the deviation
from the switching point, so references and affine terms drop out and both modes share
the equilibrium 0; the run starts from a perturbation at the switch. Along the run

    L(h) = W1(h) x_dot^2 + W2(h) P_L^2 + W3(h) (r(h) - y(h))^2          (E.36)

(deviations; ``r - y = -x`` in position, ``-F_L`` in force mode). The multiple-Lyapunov
condition (Branicky; 4.2) is that the value of ``L(h)`` at the end of each period of mode
``h`` does not exceed its value at the end of the previous period of that mode.

Which W: ``W_i(h)`` make each term dimensionless with the scale of the scenario (0.03 m/s
ramp speed; 3.5 MPa, the load pressure of 3500 N on A_bar; 1 mm position error; 500 N
force error) - the thesis only says they are positive and mode-dependent "for the sake of
better visualisation"; :data:`DEFAULT_W` lists them and the result repeats them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.linalg

from . import hydraulic_models as dm

__all__ = ['DEFAULT_W', 'DEFAULT_PERTURBATION', 'SwitchingResult', 'periodic_switching',
           'periodic_switching_study']

# W1 [s^2/m^2], W2 [1/Pa^2], W3 [1/m^2 or 1/N^2]
DEFAULT_W = {dm.POSITION: (1 / 0.03 ** 2, 1 / 3.5e6 ** 2, 1 / 1e-3 ** 2),
             dm.FORCE: (1 / 0.03 ** 2, 1 / 3.5e6 ** 2, 1 / 500.0 ** 2)}
# deviation at the switch: 1 mm, the 0.03 m/s ramp speed, 0.5 MPa, 500 N, e = 0
DEFAULT_PERTURBATION = (1e-3, 0.03, 0.5e6, 500.0, 0.0)


@dataclass(frozen=True)
class SwitchingResult:
    """A periodically switched run and its multiple-Lyapunov check."""

    t: np.ndarray                 # s
    mode: np.ndarray              # -1 / +1
    L: np.ndarray                 # value of L(h) of the active mode
    states: np.ndarray            # (5, N) deviations x_e
    end_values: dict[int, list[float]]
    non_increasing: bool
    W: dict[int, tuple[float, float, float]]
    periods: int
    durations: tuple[float, float]
    plots: list[str] = field(default_factory=list)

    def ours(self) -> dict:
        """The flat dict of the ``fig-e5`` entry."""
        return {'end_values_position': [float(v) for v in self.end_values[dm.POSITION]],
                'end_values_force': [float(v) for v in self.end_values[dm.FORCE]],
                'non_increasing': int(self.non_increasing),
                'W_position': list(self.W[dm.POSITION]), 'W_force': list(self.W[dm.FORCE]),
                'period_position_s': self.durations[0], 'period_force_s': self.durations[1]}

    def notes(self) -> str:
        """What was run and which W were used."""
        return ('Linearised closed loops (E.27) at the E.3.5 operating points with the Table '
                'E.2 gains, switched position -> force -> ... every '
                f'{self.durations[0]} s / {self.durations[1]} s, e reset at each switch, in '
                'deviations from the switching point (start: 1 mm, 0.03 m/s, 0.5 MPa, 500 N). '
                f'L(h) = W1 x_dot^2 + W2 P_L^2 + W3 (r - y)^2 (E.36) with W(position) = '
                f'{tuple(f"{w:.4g}" for w in self.W[dm.POSITION])}, W(force) = '
                f'{tuple(f"{w:.4g}" for w in self.W[dm.FORCE])} (1/scale^2 of 0.03 m/s, '
                '3.5 MPa, 1 mm / 500 N). non_increasing: the end value of each mode never '
                'exceeds that of its previous period.')

    def lines(self) -> list[str]:
        """Printable report."""
        out = ['multiple Lyapunov functions (E.36) at periodic switching:']
        for mode in (dm.POSITION, dm.FORCE):
            vals = ', '.join(f'{v:.4g}' for v in self.end_values[mode])
            out.append(f'  {dm.mode_name(mode):>8} end values: {vals}')
            out.append(f'  {"":>8} W = {tuple(f"{w:.4g}" for w in self.W[mode])}')
        out.append(f'  non-increasing: {"yes" if self.non_increasing else "NO"}')
        out.extend(f'  wrote {p}' for p in self.plots)
        return out


def _lyap(mode: int, xe: np.ndarray, W) -> np.ndarray:
    w1, w2, w3 = W
    err = xe[0] if mode == dm.POSITION else xe[3]
    return w1 * xe[1] ** 2 + w2 * xe[2] ** 2 + w3 * err ** 2


def periodic_switching(consts: dm.HydraulicConstants, ops: dict[int, dm.OperatingPoint],
                       gains: dict[int, object], *, durations=(0.5, 0.5), periods: int = 4,
                       x0=DEFAULT_PERTURBATION, W=None, dt: float = 5e-4,
                       rtol: float = 1e-9) -> SwitchingResult:
    """Run the switched linear closed loops and evaluate (E.36).

    Parameters
    ----------
    consts, ops, gains
        Plant constants, operating point and gains of each mode (keys -1, +1).
    durations : (float, float), s
        Time spent in position and in force mode per period.
    periods : int
        Number of position + force periods.
    x0 : 5 floats
        Deviation at the first switch ``(x [m], x_dot [m/s], P_L [Pa], F_L [N], e)``.
    W : dict, optional
        ``{mode: (W1, W2, W3)}``, all > 0; default :data:`DEFAULT_W`.
    rtol : float
        Tolerance of the non-increase test, relative to the largest end value.
    """
    if periods < 2:
        raise ValueError(f'periods must be >= 2 to compare consecutive periods, got {periods}')
    W = DEFAULT_W if W is None else W
    for mode in (dm.POSITION, dm.FORCE):
        if mode not in W or len(W[mode]) != 3 or min(W[mode]) <= 0:
            raise ValueError(f'W[{mode}] must be three positive weights, got {W.get(mode)}')
    if min(durations) <= 0:
        raise ValueError(f'durations must be positive, got {durations}')
    x = np.asarray(x0, float).copy()
    if x.shape != (5,):
        raise ValueError(f'x0 must be the 5 deviations (x, x_dot, P_L, F_L, e), got {x.size}')
    steps = {}
    for k, mode in enumerate((dm.POSITION, dm.FORCE)):
        loop = dm.paper_e_closed_loop(consts, ops[mode], gains[mode])
        n = max(1, int(round(durations[k] / dt)))
        steps[mode] = (scipy.linalg.expm(loop.A * (durations[k] / n)), n)
    ts, ms, Ls, xs = [], [], [], []
    ends = {dm.POSITION: [], dm.FORCE: []}
    t = 0.0
    for _ in range(periods):
        for k, mode in enumerate((dm.POSITION, dm.FORCE)):
            x[4] = 0.0   # integrator reset at the switch (E.3.4)
            Phi, n = steps[mode]
            h = durations[k] / n
            block = np.empty((5, n + 1))
            block[:, 0] = x
            for i in range(n):
                block[:, i + 1] = Phi @ block[:, i]
            x = block[:, -1].copy()
            L = _lyap(mode, block, W[mode])
            ts.append(t + h * np.arange(n + 1))
            ms.append(np.full(n + 1, mode))
            Ls.append(L)
            xs.append(block)
            ends[mode].append(float(L[-1]))
            t += durations[k]
    ok = True
    for mode in ends:
        v = np.asarray(ends[mode])
        if np.any(np.diff(v) > rtol * max(float(np.max(v)), 1e-300)):
            ok = False
    return SwitchingResult(np.concatenate(ts), np.concatenate(ms), np.concatenate(Ls),
                           np.hstack(xs), ends, ok, {m: tuple(W[m]) for m in W}, periods,
                           tuple(float(d) for d in durations))


def _plot(res: SwitchingResult, path: Path) -> None:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4.5))
    for mode, style, color in ((dm.POSITION, '-', 'tab:red'), (dm.FORCE, '--', 'tab:blue')):
        Lm = np.where(res.mode == mode, res.L, np.nan)
        ax.semilogy(res.t, Lm, style, color=color, label=f'L({mode:+d}) {dm.mode_name(mode)}')
        # end values
        idx = np.flatnonzero((res.mode == mode) & (np.roll(res.mode, -1) != mode))
        ax.semilogy(res.t[idx], res.L[idx], 'o', color=color, ms=5)
    ax.set_xlabel('t [s]')
    ax.set_ylabel('L(h) (E.36)')
    ax.set_title('multiple Lyapunov functions at periodic switching (Fig. E.5)')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def periodic_switching_study(periods: int = 4, out_dir=None, prefix: str = 'design_lyapunov',
                             durations=(0.1, 0.2)) -> SwitchingResult:
    """The Fig. E.5 study with the Table E.2 gains at the E.3.5 operating points."""
    from dataclasses import replace

    from pwa_controller.gains import GAIN_PRESETS

    from .paper_e import load_plant_params

    params = load_plant_params('paper_e')
    consts = dm.hydraulic_constants(params)
    ops = {m: dm.printed_operating_point(params, m) for m in (dm.POSITION, dm.FORCE)}
    gs = GAIN_PRESETS['paper_e']
    res = periodic_switching(consts, ops, {m: gs.for_mode(m) for m in ops},
                             durations=durations, periods=periods)
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        name = f'{prefix}_multiple_lyapunov.png'
        _plot(res, out_dir / name)
        res = replace(res, plots=[name])
    return res
