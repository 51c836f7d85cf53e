"""Reproduce entries of the PWA core (issue 3): Figs. 1.5, 1.6, 2.9.

``fig-1.5``
    The switched system (1.14)-(1.15): eigenvalues of both subsystems, and the growth
    ``|x(T)| / |x(0)|`` over ``T = 0.5 s`` from ``x0 = (1, 0)`` of subsystem 1, subsystem 2,
    the switched system and the time-reversed switched system.
``fig-2.9``
    The cubic damper (2.4) cut into three tangent cells (Fig. 2.9): cell count, worst error
    over ``|v| <= 1.5 m/s``, per-cell errors, the 3-cell PWA model (2.25) against the
    nonlinear model (2.5), and what automatic breakpoints (secant) give.
``fig-1.6``
    The bouncing ball (Fig. 1.6) from 1 m with restitution 0.8: detected as Zeno, number of
    jumps, the time the run stops, against the analytic Zeno time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pwa_plant.pwa.benchmark import nonlinear_zoh, trajectory_error
from pwa_plant.pwa.linearise import error_report, secant_breakpoints
from pwa_plant.pwa.simulate import PWAStepper, simulate_pwa
from pwa_plant.reproduce_api import Entry, StudyResult

from .examples import (
    A1_SWITCHED,
    A2_SWITCHED,
    MSDParams,
    bouncing_ball,
    bouncing_ball_zeno_time,
    msd_damper,
    msd_damper_pwa,
    msd_pwa,
    msd_rhs,
    switched_system,
)

__all__ = ['ENTRIES', 'run_fig_1_5', 'run_fig_2_9', 'run_fig_1_6']


def _save(fig, out_dir, name: str) -> str:
    """Lay out ``fig``, write it as ``out_dir/name`` (PNG, 120 dpi), close it; ``name``."""
    fig.tight_layout()
    fig.savefig(Path(out_dir) / name, dpi=120)
    _plt().close(fig)
    return name

def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def run_fig_1_5(out_dir: Path, quick: bool = False) -> StudyResult:
    """Fig. 1.5: stable subsystems, unstable switched system, converging reversed system."""
    T, x0 = 0.5, np.array([1.0, 0.0])
    dt = 5e-4 if quick else 1e-4     # the steps are exact: dt only sets the plot resolution
    ev = np.linalg.eigvals(A1_SWITCHED)
    ev2 = np.linalg.eigvals(A2_SWITCHED)
    i = int(np.argmax(ev.imag))
    runs = {
        'mode1': simulate_pwa(switched_system(mode=1), x0, dt=dt, t_end=T),
        'mode2': simulate_pwa(switched_system(mode=2), x0, dt=dt, t_end=T),
        'switched': simulate_pwa(switched_system(), x0, dt=dt, t_end=T),
        'reversed': simulate_pwa(switched_system(reverse=True), x0, dt=dt, t_end=T),
    }
    growth = {k: float(np.linalg.norm(r.x[-1]) / np.linalg.norm(x0)) for k, r in runs.items()}
    # a quarter turn is exact: sqrt(10) e^{-t_q}, t_q = pi / (2 sqrt(1000))
    sw = runs['switched']
    times = np.array([t for t, *_ in sw.switches])
    tq = np.pi / (2 * np.sqrt(1000.0))
    st = PWAStepper(switched_system(), x0)
    for _ in range(10):
        st.step(None, tq)
    per_quarter = float(np.linalg.norm(st.x) ** (1 / 10))
    ours = {
        'eig_real': float(ev[i].real), 'eig_imag': float(ev[i].imag),
        'eig_mode2': [float(ev2[0].real), float(abs(ev2[0].imag))],
        'growth_mode1': growth['mode1'], 'growth_mode2': growth['mode2'],
        'growth_switched': growth['switched'], 'growth_reversed': growth['reversed'],
        'horizon_s': T, 'switches_switched': len(sw.switches),
        'quarter_turn_s': float(np.mean(np.diff(times))), 'quarter_turn_exact_s': float(tq),
        'growth_per_quarter': per_quarter,
        'growth_per_quarter_exact': float(np.sqrt(10) * np.exp(-tq)),
    }
    plt = _plt()
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.6))
    titles = {'mode1': '(a) A1', 'mode2': '(b) A2', 'switched': '(c) switched (1.14)',
              'reversed': 'time-reversed'}
    for ax, (k, r) in zip(axes, runs.items()):
        scale = np.abs(r.x).max()
        ax.plot(r.x[:, 0] / scale, r.x[:, 1] / scale, lw=0.8)
        ax.plot(x0[0] / scale, x0[1] / scale, 'ko', ms=4)
        ax.set_title(f'{titles[k]}: growth {growth[k]:.3g}', fontsize=9)
        ax.set_xlabel('x1 / max|x|')
        ax.axhline(0, color='0.7', lw=0.5)
        ax.axvline(0, color='0.7', lw=0.5)
    axes[0].set_ylabel('x2 / max|x|')
    name = _save(fig, out_dir, 'fig-1.5_trajectories.png')
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for k, r in runs.items():
        ax.semilogy(r.t, np.linalg.norm(r.x, axis=1), label=titles[k])
    ax.set_xlabel('t [s]')
    ax.set_ylabel('|x|')
    ax.legend(fontsize=8)
    name2 = _save(fig, out_dir, 'fig-1.5_norms.png')
    return StudyResult(
        ours=ours, thesis={'eig_real': -1.0, 'eig_imag': 31.62},
        notes=('Exact per-cell simulation (four quadrant cells, dt 1e-4 s; 5e-4 quick) '
               'from x0 = (1, 0) over 0.5 s. The thesis prints only the eigenvalues '
               '(-1 +- 31.62j) and the finding: both subsystems decay, the switched system '
               'diverges, the time-reversed one converges. Growths are |x(T)|/|x(0)|; a quarter '
               'turn multiplies |x| by exactly sqrt(10) e^{-t_q}, which the simulation '
               'reproduces (growth_per_quarter).'),
        plots=[name, name2])


def run_fig_2_9(out_dir: Path, quick: bool = False) -> StudyResult:
    """Fig. 2.9: cubic damper, three tangent cells, the PWA model against the nonlinear."""
    p = MSDParams()
    damper = msd_damper_pwa(p)
    lo, hi = -1.5 * p.v_lin, 1.5 * p.v_lin
    rep = error_report(lambda v: msd_damper(v, p), damper, lo, hi)
    max_err = max(r.max_error for r in rep)
    auto3 = secant_breakpoints(lambda v: msd_damper(v, p), lo, hi, n_cells=3)
    auto3_err = max(r.max_error for r in error_report(lambda v: msd_damper(v, p), auto3, lo, hi))
    auto_tenth = secant_breakpoints(lambda v: msd_damper(v, p), lo, hi, max_error=max_err / 10)
    # trajectories under F = 10 sin(pi t) N, held at 5 ms
    dt = 5e-3
    t_end = 2.0 if quick else 10.0
    t = dt * np.arange(int(round(t_end / dt)))
    u = 10.0 * np.sin(np.pi * t)[:, None]
    ref = nonlinear_zoh(lambda tt, x, uk: msd_rhs(tt, x, uk[0], p), [0.0, 0.0], u, dt,
                        rtol=1e-10, atol=1e-12)
    pwa = simulate_pwa(msd_pwa(p, damper), [0.0, 0.0], u, dt=dt, n_steps=len(u))
    pwa_auto = simulate_pwa(msd_pwa(p, auto_tenth), [0.0, 0.0], u, dt=dt, n_steps=len(u))
    ours = {
        'n_cells': damper.n_cells, 'max_error': float(max_err),
        'cell_errors': [float(r.max_error) for r in rep],
        'breaks': [float(b) for b in damper.breaks],
        'slopes': [float(k) for k in damper.slopes],
        'offsets': [float(d) for d in damper.offsets],
        'trajectory_error': trajectory_error(pwa.x, ref),
        'switches': len(pwa.switches),
        'auto_secant_3_max_error': float(auto3_err),
        'auto_cells_for_tenth_error': auto_tenth.n_cells,
        'auto_trajectory_error': trajectory_error(pwa_auto.x, ref),
    }
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    v = np.linspace(lo, hi, 601)
    a1.plot(v, msd_damper(v, p), 'k', label='b(v) = a1 v^3 + a2 v (2.4)')
    a1.plot(v, damper(v), 'C1--', label='3 tangent cells (2.24)')
    pts = np.array([-p.v_lin, 0.0, p.v_lin])
    a1.plot(pts, msd_damper(pts, p), 'o', mfc='none', color='C1')
    for b in damper.breaks:
        a1.axvline(b, color='0.5', ls='-.', lw=0.8)
    a1.set_xlabel('velocity [m/s]')
    a1.set_ylabel('damping force [N]')
    a1.set_title(f'worst error {max_err:.3g} N on |v| <= {hi:g} m/s', fontsize=9)
    a1.legend(fontsize=8)
    a2.plot(dt * np.arange(len(ref)), ref[:, 0], 'k', label='nonlinear (2.5)')
    a2.plot(pwa.t, pwa.x[:, 0], 'C1--', label='3-cell PWA (2.25)')
    a2.plot(pwa_auto.t, pwa_auto.x[:, 0], 'C2:', label=f'{auto_tenth.n_cells} auto secant cells')
    a2.set_xlabel('t [s]')
    a2.set_ylabel('position [m]')
    a2.legend(fontsize=8)
    name = _save(fig, out_dir, 'fig-2.9_damper.png')
    return StudyResult(
        ours=ours, thesis={'n_cells': 3},
        notes=('The thesis prints no parameters for the mass-spring-damper: ours are m = 1 kg, '
               's = 25 N/m, a1 = 2 N s^3/m^3, a2 = 0.5 N s/m, tangents at 0 and +-1 m/s (as '
               'Fig. 2.9: one point at zero, two equidistant), breaks where neighbouring '
               'tangents cross (+-2/3 m/s). max_error is over |v| <= 1.5 m/s; '
               'trajectory_error is the max error over states normalised by the nonlinear '
               'peak, F = 10 sin(pi t) N held at 5 ms. auto_* use secant_breakpoints.'),
        plots=[name])


def run_fig_1_6(out_dir: Path, quick: bool = False) -> StudyResult:
    """Fig. 1.6: the bouncing ball is Zeno; the run ends with that outcome, no hang."""
    e, h0 = 0.8, 1.0
    g = 9.81
    r = bouncing_ball(e=e, g=g).simulate('fly', [h0, 0.0], 10.0, max_step=1e-3)
    t_z = bouncing_ball_zeno_time(h0, e)
    # apex of each flight, exact: the post-impact velocity v+ (the sample after each jump)
    # rises to v+^2 / (2 g); the solver steps (<= 1 ms) only plot it
    t_jump = np.array([j[0] for j in r.jumps])
    v_up = [float(r.x[np.flatnonzero(r.t == tj)[-1], 1]) for tj in t_jump[:2]]
    seg = (r.t > t_jump[1]) & (r.t < t_jump[2])
    ours = {'zeno': int(r.outcome == 'zeno'), 'jumps': r.n_jumps, 't_end': r.t_end,
            't_zeno_analytic': t_z, 'outcome': r.outcome,
            'peak_1_m': v_up[0] ** 2 / (2 * g), 'peak_2_m': v_up[1] ** 2 / (2 * g),
            'peak_2_sampled_m': float(np.max(r.x[seg, 0]))}
    plt = _plt()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    a1.plot(r.t, r.x[:, 0])
    a1.axvline(t_z, color='C3', ls='--', lw=0.8, label=f'Zeno time {t_z:.4f} s')
    a1.set_ylabel('height x1 [m]')
    a1.legend(fontsize=8)
    a2.plot(r.t, r.x[:, 1])
    a2.set_ylabel('velocity x2 [m/s]')
    a2.set_xlabel('t [s]')
    a1.set_title(f'{r.n_jumps} jumps, stopped at {r.t_end:.6f} s: {r.outcome}', fontsize=9)
    name = _save(fig, out_dir, 'fig-1.6_ball.png')
    return StudyResult(
        ours=ours, thesis={'zeno': 1},
        notes=(f'Restitution a = {e} (the thesis: 0 < a < 1, no value), h0 = {h0} m, g = 9.81. '
               'The run ends as zeno when two impacts come closer than 1 us; the analytic Zeno '
               'time is sqrt(2 h0/g) (1 + 2a/(1-a)). peak_k: apex after the k-th impact, '
               'v+^2 / (2 g) from the post-jump velocity; plotted: solver steps <= 1 ms.'),
        plots=[name], expected={'peak_1_m': e ** 2 * h0, 'peak_2_m': e ** 4 * h0},
        expected_derivation={'peak_1_m': 'a^2 h0: each impact keeps a of the speed, a^2 of '
                                         'the height', 'peak_2_m': 'a^4 h0'})


ENTRIES: list[Entry] = [
    Entry('fig-1.5', 'Fig. 1.5, (1.14)-(1.15)', run_fig_1_5,
          'switched system of two stable foci: unstable under switching'),
    Entry('fig-2.9', 'Fig. 2.9, (2.4), (2.24)-(2.26)', run_fig_2_9,
          'cubic damper in three tangent cells; PWA vs nonlinear mass-spring-damper'),
    Entry('fig-1.6', 'Fig. 1.6', run_fig_1_6, 'bouncing ball detected as Zeno'),
]
