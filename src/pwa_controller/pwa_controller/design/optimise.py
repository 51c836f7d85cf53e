"""Optimal state feedback (3.5.1, D.3.5): least squares on closed-loop simulations.

The gains of one mode are tuned by ``scipy.optimize.least_squares`` (trust-region
reflective, finite-difference Jacobian) on residuals sampled from a closed-loop run of the
project's own loop (``pwa_controller.loop.run_loop`` with ``HybridController``, the dead-zone
compensator, the 100 Hz LPF and the valve saturation) around the PWA plant model
(``HydraulicPlant(model='pwa')``, the model Paper D tuned on), with the Paper D parameters:

- position (D.15): ``min int ((r - x) t + u_d t)^2 dt``, ramp ``r = 0.05 t`` m from rest in
  free motion; ``u_d`` is the compensated command minus its saturated value
  (``u_f - sat(u_f)``), the part the valve cannot follow. ``K4 = 0`` (no external force);
  free gains ``K1, K2, K3, Ki``.
- force (D.16): ``min int ((r - F_L) t)^2 dt``, ``r = 3500 N`` from rest in contact with
  the hard stop; ``K1 = 0`` (no motion in contact); free gains ``K2, K3, K4, Ki``.

Residual ``j`` is the integrand at sample ``j`` times ``sqrt(dt)``, so the sum of squares is
the integral. The variables are the gains normalised by the start values (Figs. D.3/D.4
plot them so), bounded to ``[1e-3, 1e3]`` times the start. No feed-forward (D.6).

The optimiser prints its progress (evaluation count, cost, normalised gains) to stderr.
"""

from __future__ import annotations

import inspect
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import hydraulic_models as dm
from .paper_e import load_plant_params

__all__ = ['PAPER_D_START', 'TABLE_D1', 'FREE_GAINS', 'ScenarioD', 'SCENARIOS_D',
           'OptimisationResult', 'simulate_mode', 'cost_terms', 'optimise_mode',
           'optimisation_study', 'table_d1_order']

# (K1, K2, K3, K4, Ki); D.3.5: "[50, 0.001, 1E-8, 1E-6, 5000]" and
# "[6E-7, 3E-4, 5E-8, 2E-5, 1.4E-3]", read in the order of the gain vector k of (D.6)
PAPER_D_START = {dm.POSITION: (50.0, 0.001, 1e-8, 1e-6, 5000.0),
                 dm.FORCE: (6e-7, 3e-4, 5e-8, 2e-5, 1.4e-3)}
# Table D.1, (K1, K2, K3, K4, Ki)
TABLE_D1 = {dm.POSITION: (73.3, 9e-4, 1.65e-8, 0.0, 5e3),
            dm.FORCE: (0.0, 3.1e-4, 5e-8, 2.5e-9, 0.0014)}
FREE_GAINS = {dm.POSITION: ('K1', 'K2', 'K3', 'Ki'), dm.FORCE: ('K2', 'K3', 'K4', 'Ki')}


def table_d1_order(k: Sequence[float]) -> list[float]:
    """``(K1, K2, K3, K4, Ki)`` -> the row order of Table D.1 ``(Ki, K1, K2, K3, K4)``."""
    k = list(map(float, k))
    return [k[4], k[0], k[1], k[2], k[3]]


@dataclass(frozen=True)
class ScenarioD:
    """The closed-loop run behind a cost function."""

    mode: int
    t_end: float          # s
    ramp: float = 0.05    # m/s, (D.15)
    force: float = 3500.0  # N, (D.16)
    params: str = 'paper_d'
    model: str = 'pwa'
    sensors: str = 'ideal'   # 'ideal' (true values) or 'rig' (SensorConfig.rig(): 350 N noise)
    seed: int = 0            # noise seed, the same in every run (common random numbers)


SCENARIOS_D = {dm.POSITION: ScenarioD(dm.POSITION, 2.0), dm.FORCE: ScenarioD(dm.FORCE, 1.5)}


class _FixedMode:
    """A supervisor that holds one mode: ``update(t, y) -> (mode, r(t))``."""

    def __init__(self, mode: int, ref) -> None:
        self.mode = mode
        self.ref = ref

    def update(self, t: float, y) -> tuple[int, float]:
        return self.mode, self.ref(t)


