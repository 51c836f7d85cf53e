"""Reproduce entries of the hydraulic models (issue 4): Paper C figures and tables.

Thin wrappers: the studies live in :mod:`validation`, :mod:`identification`,
:mod:`pwa_model` and :mod:`bench`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pwa_plant.reproduce_api import Entry, StudyResult

from .params import load_params

__all__ = ['ENTRIES']

ENTRIES: list[Entry] = []

# Tables C.6-C.9 as printed: cells I-V (rows) x the four runs (columns)
THESIS_K_O = [[-0.034e-9, -0.038e-9, -0.035e-9, -0.037e-9],
              [-0.053e-9, -0.058e-9, -0.053e-9, -0.056e-9],
              [-0.092e-9, -0.100e-9, -0.092e-9, -0.097e-9],
              [-0.412e-9, -0.447e-9, -0.411e-9, -0.435e-9],
              [-0.920e-9, -0.998e-9, -0.919e-9, -0.972e-9]]
THESIS_D_O = [[0.554e-3, 0.510e-3, 0.554e-3, 0.525e-3],
              [0.647e-3, 0.597e-3, 0.648e-3, 0.613e-3],
              [0.949e-3, 0.874e-3, 0.950e-3, 0.899e-3],
              [0.388e-3, 3.573e-3, 3.882e-3, 3.671e-3],
              [8.632e-3, 7.957e-3, 8.646e-3, 8.177e-3]]
THESIS_K_N = [[0.027e-15, 0.034e-15, 0.026e-15, 0.031e-15],
              [0.095e-15, 0.121e-15, 0.094e-15, 0.111e-15],
              [0.491e-15, 0.627e-15, 0.489e-15, 0.578e-15],
              [43.93e-15, 56.09e-15, 43.71e-15, 51.68e-15],
              [491.1e-15, 627.1e-15, 488.8e-15, 577.8e-15]]
THESIS_D_N = [[0.027e-9, 0.030e-9, 0.027e-9, 0.029e-9],
              [-0.009e-9, -0.009e-9, -0.009e-9, -0.009e-9],
              [-0.322e-9, -0.349e-9, -0.321e-9, -0.340e-9],
              [-40.54e-9, -43.98e-9, -40.48e-9, -42.80e-9],
              [-458.8e-9, -497.7e-9, -458.1e-9, -484.3e-9]]


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _fig_c10(out_dir: Path, quick: bool) -> StudyResult:
    from .validation import AMPLITUDES, FREQUENCIES, drift_table
    plt = _plt()
    p = load_params('paper_c')
    amps = (0.2, 0.6) if quick else AMPLITUDES
    freqs = (3.0,) if quick else FREQUENCIES
    runs = drift_table(p, amps, freqs, progress=not quick)
    ours: dict = {}
    plots = []
    for a in amps:
        for f in freqs:
            tag = f'{round(a * 100)}_{round(f)}'
            for model in ('full_order', 'reduced', 'pwa', 'pwa_literal'):
                ours[f'drift_{model}_{tag}'] = runs[model, a, f].drift * 1e3
            fo, rd, pw, pl = (runs[m, a, f] for m in ('full_order', 'reduced', 'pwa',
                                                      'pwa_literal'))
            ours[f'rms_full_order_vs_reduced_mm_{tag}'] = float(
                np.sqrt(np.mean((fo.x - rd.x) ** 2)) * 1e3)
            ours[f'rms_pwa_vs_reduced_mm_{tag}'] = float(
                np.sqrt(np.mean((pw.x - rd.x) ** 2)) * 1e3)
            fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
            for run, style in ((fo, '-'), (rd, '--'), (pw, ':'), (pl, '-.')):
                ax1.plot(run.t, run.x * 1e3, style, label=run.model)
            ax1.set_ylabel('x [mm]')
            ax1.legend()
            ax1.set_title(f'C.7 open loop: {a:.0%} at {f:g} Hz (cf. Figs. C.10-C.13)')
            ax2.plot(fo.t, (fo.x - rd.x) * 1e3, label='full order - reduced')
            ax2.plot(pw.t, (pw.x - rd.x) * 1e3, label='PWA - reduced')
            ax2.plot(pl.t, (pl.x - rd.x) * 1e3, label='PWA literal - reduced')
            ax2.set_ylabel('error [mm]')
            ax2.set_xlabel('t [s]')
            ax2.legend()
            name = f'fig-c10_{tag}.png'
            fig.tight_layout()
            fig.savefig(out_dir / name, dpi=90)
            plt.close(fig)
            plots.append(name)
    full = [v for k, v in ours.items() if k.startswith('drift_full_order')]
    red = [v for k, v in ours.items() if k.startswith('drift_reduced')]
    pwa = [v for k, v in ours.items() if k.startswith('drift_pwa_') and 'literal' not in k]
    ours['full_order_drifts_positive'] = 'yes' if min(full) > 0 else 'no'
    ours['max_abs_drift_reduced'] = float(max(abs(v) for v in red))
    ours['max_abs_drift_pwa_minus_reduced'] = float(
        max(abs(a - b) for a, b in zip(pwa, red)))
    return StudyResult(
        ours=ours,
        thesis={'full_order_drifts_positive': 'yes'},
        notes=(('Quick mode: 20 % and 60 % at 3 Hz only. ' if quick else '')
               + 'Drifts in mm/s: mean rod velocity over the last five of six periods, free '
               'motion from x0 = 5 mm, paper_c parameters at P_S = 100 bar (the thesis fed '
               'the measured, sagging supply; it prints no drift numbers, only Figs. '
               'C.10-C.13). Finding reproduced: the full-order model drifts positive '
               '(extension faster than retraction by ~r^(-1/2) = 1.31 for the area ratio r '
               '= A_B/A_A), the reduced model does not; the PWA model follows the reduced '
               'one closely; with C_q evaluated at sign(z) P_L as (C.18) implies its drift is '
               '~0. drift_pwa_literal_*: the PWA model with (C.17), (C.20), (C.21) read '
               'literally (C_q(P_L) for either sign of z, plus C_qp P_L): it drifts slightly '
               '(negative, a few percent of the full-order drift), which matches the thesis\' '
               '"slight drifting motion of the linearized model due to the cell '
               'segmentation".'),
        plots=plots)


def _table_c2(out_dir: Path, quick: bool) -> StudyResult:
    from .identification import identify_valve
    plt = _plt()
    p = load_params('paper_c')
    res = identify_valve(p, step=10.0 if quick else 2.0, progress=not quick)
    ours, thesis = {}, {}
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for a, (w0, zeta, freqs, frf) in res.items():
        key = f'{round(a * 100)}'
        ours[f'omega0_{key}'] = w0
        ours[f'zeta_{key}'] = zeta
        thesis[f'omega0_{key}'] = p.omega0(a)
        thesis[f'zeta_{key}'] = p.valve_zeta
        w = 2 * np.pi * freqs
        g = w0 ** 2 / (w0 ** 2 - w ** 2 + 2j * zeta * w0 * w)
        line, = ax1.plot(freqs, 20 * np.log10(np.abs(frf)), 'o', ms=3, label=f'{a:.0%} sim')
        ax1.plot(freqs, 20 * np.log10(np.abs(g)), '-', color=line.get_color())
        ax2.plot(freqs, np.degrees(np.angle(frf)), 'o', ms=3, color=line.get_color())
        ax2.plot(freqs, np.degrees(np.angle(g)), '-', color=line.get_color())
    ax1.set_ylabel('|nu/u| [dB]')
    ax1.legend()
    ax1.set_title('C.6.1 valve FRF on the simulated rig and (C.1) fits (cf. Fig. C.5)')
    ax2.set_ylabel('phase [deg]')
    ax2.set_xlabel('f [Hz]')
    fig.tight_layout()
    fig.savefig(out_dir / 'table-c2_frf.png', dpi=90)
    plt.close(fig)
    return StudyResult(ours=ours, thesis=thesis, plots=['table-c2_frf.png'], notes=(
        'Sinusoids at 10/25/90 % opening, 2-100 Hz (2-50 Hz at 90 %) in 2 Hz steps (10 Hz '
        'in quick mode), spool sensor (16 bit) fitted over four periods after two, (C.1) '
        'fitted by least squares. The model puts Table C.2 in, so this checks that the '
        'identification recovers it (omega0 follows a held peak envelope of |u|).'))


def _fig_c6(out_dir: Path, quick: bool) -> StudyResult:
    from .identification import deadzone_sweep
    plt = _plt()
    p = load_params('paper_c')
    u = np.arange(0.01, 0.2001, 0.01 if quick else 0.005)
    sweep = deadzone_sweep(p, u, duration=0.3 if quick else 0.6)
    pos, neg = sweep.deadband()
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(sweep.u_pos * 100, sweep.v_pos * 1e3, 'o', ms=3, label='u > 0 (from retracted)')
    ax.plot(sweep.u_neg * 100, sweep.v_neg * 1e3, 's', ms=3, label='u < 0 (from extended)')
    ax.axvline(pos * 100, ls=':')
    ax.axvline(neg * 100, ls=':')
    ax.set_xlabel('u [%]')
    ax.set_ylabel('rod velocity [mm/s]')
    ax.set_title('C.6.2 dead-zone sweep on the simulated rig (cf. Fig. C.6)')
    ax.legend()
    fig.tight_layout()
    fig.savefig(out_dir / 'fig-c6_deadzone.png', dpi=90)
    plt.close(fig)
    creep = float(np.mean(sweep.v_pos[sweep.u_pos <= 0.09] / sweep.u_pos[sweep.u_pos <= 0.09]))
    return StudyResult(
        ours={'deadband_pos': pos, 'deadband_neg': neg, 'creep_velocity_per_opening': creep},
        thesis={'deadband_pos': 0.1, 'deadband_neg': -0.1},
        plots=['fig-c6_deadzone.png'],
        notes=('Constant commands 1-20 % in 0.5 % steps (1 % quick), velocity = slope of '
               'the position line after 0.1 s. Dead band = zero-velocity intercept of the '
               'line through the points with |u| >= 13 %, signed (negative for u < 0). The '
               'thesis reads "a dead-band of around 10 %" with creep inside (C.6.2).'))


def _fig_c8(out_dir: Path, quick: bool) -> StudyResult:
    from .friction import stribeck
    from .identification import stribeck_sweep
    plt = _plt()
    p = load_params('paper_c')
    u = np.arange(0.05, 0.5001, 0.05 if quick else 0.01)
    sweep = stribeck_sweep(p, u, max_time=1.5 if quick else 3.0)
    q = sweep.fit.params
    vv = np.linspace(-0.25, 0.25, 801)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(sweep.v, sweep.f, 'o', ms=3, label='simulated sweep')
    ax.plot(vv, stribeck(vv, q), '-', label='(C.11) fitted to the sweep')
    ax.plot(vv, p.stribeck_linearised(vv), '--', label='Table C.5 (cell IV fixed)')
    ax.set_xlabel('x_dot [m/s]')
    ax.set_ylabel('friction [N]')
    ax.set_title('C.6.3 Stribeck sweep on the simulated rig (cf. Fig. C.8)')
    ax.legend()
    fig.tight_layout()
    fig.savefig(out_dir / 'fig-c8_stribeck.png', dpi=90)
    plt.close(fig)
    inp = p.stribeck
    sel = np.abs(vv) >= 0.002
    err = float(np.max(np.abs(stribeck(vv[sel], q) - stribeck(vv[sel], inp))))
    # Fig. C.7: position over normed drive time, all runs; the deviation from a straight line
    fig, ax = plt.subplots(figsize=(7, 4))
    dev = []
    for (t, x), u_run in zip(sweep.traces, sweep.u):
        tn = t / t[-1]
        xn = (x - x[0]) / (x[-1] - x[0])
        mid = (tn >= 0.2) & (tn <= 0.8)
        dev.append(float(np.max(np.abs(xn[mid] - np.polyval(np.polyfit(tn[mid], xn[mid], 1),
                                                           tn[mid])))))
        ax.plot(tn, np.sign(u_run) * xn, lw=0.6, color='C0' if u_run > 0 else 'C1')
    ax.set(xlabel='normed drive time [1]', ylabel='normed position (signed by direction)',
           title=f'cf. Fig. C.7: {len(sweep.traces)} runs (extending blue, retracting orange)')
    fig.tight_layout()
    fig.savefig(out_dir / 'fig-c8_normed_time.png', dpi=90)
    plt.close(fig)
    return StudyResult(
        ours={'f_c': q.f_c, 'f_s': q.f_s, 'sigma': q.sigma, 'chi': q.chi, 'delta': q.delta,
              'gamma': q.gamma, 'fit_rms_N': sweep.fit.rms,
              'max_curve_error_vs_model_N': err,
              'model_f_c': inp.f_c, 'model_f_s': inp.f_s, 'model_sigma': inp.sigma,
              'model_chi': inp.chi, 'model_delta': inp.delta, 'model_gamma': inp.gamma,
              'runs': len(sweep.traces),
              'normed_nonlinearity_max': max(dev)},
        thesis={},
        plots=['fig-c8_stribeck.png', 'fig-c8_normed_time.png'],
        notes=('The thesis prints no (C.11) parameters. model_* are those in the YAML, '
               'fitted (fit_stribeck.py) to 91 points regenerated from Table C.5 with the '
               'cell IV slope read as 1.833e4; the sweep (5-50 % in 1 % steps, 5 % quick, '
               'against a 1 kN counter-force, not printed) on the simulated rig then '
               'recovers them: f_c, f_s, ... are the fit to the sweep; '
               'max_curve_error_vs_model_N compares the two curves for |v| >= 2 mm/s. '
               'Fig. C.7: the runs\' positions over normed drive time; '
               'normed_nonlinearity_max is the largest deviation from a straight line over the '
               'middle 60 % (normed units; the thesis prints none, its measurements "do not '
               'reveal an expected linear slope", the full-order model should; 46 '
               'retracting, 45 extending runs: 91, as here in the full run).'))


# Table C.1: cylinder CD25-40 25x200: bore 40 mm, rod 25 mm, stroke 200 mm (the printed
# A_A = 1.3E-3 and A_B = 0.76E-3 m^2 are these areas to two digits)
CYLINDER_BORE = 0.040    # m
CYLINDER_ROD = 0.025     # m
CYLINDER_STROKE = 0.200  # m
THESIS_C4_K = [0.0, 1.0, 0.04, 1.0, 0.0]   # Table C.4 as printed
THESIS_C4_D = [-1.0, 0.1, 0.0, -0.1, 1.0]
THESIS_C5_K = [1105.0, -0.254, -3867.0, 1.833e3, -3867.0, -0.819, 1105.0]   # Table C.5
THESIS_C5_D = [-30.7, -90.8, -147.0, 0.0, 147.0, 90.7, 30.7]
STRIBECK_V_MAX = 0.15    # m/s: outer end of cells I / VII for the re-linearisation, the
#                          fastest regenerated point (fit_stribeck.regenerate_measurements)


def relinearise(f, breaks, v_max: float = STRIBECK_V_MAX, n: int = 400):
    """Least-squares line of ``f`` on each cell ``[-v_max, b1], [b1, b2], ..., [bn, v_max]``:
    slopes and offsets (the rule C.6.3 does not print; least squares is ours)."""
    edges = [-v_max, *breaks, v_max]
    k, d = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        v = np.linspace(a, b, n)
        slope, off = np.polyfit(v, f(v), 1)
        k.append(float(slope))
        d.append(float(off))
    return k, d


def _table_c3_c5(out_dir: Path, quick: bool) -> StudyResult:
    from .friction import stribeck
    p = load_params('paper_c')
    a_a = np.pi / 4 * CYLINDER_BORE ** 2
    a_b = np.pi / 4 * (CYLINDER_BORE ** 2 - CYLINDER_ROD ** 2)
    dz = p.deadzone.linearised
    lin = p.stribeck_linearised
    k_w, d_w = relinearise(lambda v: stribeck(v, p.stribeck), lin.breaks)
    # printed Table C.5 (cell IV as printed): where consecutive cells meet
    meet = [(THESIS_C5_D[i + 1] - THESIS_C5_D[i]) / (THESIS_C5_K[i] - THESIS_C5_K[i + 1])
            for i in range(6)]
    ours = {
        'A_A': float(a_a), 'A_B': float(a_b), 'A_bar': float(0.5 * (a_a + a_b)),
        'l': CYLINDER_STROKE, 'V_t': p.V_t,
        'K_rated_flow_lpm_at_70bar': float(p.K * np.sqrt(70e5) * 6e4),
        'k_g': [float(x) for x in dz.slopes], 'd_g': [float(x) for x in dz.offsets],
        'dz_breaks': [float(x) for x in dz.breaks],
        'k_w': k_w, 'd_w': d_w,
        'c5_breaks_as_printed': [float(x) for x in meet],
        'c5_breaks_fixed': [float(x) for x in lin.breaks],
        'sigma_fit': p.stribeck.sigma, 'f_c_fit': p.stribeck.f_c,
    }
    thesis = {'A_A': 1.3e-3, 'A_B': 0.76e-3, 'l': 0.2,
              'A_bar': 0.001, 'V_t': 0.0014,        # E.3.5 (Paper E prints these two)
              'k_g': THESIS_C4_K, 'd_g': THESIS_C4_D, 'k_w': THESIS_C5_K, 'd_w': THESIS_C5_D}
    expected = {'A_bar': 0.5 * (1.3e-3 + 0.76e-3), 'dz_breaks': [-1.1, -0.1, 0.1, 1.1],
                'k_w': [1105.0, -0.254, -3867.0, 1.833e4, -3867.0, -0.819, 1105.0],
                'sigma_fit': 1015.1, 'f_c_fit': 30.755}
    derivation = {
        'A_bar': '(C.14) 0.5 (A_A + A_B) from the printed Table C.3 areas (Paper E prints 0.001)',
        'dz_breaks': '(C.2): dead band +-beta = +-0.1 (C.6.2 "around 10%"), saturation from '
                     '+-(alpha + beta) = +-1.1 with alpha = 1 (Table C.4 cells I/V)',
        'k_w': 'Table C.5 with cell IV read as 1.833E4 (docs/misprints.md)',
        'sigma_fit': 'E.3.5 position mode k_s = 1.0151E3 N s/m, read as the viscous slope of '
                     '(C.11) (the "purely viscous and Coulomb" cells of C.6.3)',
        'f_c_fit': 'E.3.5 position mode d_s = 30.755 N, read as the Coulomb level F_c'}
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4))
    u = np.linspace(-1.3, 1.3, 1001)
    a1.plot(u, [p.deadzone(x) for x in u], label='(C.2) with creep (plant)')
    for i, (k, d) in enumerate(zip(THESIS_C4_K, THESIS_C4_D)):
        seg = u[(u >= [-1.3, -1.1, -0.1, 0.1, 1.1][i]) & (u <= [-1.1, -0.1, 0.1, 1.1, 1.3][i])]
        a1.plot(seg, k * seg + d, 'k--', lw=0.8, label='Table C.4 (printed breaks)' if i == 0
                else None)
    a1.set(xlabel='u [1]', ylabel='z [1]', title='Table C.4: dead zone and saturation')
    a1.legend(fontsize=8)
    v = np.linspace(-STRIBECK_V_MAX, STRIBECK_V_MAX, 1201)
    a2.plot(v, stribeck(v, p.stribeck), label='(C.11) fitted (plant)')
    a2.plot(v, lin(v), 'k--', lw=0.8, label='Table C.5 (cell IV 1.833E4)')
    edges = [-STRIBECK_V_MAX, *lin.breaks, STRIBECK_V_MAX]
    for i in range(7):
        seg = np.linspace(edges[i], edges[i + 1], 50)
        a2.plot(seg, k_w[i] * seg + d_w[i], 'r:', lw=1.2, label='re-linearised (C.11)'
                if i == 0 else None)
    a2.set(xlabel='x_dot [m/s]', ylabel='friction [N]', title='Table C.5: Stribeck cells')
    a2.legend(fontsize=8)
    fig.tight_layout()
    name = 'table-c3-c5_cells.png'
    fig.savefig(out_dir / name, dpi=90)
    plt.close(fig)
    notes = (
        'Where each table comes from. Table C.3: A_A, A_B, l "taken from the available '
        'technical drawings" - re-derived from Table C.1\'s cylinder CD25-40 25x200 (bore '
        '40, rod 25, stroke 200 mm): the print rounds A_A = 1.2566E-3 to 1.3E-3 (+3.5 %), '
        'so its A_bar (1.03E-3) is 1.9 % above the geometric one; Paper E prints 0.001, '
        'the geometric value to 1 %. The project keeps the printed areas. K = Q_n / '
        'sqrt(p_n) (C.8) from the valve data sheet, whose Q_n, p_n are not printed: '
        'K_rated_flow_lpm_at_70bar is the rated flow the printed K implies at 70 bar. m '
        '("from the data sheets of all moving components"), E, V_A, V_B, P_T, F_L, C_L are '
        'inputs with nothing to re-derive them from. Table C.4: cells I, II, IV, V follow '
        'from (C.2) with alpha = 1, beta = 0.1 (k_g, d_g: DeadZone.linearised, exact); cell '
        'III\'s creep slope 0.04 is read off the measurement (Fig. C.6) [circular here: '
        'the plant\'s dead zone is Table C.4; fig-c6 sweeps it back]. dz_breaks: the '
        'project\'s meeting points (+-0.1042, docs/misprints.md). Table C.5: the seven '
        'cells linearise the (C.11) fit to the Fig. C.8 measurements, neither printed '
        '[circular here: our (C.11) is fitted to points read off Table C.5 '
        '(fit_stribeck); k_w, d_w re-linearise it by least squares over the fixed cells, '
        '|v| <= 0.15 m/s]. c5_breaks_as_printed: where the printed cells meet (cell IV at '
        '1.833E3 puts breaks out of order: cells III and V negative width). Result: cells '
        'I/VII (1012 against 1105 N s/m) and the plateaus II/VI (d 91 against 90.8 N) come '
        'back; the falling Stribeck cells III/V (-3867 N s/m, 147 N) do not (+76 N s/m, '
        '106 N): a smooth (C.11) cannot drop 30 N within 8 mm/s, so the fit averages them '
        'out. The one check '
        'against another print: E.3.5\'s position-mode friction line (k_s 1015.1 N s/m, '
        'd_s 30.755 N) against our fit\'s sigma and F_c.')
    return StudyResult(ours, thesis, notes, [name], expected, derivation)


def _table_c6_c9(out_dir: Path, quick: bool) -> StudyResult:
    from .pwa_model import cq_exact, cqp_exact, flow_cells
    plt = _plt()
    p = load_params('paper_c')
    cq, cqp = flow_cells(p.K, p.P_S)
    # the four runs' mean supply pressures, from d_o of cell I = K sqrt(P_S / 2)
    p_runs = [2.0 * (d / p.K) ** 2 for d in THESIS_D_O[0]]
    runs = [flow_cells(p.K, ps) for ps in p_runs]
    ours = {'k_o': list(cq.slopes), 'd_o': list(cq.offsets), 'k_n': list(cqp.slopes),
            'd_n': list(cqp.offsets), 'p_l_breaks': list(cq.breaks),
            'p_s_runs_bar': [ps / 1e5 for ps in p_runs]}
    for key, attr, which in (('k_o_runs', 'slopes', 0), ('d_o_runs', 'offsets', 0),
                             ('k_n_runs', 'slopes', 1), ('d_n_runs', 'offsets', 1)):
        ours[key] = [[getattr(r[which], attr)[i] for r in runs] for i in range(5)]
    pl = np.linspace(0, p.P_S, 2001)
    ours['cq_max_rel_error_below_95pct'] = float(np.max(np.abs(
        cq(pl[pl < 0.95 * p.P_S]) / cq_exact(pl[pl < 0.95 * p.P_S], p.K, p.P_S) - 1)))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    ax1.plot(pl / 1e5, cq_exact(pl, p.K, p.P_S) * 1e3, label='(C.18)')
    ax1.plot(pl / 1e5, cq(pl) * 1e3, '--', label='cells (C.20)')
    ax1.set_xlabel('P_L [bar]')
    ax1.set_ylabel('C_q [1e-3 m^3/s]')   # K [m^3/(s sqrt(Pa))] times sqrt(Pa)
    ax1.legend()
    ax1.set_title('cf. Fig. C.1, P_S = 100 bar')
    pn = pl[pl < 0.995 * p.P_S]
    ax2.semilogy(pn / 1e5, cqp_exact(pn, p.K, p.P_S), label='(C.19), z = 1')
    ax2.semilogy(pn / 1e5, np.maximum(cqp(pn), 1e-13), '--', label='cells (C.21)')
    ax2.set_xlabel('P_L [bar]')
    ax2.set_ylabel('C_qp [m^3/(s Pa)]')
    ax2.legend()
    ax2.set_title('cf. Fig. C.2')
    fig.tight_layout()
    fig.savefig(out_dir / 'table-c6-c9_cells.png', dpi=90)
    plt.close(fig)
    return StudyResult(
        ours=ours,
        thesis={'k_o_runs': THESIS_K_O, 'd_o_runs': THESIS_D_O, 'k_n_runs': THESIS_K_N,
                'd_n_runs': THESIS_D_N},
        plots=['table-c6-c9_cells.png'],
        notes=('Secant cells of (C.18)/(C.19) over P_L in [0, P_S], breaks at 0.5, 0.8, '
               '0.95, 0.97 P_S (the crossings of the printed C.6/C.7 lines sit at ~0.50, '
               '0.80, 0.95, 0.97 of the first run\'s supply); C_q ends at P_S, C_qp at '
               '0.995 P_S. k_o..d_n: 100 bar; *_runs: the same cells at the four runs\' '
               'mean supplies inferred from the printed d_o of cell I, beside the printed '
               'Tables (cells x runs). Cells I-III agree (k_o within ~10 %); the thesis\' '
               'cells IV-V hug P_S more tightly. Printed misprints: d_o IV of run 1 '
               '(0.388e-3, the other runs give ~3.9e-3); k_n reads E-15 where E-16 makes its '
               'crossings coincide with the C_q cells.'))


def supply_means_from_table_c6() -> list[float]:
    """The four Paper C runs' mean supply pressures [Pa] implied by the printed d_o of cell I
    (Table C.6/C.7: d_o = K sqrt(P_S / 2), so P_S = 2 (d_o / K)^2)."""
    K = load_params('paper_c').K
    return [2.0 * (d / K) ** 2 for d in THESIS_D_O[0]]


def _fig_c9(out_dir: Path, quick: bool) -> StudyResult:
    """Fig. C.9: the supply sags during the sinusoids; C.10 rerun with it (full order on the
    sagging supply, reduced and PWA at each run's average, as C.7 describes)."""
    from .pwa_model import PWAFlow
    from .supply import LPM, Supply, fit_line_conductance
    from .validation import open_loop_run
    plt = _plt()
    p = load_params('paper_c')
    corners = ((0.2, 3.0), (0.6, 3.0)) if quick else ((0.2, 1.0), (0.6, 1.0), (0.2, 3.0),
                                                       (0.6, 3.0))
    means = supply_means_from_table_c6()
    target_60 = 0.5 * (sorted(means)[0] + sorted(means)[1])   # the two larger sags
    target_20 = 0.5 * (sorted(means)[2] + sorted(means)[3])
    limit_only = Supply(p.P_S, 40.0 * LPM)
    nominal = {c: open_loop_run(p, 'full_order', *c, supply=limit_only) for c in corners}
    high = [c for c in corners if c[0] == 0.6]
    c_tr = np.concatenate([nominal[c].demand[:, 0] for c in high])
    px_tr = np.concatenate([nominal[c].demand[:, 1] for c in high])
    k_line = fit_line_conductance(p, c_tr, px_tr, target_60)
    supply = Supply(p.P_S, 40.0 * LPM, k_line)
    ours: dict = {'k_line': k_line, 'q_max_lpm': 40.0,
                  'peak_valve_flow_lpm_60pct': float(max(
                      np.max(nominal[c].demand[:, 0] * np.sqrt(np.maximum(
                          p.P_S - nominal[c].demand[:, 1], 0.0))) for c in high) / LPM)}
    fig, axes = plt.subplots(len(corners), 1, figsize=(8, 2.2 * len(corners)), sharex=False)
    groups = {0.2: [], 0.6: []}
    for ax, (a, f) in zip(np.atleast_1d(axes), corners):
        tag = f'{round(a * 100)}_{round(f)}'
        sag = open_loop_run(p, 'full_order', a, f, supply=supply)
        p_avg = float(np.mean(sag.p_s))
        groups[a].append(p_avg)
        p_mean = p.replace(P_S=p_avg)
        red = open_loop_run(p_mean, 'reduced', a, f)
        pw = open_loop_run(p_mean, 'pwa', a, f, pwa_flow=PWAFlow.for_supply(p_mean))
        ours[f'mean_p_s_bar_{tag}'] = p_avg / 1e5
        ours[f'min_p_s_bar_{tag}'] = float(np.min(sag.p_s)) / 1e5
        ours[f'drift_full_order_sag_{tag}'] = sag.drift * 1e3
        ours[f'drift_full_order_100bar_{tag}'] = nominal[a, f].drift * 1e3
        ours[f'drift_reduced_avg_{tag}'] = red.drift * 1e3
        ours[f'drift_pwa_avg_{tag}'] = pw.drift * 1e3
        ax.plot(sag.t, sag.p_s / 1e5, lw=0.8, label='P_S (sagging supply)')
        ax.axhline(p_avg / 1e5, color='k', ls='--', lw=0.8, label=f'mean {p_avg / 1e5:.1f} bar')
        ax.set(ylabel='P_S [bar]', title=f'{a:.0%} at {f:g} Hz (cf. Fig. C.9)')
        ax.title.set_fontsize(9)
        ax.legend(fontsize=7, loc='lower right')
    np.atleast_1d(axes)[-1].set_xlabel('t [s]')
    fig.tight_layout()
    name = 'fig-c9_supply.png'
    fig.savefig(out_dir / name, dpi=90)
    plt.close(fig)
    ours['mean_p_s_bar_60pct'] = float(np.mean(groups[0.6])) / 1e5
    ours['mean_p_s_bar_20pct'] = float(np.mean(groups[0.2])) / 1e5
    expected = {'mean_p_s_bar_60pct': target_60 / 1e5, 'mean_p_s_bar_20pct': target_20 / 1e5}
    how = ('Table C.6 d_o of cell I = K sqrt(P_S / 2) gives the four runs\' mean supplies '
           f'{", ".join(f"{m / 1e5:.1f}" for m in means)} bar (table-c6-c9); the table does not '
           'say which run is which: the two larger sags are taken as the 60 % runs')
    derivation = {k: how for k in expected}
    notes = ('Supply (pwa_plant.hydraulics.supply): pump at 100 bar with its flow limited to '
             '40 l/min (printed for Paper E, E.4) and a line conductance k_line (hoses, '
             'filter, compensator droop; not printed) fitted (fit_line_conductance, '
             'quasi-static, along the 60 % runs\' valve demand) so that the 60 % runs average '
             'the supply Table C.6 implies; no lag (tau = 0: Fig. C.9\'s time scale is not '
             'printed). The flow limit alone never acts: the valve draws at most '
             'peak_valve_flow_lpm_60pct at 60 %, so a 40 l/min pump holds 100 bar; the sag '
             'needs the line loss. The full-order model runs on the sagging supply, the '
             'reduced and PWA models at each run\'s average supply, as C.7 did. The static '
             'line cannot reproduce the different sags of the two 60 % runs (81.9 and 86.8 '
             'bar): its sag depends on the opening, not the frequency.'
             + (' Quick: the 3 Hz corners only.' if quick else ''))
    return StudyResult(ours, {}, notes, [name], expected, derivation)


def _bench(out_dir: Path, quick: bool) -> StudyResult:
    from .bench import benchmark
    res = benchmark(seconds=0.25 if quick else 2.0, repeats=1 if quick else 5,
                    verbose=not quick)
    return StudyResult(ours=res, thesis={}, notes=(
        'Control periods (0.5 ms) simulated per wall second x 0.5 ms, i.e. the real-time '
        'factor, best of 5 interleaved rounds of 2 s (quick: 1 round of 0.25 s), one process, '
        'step + measure_values per period under a 40 %, 2 Hz sinusoid; pwa_cheaper_* is the '
        'median over the rounds of the ratio within a round. Goals (issue 4): full order >= '
        '20, PWA >= 5x cheaper than full order. The machine is shared, so figures vary run to '
        'run.'))


ENTRIES += [
    Entry('fig-c10', 'Figs. C.10-C.13, C.7', _fig_c10,
          'Open-loop sinusoids on the full-order, reduced and PWA models: drift per run'),
    Entry('fig-c9', 'Fig. C.9, C.7 (C.10 rerun)', _fig_c9,
          'Sagging supply (40 l/min limit, line loss) and the C.10 drifts on it'),
    Entry('table-c2', 'Table C.2, C.6.1', _table_c2,
          'Valve FRFs on the simulated rig and the identified omega0, zeta',
          circular='the valve model is built from Table C.2 (omega0, zeta) and identified '
                   'back: agreement checks the identification, not the thesis'),
    Entry('fig-c6', 'Fig. C.6, C.6.2', _fig_c6, 'Dead-zone sweep and the identified dead band',
          circular='the dead zone of the plant is Table C.4 (beta = 10 %), swept back'),
    Entry('fig-c8', 'Fig. C.8, C.6.3', _fig_c8,
          'Stribeck sweep against a counter-force and the (C.11) fit',
          circular='the plant friction is (C.11) fitted to Table C.5, swept and fitted back'),
    Entry('table-c3-c5', 'Tables C.3-C.5, C.1, (C.2), (C.11), E.3.5', _table_c3_c5,
          'Table C.3 areas from the cylinder code, C.4 cells from (C.2), C.5 re-linearised',
          circular='Table C.4 cell III and Table C.5 are the plant\'s inputs (the creep slope; '
                   '(C.11) fitted to Table C.5), derived back'),
    Entry('table-c6-c9', 'Tables C.6-C.9, (C.18)-(C.21)', _table_c6_c9,
          'C_q and C_qp cells regenerated for 100 bar beside the printed tables'),
    Entry('bench-hydraulics', 'issue 4 (speed)', _bench,
          'Real-time factor of the three models'),
]
