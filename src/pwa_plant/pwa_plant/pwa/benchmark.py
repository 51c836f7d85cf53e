"""Is a PWA model cheaper to simulate than the nonlinear one, at equal error? (thesis (5.2))

Two honest comparisons, both against a tight-tolerance simulation of the nonlinear model:

- :func:`compare_at_equal_error` — **sampled stepping** (how the project uses a plant model:
  the plant node advances one sample period ``dt`` at a time under the controller's held
  command). The PWA model steps exactly per cell (:func:`~pwa_plant.pwa.simulate.simulate_pwa`);
  the nonlinear model is integrated sample by sample with ``solve_ivp`` (restarted at every
  sample, as a held input demands), its tolerance loosened from tight towards loose as long
  as its error stays within the PWA model's error, and, for reference, by a fixed-step
  classical RK4 with one step per sample. Cost = wall time per simulated second.
- :func:`compare_free_run` — **free run** with a smooth input known in advance: each method
  picks its own steps (the PWA model a coarser ZOH sampling of the input, the nonlinear model
  one ``solve_ivp`` call with loosened tolerance). This is the fair question when nothing
  forces a sample period.

Both take any :class:`~pwa_plant.pwa.system.PWASystem` and right-hand side; the thesis'
mass-spring-damper run is :func:`pwa_plant.thesis.benchmark.msd_benchmark`. Timings are wall
clock, best of ``repeats``; on a loaded machine they scatter, the ratios less so.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from .simulate import simulate_pwa
from .system import PWASystem

__all__ = ['compare_at_equal_error', 'compare_free_run', 'nonlinear_zoh', 'rk4_zoh',
           'trajectory_error']


def trajectory_error(x: np.ndarray, ref: np.ndarray, components=None) -> float:
    """Largest error over the samples, per state normalised by the reference's peak, max over
    states: ``max_i max_k |x_ki - ref_ki| / max_k |ref_ki|`` (``i`` over ``components``, or
    all states)."""
    x = np.asarray(x, float)
    ref = np.asarray(ref, float)
    if components is not None:
        x, ref = x[:, list(components)], ref[:, list(components)]
    n = min(len(x), len(ref))
    scale = np.max(np.abs(ref), axis=0)
    scale[scale == 0] = 1.0
    return float(np.max(np.abs(x[:n] - ref[:n]) / scale))


def nonlinear_zoh(rhs: Callable, x0, u: np.ndarray, dt: float, rtol: float = 1e-11,
                  atol: float | np.ndarray = 1e-13, method: str = 'RK45') -> np.ndarray:
    """Integrate ``x_dot = rhs(t, x, u_k)`` over each sample ``[k dt, (k+1) dt)`` with
    ``solve_ivp`` (restarted per sample); returns the states at the samples (N+1, n_x)."""
    x = np.array(x0, dtype=float)
    out = np.empty((len(u) + 1, x.size))
    out[0] = x
    for k, uk in enumerate(u):
        sol = solve_ivp(rhs, (k * dt, (k + 1) * dt), x, method=method, args=(uk,),
                        rtol=rtol, atol=atol)
        x = sol.y[:, -1]
        out[k + 1] = x
    return out


def rk4_zoh(rhs: Callable, x0, u: np.ndarray, dt: float, substeps: int = 1) -> np.ndarray:
    """Classical fixed-step RK4, ``substeps`` steps per sample, input held per sample."""
    x = np.array(x0, dtype=float)
    out = np.empty((len(u) + 1, x.size))
    out[0] = x
    h = dt / substeps
    for k, uk in enumerate(u):
        t = k * dt
        for _ in range(substeps):
            k1 = rhs(t, x, uk)
            k2 = rhs(t + h / 2, x + h / 2 * k1, uk)
            k3 = rhs(t + h / 2, x + h / 2 * k2, uk)
            k4 = rhs(t + h, x + h * k3, uk)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += h
        out[k + 1] = x
    return out


def _timed(fn: Callable, repeats: int):
    best, out = np.inf, None
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def compare_at_equal_error(system: PWASystem, rhs: Callable, x0, u, dt: float, *,
                           reference: np.ndarray | None = None, reference_rtol: float = 1e-11,
                           atol_scale=None, rtols=None, method: str = 'RK45',
                           repeats: int = 3, progress: Callable[[str], None] | None = None,
                           components=None) -> dict:
    """Sampled stepping: PWA exact steps against the nonlinear model at the same error.

    Parameters
    ----------
    system : PWASystem
        The PWA model of the nonlinear ``rhs``.
    rhs : callable ``rhs(t, x, u) -> x_dot``
        The nonlinear model; ``u`` is the held input vector (n_u,).
    x0 : array (n_x,)
    u : array (N, n_u)
        The held inputs, one per sample.
    dt : float
        Sample period (s).
    reference : array (N+1, n_x), optional
        The nonlinear model's tight solution, if already computed (else ``solve_ivp`` at
        ``reference_rtol``).
    atol_scale : array (n_x,), optional
        Typical magnitude of each state; ``atol = rtol * atol_scale`` (default: the
        reference's peak per state).
    rtols : sequence of float, optional
        Tolerance ladder, loose to tight (default ``1e-1 ... 1e-11``).
    repeats : int
        Timings are the best of this many runs.
    components : sequence of int, optional
        The states the error is measured on (default all), e.g. only the output.

    Returns
    -------
    dict with ``pwa_cost`` and ``nl_cost`` (wall seconds per simulated second; the PWA
    run uses the bulk in-cell path, as for any input known in advance), ``pwa_step_cost``
    (the same one sample at a time, as under feedback), the ``*_per_step`` costs,
    ``pwa_error``, ``nl_error``, ``nl_rtol``, ``speedup`` (``nl_cost / pwa_cost``),
    ``speedup_stepwise`` (``nl_cost / pwa_step_cost``), ``rk4_cost``, ``rk4_error``,
    ``speedup_vs_rk4``, ``speedup_stepwise_vs_rk4``, ``ladder`` (``[rtol, error(, cost)]``
    rows), ``n_steps``, ``t_sim``, ``pwa_switches``.
    """
    u = np.asarray(u, dtype=float)
    if u.ndim == 1:
        u = u[:, None]
    n = len(u)
    t_sim = n * dt
    say = progress or (lambda msg: None)
    if reference is None:
        say(f'  reference: solve_ivp rtol {reference_rtol:g}, {n} samples')
        reference = nonlinear_zoh(rhs, x0, u, dt, rtol=reference_rtol,
                                  atol=reference_rtol * 1e-2, method=method)
    scale = np.max(np.abs(reference), axis=0) if atol_scale is None else \
        np.asarray(atol_scale, float)
    scale = np.where(scale > 0, scale, 1.0)
    pwa = simulate_pwa(system, x0, u, dt=dt, n_steps=n)
    if pwa.outcome != 'ok':
        raise RuntimeError(f'compare_at_equal_error: PWA run ended early: {pwa.message}')
    e_pwa = trajectory_error(pwa.x, reference, components)
    pwa_s = simulate_pwa(system, x0, u, dt=dt, n_steps=n, bulk=False)
    say(f'  PWA: error {e_pwa:.4g}; bulk and one-step-at-a-time runs differ by '
        f'{np.max(np.abs(pwa_s.x - pwa.x)):.2g}')
    rtols = list(rtols) if rtols is not None else [10.0**-k for k in range(1, 12)]
    ladder = []
    chosen = None
    for rt in rtols:
        x = nonlinear_zoh(rhs, x0, u, dt, rtol=rt, atol=rt * scale, method=method)
        e = trajectory_error(x, reference, components)
        ladder.append([rt, e])
        say(f'  solve_ivp rtol {rt:g}: error {e:.4g}')
        if e <= e_pwa:
            chosen = rt
            break
    if chosen is None:
        raise RuntimeError('compare_at_equal_error: no tolerance on the ladder reached the '
                           f'PWA error {e_pwa:.3g}')
    runs = {
        'pwa': lambda: simulate_pwa(system, x0, u, dt=dt, n_steps=n),
        'step': lambda: simulate_pwa(system, x0, u, dt=dt, n_steps=n, bulk=False),
        'nl': lambda: nonlinear_zoh(rhs, x0, u, dt, rtol=chosen, atol=chosen * scale,
                                    method=method),
        'rk4': lambda: rk4_zoh(rhs, x0, u, dt),
    }
    # timings interleaved (every method once per round, best round each), so a change of
    # machine load between the methods does not bias the ratios
    best = {k: np.inf for k in runs}
    results = {}
    for _ in range(max(1, repeats)):
        for k, fn in runs.items():
            t0 = time.perf_counter()
            results[k] = fn()
            best[k] = min(best[k], time.perf_counter() - t0)
    pwa_t, step_t, nl_t, rk_t = best['pwa'], best['step'], best['nl'], best['rk4']
    x_nl, x_rk = results['nl'], results['rk4']
    ladder[-1].append(nl_t / t_sim)
    out = {
        'n_steps': n, 't_sim': t_sim, 'dt': dt,
        'pwa_cost': pwa_t / t_sim, 'pwa_cost_per_step': pwa_t / n,
        'pwa_error': e_pwa, 'pwa_switches': len(pwa.switches),
        'pwa_step_cost': step_t / t_sim, 'pwa_step_cost_per_step': step_t / n,
        'nl_cost': nl_t / t_sim, 'nl_cost_per_step': nl_t / n,
        'nl_error': trajectory_error(x_nl, reference, components), 'nl_rtol': chosen,
        'speedup': nl_t / pwa_t,
        'rk4_cost': rk_t / t_sim, 'rk4_cost_per_step': rk_t / n,
        'rk4_error': trajectory_error(x_rk, reference, components),
        'speedup_vs_rk4': rk_t / pwa_t,
        'speedup_stepwise': nl_t / step_t, 'speedup_stepwise_vs_rk4': rk_t / step_t,
        'ladder': ladder,
    }
    say(f'  ms per simulated s: PWA bulk {out["pwa_cost"] * 1e3:.3g}, PWA stepwise '
        f'{out["pwa_step_cost"] * 1e3:.3g}, solve_ivp (rtol {chosen:g}) '
        f'{out["nl_cost"] * 1e3:.3g}, RK4 {out["rk4_cost"] * 1e3:.3g} (error '
        f'{out["rk4_error"]:.3g}); speedup {out["speedup"]:.3g}')
    return out


def compare_free_run(system: PWASystem, rhs: Callable, x0, u_of_t: Callable, t_end: float, *,
                     pwa_dts=None, rtols=None, reference_rtol: float = 1e-11,
                     method: str = 'RK45', repeats: int = 3,
                     progress: Callable[[str], None] | None = None, components=None) -> dict:
    """Free run under a smooth input ``u_of_t(t) -> (n_u,)``: each method picks its steps.

    The error of both is measured on a common grid of 1000 points against a tight
    ``solve_ivp`` of the nonlinear model. The PWA model samples the input at its own step
    (ZOH); its error floors at the model error. The nonlinear model gets the loosest
    tolerance on ``rtols`` whose error is no larger. (The PWA step is the cheapest on
    ``pwa_dts`` whose error is within 10 % of the best; the input is sampled in advance, so
    the bulk in-cell path is used.)

    Returns
    -------
    dict with ``pwa_dt``, ``pwa_cost``, ``pwa_error``, ``nl_rtol``, ``nl_cost``,
    ``nl_error``, ``speedup`` (``nl_cost / pwa_cost``; costs in seconds per simulated second).
    """
    say = progress or (lambda msg: None)
    grid = np.linspace(0.0, t_end, 1001)

    def nl(rt, atol):
        sol = solve_ivp(lambda t, x: rhs(t, x, u_of_t(t)), (0.0, t_end), np.asarray(x0, float),
                        method=method, rtol=rt, atol=atol, dense_output=True)
        return sol.sol(grid).T

    ref = nl(reference_rtol, reference_rtol * 1e-2)
    scale = np.max(np.abs(ref), axis=0)
    scale = np.where(scale > 0, scale, 1.0)

    def pwa_run(h):
        n = int(round(t_end / h))
        uu = np.array([u_of_t(k * h) for k in range(n)], dtype=float).reshape(n, -1)
        r = simulate_pwa(system, x0, uu, dt=h, n_steps=n)
        if r.outcome != 'ok':
            raise RuntimeError(f'compare_free_run: PWA run ended early: {r.message}')
        return np.array([np.interp(grid, r.t, r.x[:, i]) for i in range(system.n_x)]).T

    pwa_dts = sorted(pwa_dts or [t_end / m for m in (20000, 5000, 2000, 1000, 500, 200, 100)])
    errs = {h: trajectory_error(pwa_run(h), ref, components) for h in pwa_dts}
    floor = min(errs.values())
    costs = {h: _timed(lambda h=h: pwa_run(h), repeats)[0] for h in pwa_dts
             if errs[h] <= 1.1 * floor}
    h_best = min(costs, key=costs.get)
    xp = pwa_run(h_best)
    e_pwa = trajectory_error(xp, ref, components)
    say(f'  free run PWA: dt {h_best:g} s, error {e_pwa:.4g}')
    chosen = None
    for rt in (rtols or [10.0**-k for k in range(1, 12)]):
        if trajectory_error(nl(rt, rt * scale), ref, components) <= e_pwa:
            chosen = rt
            break
    if chosen is None:
        raise RuntimeError('compare_free_run: no tolerance reached the PWA error')
    pwa_t = nl_t = np.inf
    for _ in range(max(1, repeats)):      # interleaved, as in compare_at_equal_error
        pwa_t = min(pwa_t, _timed(lambda: pwa_run(h_best), 1)[0])
        t_nl, xn = _timed(lambda: nl(chosen, chosen * scale), 1)
        nl_t = min(nl_t, t_nl)
    out = {'pwa_dt': h_best, 'pwa_cost': pwa_t / t_end, 'pwa_error': e_pwa,
           'nl_rtol': chosen, 'nl_cost': nl_t / t_end,
           'nl_error': trajectory_error(xn, ref, components),
           'speedup': nl_t / pwa_t}
    say(f'  free run solve_ivp: rtol {chosen:g}, error {out["nl_error"]:.4g}; ms per '
        f'simulated s: PWA {out["pwa_cost"] * 1e3:.3g}, solve_ivp {out["nl_cost"] * 1e3:.3g}; '
        f'speedup {out["speedup"]:.3g}')
    return out