def _gain_set(mode: int, k: Sequence[float], ff: float = 0.0):
    from pwa_controller.gains import GainSet, ModeGains

    g = ModeGains.from_vector(tuple(k), ff=ff)
    other = ModeGains.from_vector((0.0, 0.0, 0.0, 0.0, 0.0))
    return GainSet(g, other, name='optimisation') if mode == dm.POSITION else \
        GainSet(other, g, name='optimisation')


def simulate_mode(scenario: ScenarioD, k: Sequence[float], params=None, ff: float = 0.0):
    """Run the closed loop of ``scenario`` with gains ``k = (K1, K2, K3, K4, Ki)``.

    ``ff`` is the feed-forward gain (0 in Paper D, K1 / K4 in Paper E).
    """
    from pwa_controller.compensator import DeadZoneCompensator
    from pwa_controller.controller import HybridController
    from pwa_controller.loop import run_loop
    from pwa_controller.lpf import SecondOrderLowPass
    from pwa_plant.hydraulics import HydraulicPlant

    params = load_plant_params(scenario.params) if params is None else params
    if scenario.sensors == 'ideal':
        sensors = None
    elif scenario.sensors == 'rig':
        from pwa_plant.hydraulics import SensorConfig

        sensors = SensorConfig.rig()
    else:
        raise ValueError(f"sensors must be 'ideal' or 'rig', got {scenario.sensors!r}")
    common = dict(model=scenario.model, sensors=sensors, seed=scenario.seed,
                  on_violation='record')
    if scenario.mode == dm.POSITION:
        plant = HydraulicPlant(params, environment='free', **common)
        slope = scenario.ramp
        sup = _FixedMode(dm.POSITION, lambda t: slope * t)
    else:
        plant = HydraulicPlant(params, environment='hard_stop', x0={'x': params.x_s}, **common)
        level = scenario.force
        sup = _FixedMode(dm.FORCE, lambda t: level)
    ctl = HybridController(_gain_set(scenario.mode, k, ff), DeadZoneCompensator(params.deadzone),
                           SecondOrderLowPass(100.0, 2000.0), u_max=1.0)
    return run_loop(plant, ctl, sup, scenario.t_end, record_true=False)


def cost_terms(scenario: ScenarioD, res, u_max: float = 1.0) -> np.ndarray:
    """Residuals of (D.15) or (D.16) from a run (integrand at each sample times sqrt(dt))."""
    t = res.t
    dt = float(t[1] - t[0])
    if scenario.mode == dm.POSITION:
        if 'u_f' not in res.meta:
            raise ValueError('cost_terms: the run lacks the compensated command u_f '
                             "(res.meta['u_f']); use _simulate_with_uf")
        u_f = res.meta['u_f']
        u_d = u_f - np.clip(u_f, -u_max, u_max)
        f = (res.ref - res['x']) * t + u_d * t
    else:
        f = (res.ref - res['f_l']) * t
    f = np.where(np.isfinite(f), f, 1e6)
    return f * np.sqrt(dt)


@dataclass
class OptimisationResult:
    """History and outcome of one least-squares run."""

    mode: int
    start: np.ndarray            # (K1..Ki)
    gains: np.ndarray            # (K1..Ki), optimised
    cost_start: float            # S = sum of squares at the start
    cost: float                  # S at the optimum
    cost_table_d1: float         # S of the Table D.1 gains in the same scenario
    iterations: int
    nfev: int
    message: str
    history_cost: list[float] = field(default_factory=list)       # per iteration
    history_theta: list[list[float]] = field(default_factory=list)  # normalised free gains
    seconds: float = 0.0
    plots: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        """Printable report."""
        name = dm.mode_name(self.mode)
        out = [f'{name} optimisation ({"D.15" if self.mode == dm.POSITION else "D.16"}): '
               f'{self.iterations} iterations, {self.nfev} simulations, {self.seconds:.1f} s; '
               f'{self.message}',
               f'  cost S: start {self.cost_start:.6g} -> {self.cost:.6g} '
               f'(Table D.1 gains: {self.cost_table_d1:.6g})']
        for label, k in (('start', self.start), ('optimum', self.gains),
                         ('Table D.1', TABLE_D1[self.mode])):
            vals = ', '.join(f'{n}={v:.4g}' for n, v in
                             zip(('Ki', 'K1', 'K2', 'K3', 'K4'), table_d1_order(k)))
            out.append(f'  {label:>9}: {vals}')
        out.extend(f'  wrote {p}' for p in self.plots)
        return out


def _start_vector(mode: int, start) -> np.ndarray:
    if isinstance(start, str):
        if start == 'paper':
            return np.asarray(PAPER_D_START[mode], float)
        if start == 'table':
            return np.asarray(TABLE_D1[mode], float)
        raise ValueError(f"start must be 'paper', 'table' or 5 gains, got {start!r}")
    return dm.gain_vector(start)


def optimise_mode(mode: int, *, start='paper', max_nfev: int = 60, progress: bool = True,
                  out_dir=None, scenario: ScenarioD | None = None, prefix: str = 'design',
                  params=None) -> OptimisationResult:
    """Least-squares gain optimisation of one mode from a start point (D.15)/(D.16).

    Parameters
    ----------
    mode : -1 or +1
    start : 'paper', 'table' or 5 gains (K1, K2, K3, K4, Ki)
        ``'paper'``: the printed start points of D.3.5; ``'table'``: Table D.1.
    max_nfev : int
        Budget of closed-loop simulations (the finite-difference Jacobian costs one per
        free gain per iteration).
    progress : bool
        Print one line per simulation to stderr.
    out_dir : path, optional
        Write ``<prefix>_<mode>_convergence.png`` (Figs. D.3/D.4).
    """
    from scipy.optimize import least_squares

    dm.mode_name(mode)
    if max_nfev < 2:
        raise ValueError(f'max_nfev must be >= 2, got {max_nfev}')
    scenario = SCENARIOS_D[mode] if scenario is None else scenario
    params = load_plant_params(scenario.params) if params is None else params
    k0 = _start_vector(mode, start)
    free = [dm.GAIN_NAMES.index(g) for g in FREE_GAINS[mode]]
    fixed = [i for i in range(5) if i not in free]
    k_base = k0.copy()
    k_base[fixed] = 0.0      # K4 = 0 in position, K1 = 0 in force (D.3.5)
    scale = k0[free].copy()
    if np.any(scale <= 0):
        bad = [dm.GAIN_NAMES[i] for i in free if k0[i] <= 0]
        raise ValueError(f'{dm.mode_name(mode)} optimisation: start gains {bad} must be > 0 '
                         '(the variables are normalised by them)')
    n_eval = [0]
    t_wall = time.perf_counter()

    def gains_of(theta):
        k = k_base.copy()
        k[free] = theta * scale
        return k

    def residuals(theta):
        res = _simulate_with_uf(scenario, gains_of(theta), params)
        r = cost_terms(scenario, res)
        n_eval[0] += 1
        if progress:
            print(f'[{dm.mode_name(mode)} optimisation] simulation {n_eval[0]:4d}: '
                  f'S = {float(r @ r):.6g}, gains/start = '
                  f'{np.array2string(np.asarray(theta), precision=4)}', file=sys.stderr,
                  flush=True)
        return r

    hist_cost: list[float] = []
    hist_theta: list[list[float]] = []
    r0 = residuals(np.ones(len(free)))
    hist_cost.append(float(r0 @ r0))
    hist_theta.append([1.0] * len(free))

    def callback(intermediate_result):
        hist_cost.append(2.0 * float(intermediate_result.cost))
        hist_theta.append([float(v) for v in intermediate_result.x])

    kw = dict(method='trf', bounds=(1e-3, 1e3), x_scale=1.0, diff_step=1e-3,
              max_nfev=max_nfev, xtol=1e-6, ftol=1e-8)
    if 'callback' in inspect.signature(least_squares).parameters:
        kw['callback'] = callback
    try:
        sol = least_squares(residuals, np.ones(len(free)), **kw)
    except (ValueError, FloatingPointError) as exc:
        raise ValueError(f'{dm.mode_name(mode)} optimisation failed: {exc}') from None
    if len(hist_cost) == 1 or hist_theta[-1] != [float(v) for v in sol.x]:
        hist_cost.append(float(2.0 * sol.cost))
        hist_theta.append([float(v) for v in sol.x])
    k_opt = gains_of(sol.x)
    r_tab = cost_terms(scenario, _simulate_with_uf(scenario, TABLE_D1[mode], params))
    out = OptimisationResult(mode, k0, k_opt, hist_cost[0], float(2.0 * sol.cost),
                             float(r_tab @ r_tab), len(hist_cost) - 1, int(sol.nfev),
                             str(sol.message), hist_cost, hist_theta,
                             time.perf_counter() - t_wall)
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        name = f'{prefix}_{dm.mode_name(mode)}_convergence.png'
        plot_convergence([out], out_dir / name)
        out.plots = [name]
    return out


def _simulate_with_uf(scenario, k, params, ff: float = 0.0):
    """:func:`simulate_mode`, keeping the compensated command ``u_f`` for (D.15)."""
    from pwa_controller.compensator import DeadZoneCompensator

    res = simulate_mode(scenario, k, params, ff=ff)
    comp = DeadZoneCompensator(params.deadzone)
    res.meta['u_f'] = comp.apply(res.u_c)
    return res


def plot_convergence(results: Sequence[OptimisationResult], path, title: str = '') -> None:
    """Cost and normalised gains over the iterations (Figs. D.3/D.4), one column per run."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    n = len(results)
    fig, axes = plt.subplots(2, n, figsize=(5.5 * n, 6), squeeze=False, sharex='col')
    for j, res in enumerate(results):
        it = np.arange(len(res.history_cost))
        axes[0, j].semilogy(it, res.history_cost, 'o-')
        axes[0, j].set_ylabel('cost S')
        th = np.asarray(res.history_theta)
        for i, g in enumerate(FREE_GAINS[res.mode]):
            axes[1, j].plot(it, th[:, i], 'o-', ms=3, label=f'{g}/{g}_0')
        axes[1, j].set_ylabel('normalised gains')
        axes[1, j].set_xlabel('iteration')
        axes[1, j].legend(fontsize=8)
        start = ', '.join(f'{v:.3g}' for v in table_d1_order(res.start))
        axes[0, j].set_title(f'{dm.mode_name(res.mode)}, start [{start}]', fontsize=9)
        for ax in axes[:, j]:
            ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def optimisation_study(out_dir: Path, quick: bool):
    """The ``fig-d3-d4`` reproduce entry: both modes from the printed start points.

    Headline (primary keys): noise-free from the D.3.5 start points, since sensor noise puts
    a floor under the (D.16) cost that no gain can remove. Full run also: with the rig's force
    noise (``SensorConfig.rig()``: the one derived value, 350 N std, fixed seed) from D.3.5
    (``*_noise_350n``), and noise-free from x0.5, x2 and Table D.1 to show how flat the
    minimum is. Quick run: noise-free from D.3.5 with a budget of 12 simulations (not
    converged).
    """
    from pwa_plant.hydraulics.sensors import FORCE_NOISE_STD
    from pwa_plant.reproduce_api import StudyResult

    out_dir = Path(out_dir)
    nfev = 12 if quick else 150
    primary = {}
    noisy = {}
    ideal_runs = {}
    plots = []
    for mode in (dm.POSITION, dm.FORCE):
        base = SCENARIOS_D[mode]
        label = dm.mode_name(mode)
        print(f'fig-d3-d4: {label}, noise-free, D.3.5 start', file=sys.stderr)
        primary[mode] = optimise_mode(mode, start='paper', max_nfev=nfev, progress=not quick,
                                      scenario=base)
        runs = [primary[mode]]
        if not quick:
            print(f'fig-d3-d4: {label}, rig force noise {FORCE_NOISE_STD:g} N, D.3.5 start',
                  file=sys.stderr)
            noisy[mode] = optimise_mode(mode, start='paper', max_nfev=nfev, progress=True,
                                        scenario=replace(base, sensors='rig'))
            ideal_runs[mode] = []
            for st in ('x0.5', 'x2', 'table'):
                print(f'fig-d3-d4: {label}, noise-free, start {st}', file=sys.stderr)
                ideal_runs[mode].append(optimise_mode(mode, start=_named_start(mode, st),
                                                      max_nfev=nfev, progress=True,
                                                      scenario=base))
            runs = [primary[mode], noisy[mode], *ideal_runs[mode]]
        name = f'fig-d3-d4_{label}_convergence.png'
        plot_convergence(runs, out_dir / name,
                         title=f'{label}: cost and normalised gains '
                               f'({"D.15" if mode == dm.POSITION else "D.16"})'
                               + ('' if quick else '; noise-free, then with force noise, '
                                  'then other starts'))
        plots.append(name)
    pos, force = primary[dm.POSITION], primary[dm.FORCE]
    ours = {
        'gains_position': table_d1_order(pos.gains),
        'gains_force': table_d1_order(force.gains),
        'cost_position': pos.cost, 'cost_force': force.cost,
        'cost_start_position': pos.cost_start, 'cost_start_force': force.cost_start,
        'cost_table_d1_position': pos.cost_table_d1, 'cost_table_d1_force': force.cost_table_d1,
        'table_d1_costs_more_than_start_position':
            'yes' if pos.cost_table_d1 > pos.cost_start else 'no',
        'table_d1_costs_more_than_start_force':
            'yes' if force.cost_table_d1 > force.cost_start else 'no',
        'iterations': [pos.iterations, force.iterations],
        'nfev': [pos.nfev, force.nfev],
        'sensors': 'ideal',
    }
    tag = f'noise_{FORCE_NOISE_STD:.0f}n'
    for mode, label in ((dm.POSITION, 'position'), (dm.FORCE, 'force')):
        if mode in noisy:
            r = noisy[mode]
            ours[f'gains_{label}_{tag}'] = table_d1_order(r.gains)
            ours[f'cost_{label}_{tag}'] = r.cost
            ours[f'cost_start_{label}_{tag}'] = r.cost_start
            ours[f'cost_table_d1_{label}_{tag}'] = r.cost_table_d1
        for r, st in zip(ideal_runs.get(mode, []), ('x05', 'x2', 'table')):
            ours[f'gains_{label}_noise_free_from_{st}'] = table_d1_order(r.gains)
            ours[f'cost_{label}_noise_free_from_{st}'] = r.cost
    thesis = {'gains_position': table_d1_order(TABLE_D1[dm.POSITION]),
              'gains_force': table_d1_order(TABLE_D1[dm.FORCE])}
    notes = ('Least squares (scipy trf, FD Jacobian, variables gains/start) of (D.15)/(D.16) '
             'on closed-loop runs of run_loop + HybridController (compensator, 100 Hz LPF, '
             "saturation, no FF) around the PWA plant (HydraulicPlant model='pwa', params "
             'paper_d): position 2 s of the 0.05 m/s ramp in free motion, force 1.5 s at '
             '3500 N in contact; gains in Table D.1 order (Ki, K1, K2, K3, K4). Budget '
             f'{nfev} simulations per run. Primary keys: noise-free from the D.3.5 start '
             '(noise puts a floor under the (D.16) cost)'
             + (' (quick run: few iterations, not converged).' if quick else
                f'; *_{tag}: with the rig force noise ({FORCE_NOISE_STD:g} N std, the value '
                'every scenario uses, seed 0, the same in every run); '
                '*_noise_free_from_*: start points x0.5, x2, Table D.1.'))
    for label, r in (('position', pos), ('force', force)):
        notes += (f' {label}: S {r.cost_start:.4g} -> {r.cost:.4g} '
                  f'({100 * (1 - r.cost / r.cost_start):.3g} % lower) in {r.iterations} '
                  f'iterations; Table D.1 gains give {r.cost_table_d1:.4g}')
        if r.cost_table_d1 > r.cost_start:
            notes += (f', {r.cost_table_d1 / r.cost_start:.3g} times the D.3.5 start point\'s '
                      'cost: in our model the printed optimum is worse than where the thesis '
                      'started (the thesis\' cost on its rig model is not printed).')
        else:
            notes += '.'
    return StudyResult(ours=ours, thesis=thesis, notes=notes, plots=plots)


def _named_start(mode: int, name: str) -> np.ndarray:
    base = np.asarray(PAPER_D_START[mode], float)
    if name == 'paper':
        return base
    if name == 'x0.5':
        return 0.5 * base
    if name == 'x2':
        return 2.0 * base
    if name == 'table':
        k = np.asarray(TABLE_D1[mode], float).copy()
        # the fixed gain (K4 / K1) is 0 in Table D.1; the free ones are all positive
        return np.where(k > 0, k, base)
    raise ValueError(f'unknown start {name!r}')
