"""The studies behind the reproduce entries of Papers A and B (and the diode benchmark).

Each ``study_*`` function takes ``(out_dir, quick)`` and returns a
``pwa_plant.reproduce_api.StudyResult``; :mod:`diode_circuit.reproduce_entries` only lists
them. Plots are matplotlib (Agg) PNGs named after the entry.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pwa_plant.reproduce_api import StudyResult

from .circuit import CircuitPlant, equilibria, load_circuit, simulate_open_loop
from .closed_loop import (
    REF_PERIOD,
    TABLE_B5,
    LoopGains,
    classify,
    run_closed_loop,
    simulate_continuous_loop,
)
from .diode import DIODE_RANGE, load_datasheet, load_kappa, load_pwa_diode, peak_valley
from .experiments import (
    PULSE_PERIOD,
    hysteresis_sweep,
    min_amplitude,
    min_width,
    pulse_switching,
    switching_table,
)
from .identification import datasheet_error, project_kappa
from .physical_diode import fit_residuals, load_physical_diode

__all__ = ['MEASURE_DT', 'PULSE_AMPLITUDE', 'PULSE_WIDTHS', 'TABLE_A5', 'diode_benchmark',
           'linear_frf', 'pulse_response', 'rise_time', 'secant_cells', 'static_thresholds',
           'study_bench_diode', 'study_fig_a7_a9', 'study_fig_a8_b8', 'study_fig_b16',
           'study_fig_a10', 'study_fig_b6', 'study_fig_b10_b12', 'study_fig_b17_b20',
           'study_lmi_pwa', 'study_table_a5']

UNSTABLE = LoopGains(ki=-30000.0)   # B.8, Fig. B.20


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _say(msg: str) -> None:
    print(msg, flush=True)


# --------------------------------------------------------------------------- Fig. B.6
def static_thresholds(h, R: float = 1500.0, v_split: float = 0.2) -> tuple[float, float]:
    """Static switch voltages of the circuit with series resistance ``R``: the input
    ``u = v + R h(v)`` at its local maximum before ``v_split`` (switch up) and its local
    minimum after it (switch down) [V]."""
    v = np.linspace(0.0, 0.5, 50001)
    u = v + R * np.asarray(h(v))
    lo = v < v_split
    return float(np.max(u[lo])), float(np.min(u[~lo]))


def study_fig_b6(out_dir: Path, quick: bool) -> StudyResult:
    """Identification (A.4 / B.4): EM.1-EM.3 on the simulated rig, kappa by least squares."""
    best, results = project_kappa(trials=2 if quick else None)
    h_true = load_physical_diode()
    h_b6 = load_pwa_diode()
    pv = peak_valley(best.polynomial)
    pv_true = peak_valley(h_true)
    ds = load_datasheet()
    plt = _plt()
    plots = []
    ex = best.example
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    n = min(ex['t'].size, 2000)
    ax[0, 0].plot(ex['t'][:n], ex['v'][:n], lw=0.8)
    ax[0, 0].set(title=f'{best.run.name}: raw diode voltage', xlabel='t [s]', ylabel='V')
    ax[1, 0].plot(ex['t'][:n], 1e3 * ex['i'][:n], lw=0.5)
    ax[1, 0].set(title='raw current (1 ohm shunt, 16 bit)', xlabel='t [s]', ylabel='mA')
    sel = ex['f'] <= 20 * best.run.frequency
    ax[0, 1].semilogy(ex['f'][sel], ex['v_spec'][sel] + 1e-9, label='voltage [V]')
    ax[0, 1].semilogy(ex['f'][sel], ex['i_spec'][sel] + 1e-12, label='current [A]')
    ax[0, 1].set(title='FFT (Fig. B.5)', xlabel='f [Hz]')
    ax[0, 1].legend()
    v = np.linspace(0, 0.5, 501)
    ax[1, 1].plot(best.v, 1e3 * best.i, '.', ms=2, label='binned, shifted')
    ax[1, 1].plot(v, 1e3 * h_true(v), 'k', lw=1.2, label='true (smooth, physical_diode)')
    ax[1, 1].plot(v, 1e3 * best.polynomial(v), label='identified (2.7)')
    ax[1, 1].plot(v, 1e3 * h_b6(v), '--', label='Table B.6 (PWA)')
    ax[1, 1].plot([ds.peak_v, ds.valley_v, ds.forward_v],
                  [1e3 * ds.peak_i, 1e3 * ds.valley_i, 1e3 * ds.forward_i], 'kx', ms=9,
                  label='data sheet')
    ax[1, 1].set(title='characteristic (Fig. B.6)', xlabel='u_D [V]', ylabel='i_D [mA]')
    ax[1, 1].legend(fontsize=8)
    fig.tight_layout()
    name = 'fig-b6_identification.png'
    fig.savefig(out_dir / name, dpi=110)
    plt.close(fig)
    plots.append(name)
    up_t, dn_t = static_thresholds(h_true)
    up_p, dn_p = static_thresholds(best.polynomial)
    ours = {
        'kappa': [float(k) for k in best.polynomial.kappa],
        'max_error_ma': 1e3 * best.max_error(h_true),
        'peak_v': pv.peak_v, 'peak_ma': 1e3 * pv.peak_i,
        'valley_v': pv.valley_v, 'valley_ma': 1e3 * pv.valley_i,
        'true_peak_v': pv_true.peak_v, 'true_peak_ma': 1e3 * pv_true.peak_i,
        'true_valley_v': pv_true.valley_v, 'true_valley_ma': 1e3 * pv_true.valley_i,
        'true_fit_residual_max_ma': float(1e3 * np.max(np.abs(fit_residuals(h_true)))),
        'switch_up_static_true_v': up_t, 'switch_down_static_true_v': dn_t,
        'switch_up_static_identified_v': up_p, 'switch_down_static_identified_v': dn_p,
        'chosen_run': best.run.name,
        'zero_shift_v': best.shift,
    }
    for k, r in results.items():
        ours[f'datasheet_rms_ma_{k.replace(".", "")}'] = 1e3 * datasheet_error(r.polynomial)
        ours[f'max_error_ma_{k.replace(".", "")}'] = 1e3 * r.max_error(h_true)
    thesis = {'peak_v': ds.peak_v, 'peak_ma': 1e3 * ds.peak_i, 'valley_v': ds.valley_v,
              'valley_ma': 1e3 * ds.valley_i, 'chosen_run': 'EM.2'}
    R = 1500.0
    expected = {'switch_up_static_true_v': ds.peak_v + R * ds.peak_i,
                'switch_down_static_true_v': ds.valley_v + R * ds.valley_i}
    derivation = {
        'switch_up_static_true_v': 'V_P + R I_P with the data sheet (Table A.2) and R = 1500 '
                                   'ohm (V.3): 0.065 + 1500 * 4.7e-3 = 7.115 V',
        'switch_down_static_true_v': 'V_V + R I_V: 0.35 + 1500 * 0.6e-3 = 1.25 V'}
    notes = ('Simulated rig (data/identification_runs.yaml): the diode is the smooth physical '
             'characteristic of diode_circuit.physical_diode (Sze/Roy form fitted to the '
             'data-sheet points and the Table B.6 vertices, data/diode_physical.yaml; '
             'true_* are its peak and valley), the thesis pipeline (FIR 512 / 3 f cut-off, '
             '1 mV bins, shift to start at 0 V, least squares) fits kappa. The thesis prints '
             'no kappa; its "thesis" numbers here are the data-sheet points it compares with '
             '(Table A.2). The run closest to the data sheet is kept, as the thesis did: here '
             'EM.1 (the thesis chose EM.2; with an integrator of 100 1/s the 10 Hz sweep '
             'lags to 85 % amplitude and never reaches 0.04 V, so the zero shift is wrong). '
             'The quintic still rounds the peak off (peak_ma below the true 4.70 mA). The '
             'true valley (0.30 mA at 0.39 V) lies below both sources, which disagree there '
             '(data sheet 0.6 mA at 0.35 V, Table B.6 0.4 mA): the fitted form has no freedom '
             'for a wider valley (the excess current goes to its bound, ~0). Static '
             'thresholds: u = v + R h(v) at its extrema (static_thresholds).'
             + (' Quick: 2 trials per run.' if quick else ''))
    return StudyResult(ours, thesis, notes, plots, expected, derivation)


# --------------------------------------------------------------------------- Fig. A.10
def study_fig_a10(out_dir: Path, quick: bool) -> StudyResult:
    """The 10 Hz, 5 V / 5 V sine sweep on V.3 (A.5): the rig's true diode, and the
    identified polynomial and Table B.6 models beside it."""
    p = load_circuit()
    s = hysteresis_sweep(p, load_physical_diode())
    s_poly = hysteresis_sweep(p, load_kappa())
    s_pwa = hysteresis_sweep(p, load_pwa_diode())
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    last = s.t >= s.t[-1] / 2
    ax[0].plot(s.u[last], s.x[last, 0], 'k', label='true (smooth diode)')
    ax[0].plot(s_poly.u[last], s_poly.x[last, 0], label='polynomial (identified)')
    ax[0].plot(s_pwa.u[last], s_pwa.x[last, 0], '--', label='PWA (Table B.6)')
    ax[0].axhline(0.1, color='k', lw=0.5)
    ax[0].axhline(0.4, color='k', lw=0.5)
    ax[0].set(xlabel='u [V]', ylabel='u_D [V]', title='input-output hysteresis (Fig. A.10)')
    ax[0].legend()
    ax[1].plot(s.t, s.x[:, 0], label='u_D (true)')
    ax[1].plot(s.t, s.u / 20, label='u / 20')
    ax[1].set(xlabel='t [s]', ylabel='V')
    ax[1].legend()
    fig.tight_layout()
    name = 'fig-a10_hysteresis.png'
    fig.savefig(out_dir / name, dpi=110)
    plt.close(fig)
    up, dn = static_thresholds(load_physical_diode())
    ours = {'switch_up_v': s.switch_up_v, 'switch_down_v': s.switch_down_v,
            'low_v': s.low_v, 'high_v': s.high_v,
            'switch_up_static_v': up, 'switch_down_static_v': dn,
            'hysteresis_centre_static_v': 0.5 * (up + dn),
            'poly_switch_up_v': s_poly.switch_up_v, 'poly_switch_down_v': s_poly.switch_down_v,
            'pwa_switch_up_v': s_pwa.switch_up_v, 'pwa_switch_down_v': s_pwa.switch_down_v}
    thesis = {'low_v': 0.1, 'high_v': 0.4}
    ds = load_datasheet()
    centre = 0.5 * (ds.peak_v + 1500 * ds.peak_i + ds.valley_v + 1500 * ds.valley_i)
    expected = {'hysteresis_centre_static_v': centre}
    derivation = {'hysteresis_centre_static_v': (
        'mean of the data-sheet thresholds V_P + R I_P = 7.115 V and V_V + R I_V = 1.25 V '
        '(R = 1500 ohm); A.6 calls its offset 4.1 V "the middle of the hysteresis"')}
    notes = ('Circuit V.3, the rig\'s true diode (smooth, diode_circuit.physical_diode), '
             'u = 5 - 5 cos(2 pi 10 t) V from rest; second period. The thesis prints only '
             'the levels: low below 0.1 V, high above 0.4 V (bounds, not values). With '
             'C = 47 uF the 10 Hz sweep is fast for the slow high branch: the up jump lies '
             'far past the static threshold (switch_up_v against switch_up_static_v), the '
             'down jump near it. poly_* / pwa_*: the same sweep on the identified polynomial '
             'and on Table B.6.')
    return StudyResult(ours, thesis, notes, [name], expected, derivation)


# --------------------------------------------------------------------------- Table A.5
#: Table A.5's four settings (offset, amplitude [V]) x widths, with the figure each shows.
TABLE_A5 = (((5.0, 5.0), 0.32, 'A.12'), ((5.0, 5.0), 0.18, 'A.13'),
            ((4.1, 3.4), 0.32, 'A.14'), ((4.1, 3.4), 0.18, 'A.15'))


def _a5_key(offset: float, amplitude: float, width: float) -> str:
    return (f'switches_{int(round(100 * width))}pct_{str(amplitude).replace(".", "v")}'
            f'_offset_{str(offset).replace(".", "v")}')


def study_table_a5(out_dir: Path, quick: bool) -> StudyResult:
    """Pulse trains of Table A.5 at its printed settings (A.6), on the rig's true diode."""
    p, h = load_circuit(), load_physical_diode()
    w_min = min_width(p, h, amplitude=5.0, offset=5.0)
    a_min = min_amplitude(p, h, width=0.32, offset=4.1)
    corners = {(o, a, w, fig): pulse_switching(p, h, o, a, w) for (o, a), w, fig in TABLE_A5}
    ours = {'min_width_pct_5v': 100 * w_min, 'min_amplitude_v_32pct': a_min,
            'pulse_period_s': PULSE_PERIOD, 'min_pulse_ms_5v': 1e3 * w_min * PULSE_PERIOD}
    for (o, a, w, _), r in corners.items():
        ours[_a5_key(o, a, w)] = 'yes' if r.success else 'no'
        ours[_a5_key(o, a, w) + '_up_pulses'] = 'yes' if all(r.switched[0::2]) else 'no'
    # the list of figures captions A.14/A.15 with offset 4.2 V (Table A.5: 4.1 V)
    for w in (0.32, 0.18):
        ours[_a5_key(4.2, 3.4, w)] = 'yes' if pulse_switching(p, h, 4.2, 3.4, w).success \
            else 'no'
    if not quick:
        for label, hm in (('poly', load_kappa()), ('pwa', load_pwa_diode())):
            ours[f'{label}_min_width_pct_5v'] = 100 * min_width(p, hm, 5.0, 5.0)
            ours[f'{label}_min_amplitude_v_32pct'] = min_amplitude(p, hm, 0.32, 4.1)
            for (o, a), w, _ in TABLE_A5:
                ours[f'{label}_{_a5_key(o, a, w)}'] = \
                    'yes' if pulse_switching(p, hm, o, a, w).success else 'no'
    plt = _plt()
    plots = []
    fig, axs = plt.subplots(2, 2, figsize=(11, 6), sharex=True)
    for ax, ((o, a, w, fg), r) in zip(axs.T.ravel(), corners.items()):
        ax.plot(r.t, r.u / 20, lw=0.8, label='u / 20')
        ax.plot(r.t, r.x[:, 0], label='u_D')
        ax.set(title=f'Fig. {fg}: amplitude {a} V, offset {o} V, width {100 * w:.0f} %: '
                     f'{"switches" if r.success else "fails"}', ylabel='V')
        ax.title.set_fontsize(8)
    axs[1, 0].set_xlabel('t [s]')
    axs[1, 1].set_xlabel('t [s]')
    axs[0, 0].legend()
    fig.tight_layout()
    name = 'table-a5_pulses.png'
    fig.savefig(out_dir / name, dpi=110)
    plt.close(fig)
    plots.append(name)
    if not quick:
        widths = np.round(np.arange(0.04, 0.501, 0.02), 3)
        amps = np.round(np.arange(1.0, 5.001, 0.2), 3)
        _say(f'table-a5: {widths.size} x {amps.size} pulse trains')
        ok = switching_table(p, h, widths, amps, offset=4.1)
        ours['table_widths_pct'] = [float(100 * w) for w in widths]
        ours['table_amplitudes_v'] = [float(a) for a in amps]
        ours['table_switches'] = ok.astype(int).tolist()
        fig, ax = plt.subplots(figsize=(7, 5))
        ax.pcolormesh(amps, 100 * widths, ok.astype(float), shading='nearest', cmap='RdYlGn')
        ax.set(xlabel='pulse amplitude [V]', ylabel='pulse width [% of period]',
               title='switches both ways (green), offset 4.1 V, period '
                     f'{PULSE_PERIOD * 1e3:.0f} ms')
        name = 'table-a5_map.png'
        fig.savefig(out_dir / name, dpi=110)
        plt.close(fig)
        plots.append(name)
    thesis = {'min_width_pct_5v': 19.0, _a5_key(5.0, 5.0, 0.32): 'yes',
              _a5_key(5.0, 5.0, 0.18): 'no', _a5_key(4.1, 3.4, 0.32): 'no',
              _a5_key(4.1, 3.4, 0.18): 'no'}
    expected = {'min_amplitude_v_32pct': 3.5}
    derivation = {'min_amplitude_v_32pct': (
        'A.6 lowers the amplitude in 0.1 V steps at 32 % and offset 4.1 V until 3.4 V fails '
        '(Fig. A.14), so 3.5 V is the last amplitude that switched')}
    notes = ('Circuit V.3, the rig\'s true diode (smooth, diode_circuit.physical_diode), '
             'bipolar pulses at the printed settings of Table A.5: offset 5 V with 5 V '
             'amplitude (Figs. A.12/A.13), offset 4.1 V with 3.4 V (A.14/A.15); the minimum '
             'amplitude is searched at 4.1 V, the minimum width at 5 V / 5 V, in the '
             'thesis\' 0.1 V and 1 % steps. The pulse period is not printed (project: '
             f'{PULSE_PERIOD} s); the minimum width scales with it (the slow down-switch of '
             'the 47 uF circuit takes a fixed time). *_up_pulses: whether the up pulses '
             'alone switched (at 3.4 V the down pulse to 0.7 V is what fails: the true '
             'valley needs u below ~0.85 V statically, and the pulse is too short to '
             'discharge C that far). poly_* / pwa_* (full run): the identified polynomial '
             'and Table B.6 in place of the true diode. *_offset_4v2: the list of figures '
             'captions A.14/A.15 with offset 4.2 V, Table A.5 prints 4.1 V.')
    return StudyResult(ours, thesis, notes, plots, expected, derivation)


# --------------------------------------------------------------------------- Figs. B.10-B.12
def study_fig_b10_b12(out_dir: Path, quick: bool) -> StudyResult:
    """Closed loop of B.6, sampled at 2 kHz, polynomial model; pulses 0.025 / 0.2 / 0.5 V."""
    p, h = load_circuit(), load_kappa()
    t_end = 0.1 if quick else 2 * REF_PERIOD
    runs = {}
    for key, r, g in (('0025', 0.025, TABLE_B5), ('0200', 0.2, TABLE_B5),
                      ('0500', 0.5, TABLE_B5), ('unstable', 0.2, UNSTABLE)):
        _say(f'fig-b10-b12: r = {r} V, ki = {g.ki:g}')
        runs[key] = run_closed_loop(p, h, r, g, t_end=t_end)
    verdicts = {k: classify(v) for k, v in runs.items()}
    pos = run_closed_loop(p, h, 0.2, t_end=min(t_end, 0.1), positive_only=True)
    v_pos = classify(pos)
    ours = {f'outcome_{k}': v.outcome for k, v in verdicts.items()}
    h_true = load_physical_diode()   # the rig (B.13-B.15 were measured on it)
    true_runs = {}
    for key, r in (('0025', 0.025), ('0200', 0.2), ('0500', 0.5)):
        _say(f'fig-b10-b12: true diode, r = {r} V')
        true_runs[key] = run_closed_loop(p, h_true, r, TABLE_B5, t_end=t_end)
        vt = classify(true_runs[key])
        ours[f'true_outcome_{key}'] = vt.outcome
        ours[f'true_amplitude_{key}_v'] = vt.amplitude
    t_on = runs['0200'].meta['t_on']
    cycle = (runs['0200'].t >= 0.6 * t_on) & (runs['0200'].t < t_on)   # the settled cycle
    ours.update({
        'amplitude_0200_v': verdicts['0200'].amplitude,
        'period_0200_s': verdicts['0200'].period,
        'overshoot_0500_v': verdicts['0500'].overshoot,
        'overshoot_0025_v': verdicts['0025'].overshoot,
        'u_max_0200_v': float(np.nanmax(runs['0200'].u[cycle])),
        'u_min_0200_v': float(np.nanmin(runs['0200'].u[cycle])),
        'outcome_0200_positive_only': v_pos.outcome,
        'amplitude_0200_positive_only_v': v_pos.amplitude,
        'period_0200_positive_only_s': v_pos.period,
        'diverged_after_s': float(runs['unstable'].t[-1]),
    })
    ours = {k: ('none' if isinstance(v, float) and not np.isfinite(v) else v)
            for k, v in ours.items()}   # e.g. no period when the quick run shows no cycle
    plt = _plt()
    fig, axs = plt.subplots(2, 3, figsize=(14, 7))
    for ax, key in zip(axs[0], ('0025', '0200', '0500')):
        res = runs[key]
        ax.plot(res.t, res.r, 'k--', lw=0.8, label='r')
        ax.plot(res.t, res.x[:, 0], label='x1 (identified polynomial)')
        ax.plot(true_runs[key].t, true_runs[key].x[:, 0], lw=0.8, label='x1 (true diode)')
        ax.set(title=f'r = {res.meta["amplitude"]} V: {verdicts[key].outcome}',
               xlabel='t [s]', ylabel='x1 [V]')
    axs[0, 0].legend()
    res = runs['0200']
    axs[1, 0].plot(res.x[:, 0], 1e3 * res.x[:, 1], lw=0.7)
    axs[1, 0].set(title='phase portrait, r = 0.2 V (Fig. B.11)', xlabel='x1 [V]',
                  ylabel='x2 [mA]')
    axs[1, 1].plot(pos.t, pos.x[:, 0], label='x1, u >= 0 (B.6.3)')
    axs[1, 1].plot(pos.t, pos.u / 50, lw=0.6, label='u / 50')
    axs[1, 1].set(title='rig option: positive command only', xlabel='t [s]')
    axs[1, 1].legend(fontsize=8)
    un = runs['unstable']
    axs[1, 2].plot(un.x[:, 0], 1e3 * un.x[:, 1])
    axs[1, 2].set(title='k_i = -30000: diverges (Fig. B.20)', xlabel='x1 [V]',
                  ylabel='x2 [mA]')
    fig.tight_layout()
    name = 'fig-b10-b12_closed_loop.png'
    fig.savefig(out_dir / name, dpi=110)
    plt.close(fig)
    thesis = {'outcome_0025': 'converged', 'outcome_0200': 'limit_cycle',
              'outcome_0500': 'converged', 'outcome_unstable': 'diverged',
              'u_max_0200_v': 12.0, 'u_min_0200_v': -6.0}
    notes = ('Circuit V.3, identified polynomial (the thesis simulated its identified (2.7); '
             'ours is identified from the smooth true diode), Table B.5 gains, controller '
             'pwa_controller.IntegralStateFeedback at 2 kHz, reference pulses of 50 % width '
             f'and period {REF_PERIOD} s (not printed). The thesis prints no amplitude, '
             'period or overshoot; it reports u between about 12 V and -6 V in the limit '
             'cycle (its text); u_max/u_min here are taken over the settled cycle. Outcomes '
             'and amplitudes are classified on the last 40 % of the first pulse. true_*: '
             'the same loop on the rig\'s true diode (smooth, physical_diode), the '
             'counterpart of the measured Figs. B.13-B.15 (but with a bipolar command).'
             + (' Quick: 0.1 s.' if quick else ''))
    return StudyResult(ours, thesis, notes, [name])


# --------------------------------------------------------------------------- Figs. B.17-B.20
def study_fig_b17_b20(out_dir: Path, quick: bool) -> StudyResult:
    """Continuous closed loop: polynomial model (the thesis' Simulink) against the PWA model
    ``diode_pwa_system`` with the reference in the affine term (the thesis' PWLTool)."""
    from pwa_plant.pwa.simulate import simulate_pwa

    from .pwa_model import diode_pwa_system, equilibrium_analysis, lyapunov_certificate

    p, h = load_circuit(), load_kappa()
    t_end = 0.03 if quick else 0.1
    ours, curves = {}, {}
    for key, r, g in (('0025', 0.025, TABLE_B5), ('0200', 0.2, TABLE_B5),
                      ('0500', 0.5, TABLE_B5), ('unstable', 0.2, UNSTABLE)):
        _say(f'fig-b17-b20: r = {r} V, ki = {g.ki:g}, {t_end} s')
        nl = simulate_continuous_loop(p, h, r, g, t_end=t_end)
        system = diode_pwa_system(p, r, g)
        t0 = time.perf_counter()
        pw = simulate_pwa(system, np.zeros(3), dt=nl.meta['dt'],
                          t_end=t_end if not nl.diverged else float(nl.t[-1]))
        ours[f'pwa_seconds_{key}'] = time.perf_counter() - t0
        eq = equilibrium_analysis(system)
        ours[f'equilibrium_cell_{key}'] = eq.cell
        ours[f'equilibrium_stable_{key}'] = 'yes' if eq.stable else 'no'
        ours[f'lyapunov_{key}'] = lyapunov_certificate(p, r, g)[0].status
        n = min(len(nl.t), len(pw.t))
        if key != 'unstable':
            ours[f'max_diff_{key}_v'] = float(np.max(np.abs(nl.x[:n, 0] - pw.x[:n, 0])))
            if not quick:   # 0.03 s is too short to tell a slow convergence from a cycle
                ours[f'outcome_nl_{key}'] = classify(nl).outcome
                ours[f'outcome_pwa_{key}'] = classify(_as_loop(pw, nl)).outcome
        else:
            ours['unstable_everywhere'] = 'yes' if eq.unstable_everywhere else 'no'
            ours['unstable_pwa_x1_end_v'] = float(pw.x[-1, 0])
        curves[key] = (nl, pw)
    plt = _plt()
    fig, axs = plt.subplots(1, 4, figsize=(16, 4))
    for ax, (key, (nl, pw)) in zip(axs, curves.items()):
        ax.plot(nl.x[:, 0], 1e3 * nl.x[:, 1], label='polynomial (Simulink)')
        ax.plot(pw.x[:, 0], 1e3 * pw.x[:, 1], '--', label='PWA (PWLTool)')
        ax.set(title=f'r = {nl.meta["amplitude"]} V' + (', k_i = -30000'
                                                         if key == 'unstable' else ''),
               xlabel='x1 [V]', ylabel='x2 [mA]')
    axs[0].legend(fontsize=8)
    fig.tight_layout()
    name = 'fig-b17-b20_pwa_vs_nonlinear.png'
    fig.savefig(out_dir / name, dpi=110)
    plt.close(fig)
    notes = ('Continuous-time loop (B.10)-(B.12) from rest at constant r: the identified '
             'polynomial (LSODA) against the four-cell PWA model (B.13)-(B.18) with r in the '
             'affine term, simulated exactly per cell by pwa_plant.pwa.simulate_pwa. The '
             'thesis reports only qualitative accordance (no numbers). Equilibrium analysis: '
             'the equilibrium x1 = r lies in cell I / II / IV; its eigenvalues are stable / '
             'an unstable focus (hence the limit cycle) / stable; with k_i = -30000 no cell '
             'is Hurwitz. lyapunov_*: the piecewise-quadratic Lyapunov SDP of issue 6 '
             '(pwa_controller.design.lmi.pwq_lyapunov, cells bounded by '
             'pwa_model.DIODE_DOMAIN) on the loop shifted to its equilibrium: feasible = '
             'exponentially stable on that box.'
             + (' Quick: 0.03 s.' if quick else ''))
    return StudyResult(ours, {}, notes, [name])


# --------------------------------------------------------------------------- lmi-pwa
def study_lmi_pwa(out_dir: Path, quick: bool) -> StudyResult:
    """Piecewise-quadratic Lyapunov SDPs (1.27)-(1.29): the generic cases of
    ``pwa_controller.design.hydraulic_lmi.project_cases`` (linear, (1.14), Paper E) and the
    diode loop (B.13)-(B.18) of :func:`pwa_model.diode_pwa_system`
    (:func:`pwa_model.lmi_cases`)."""
    from pwa_controller.design.hydraulic_lmi import project_cases

    from .pwa_model import DIODE_DOMAIN, diode_pwa_system, lmi_cases

    _say('lmi-pwa: linear, (1.14) and Paper E SDPs')
    res = dict(project_cases('all'))
    _say('lmi-pwa: diode loop SDPs')
    diode = {name: r for name, (r, _) in lmi_cases().items()}
    res.update(diode)
    keys = {'feasible_linear': 'stable linear system',
            'feasible_switched_1_14': 'switched (1.14), piecewise quadratic',
            'feasible_common_quadratic_1_14': 'switched (1.14), common quadratic',
            'feasible_paper_e_position': 'Paper E position loop (E.27), Table E.2',
            'feasible_paper_e_force': 'Paper E force loop (E.27), Table E.2'}
    ours: dict = {k: int(res[v].feasible) for k, v in keys.items()}
    for prefix, key in (('diode loop r = 0.025 V (', 'feasible_diode_0025'),
                        ('diode loop r = 0.2 V (', 'feasible_diode_0200'),
                        ('diode loop r = 0.5 V (', 'feasible_diode_0500'),
                        ('diode loop r = 0.2 V, k_i = -30000', 'feasible_diode_ki_negative')):
        ours[key] = int(next(r for n, r in diode.items() if n.startswith(prefix)).feasible)
    loop = diode_pwa_system(load_circuit(), 0.2)   # A of each cell does not depend on r
    ours['diode_cell_max_real_pole'] = [float(np.max(np.linalg.eigvals(c.A).real))
                                        for c in loop.cells]
    notes = '; '.join(f'{n}: {r.summary()}' for n, r in res.items())
    notes += ('; diode_cell_max_real_pole: largest real part of the closed-loop eigenvalues '
              'in cells I-IV (rad/s): cell II (negative slope) is unstable on its own, which '
              'is why the equilibrium at 0.2 V has no certificate and the loop cycles there')
    thesis = {'feasible_switched_1_14': 0, 'feasible_common_quadratic_1_14': 0,
              'feasible_paper_e_position': 1, 'feasible_paper_e_force': 1,
              'feasible_diode_0025': 1, 'feasible_diode_0500': 1, 'feasible_diode_0200': 0,
              'feasible_diode_ki_negative': 0}
    box = ', '.join(f'{lo:g}..{hi:g}' for lo, hi in DIODE_DOMAIN)
    return StudyResult(ours=ours, thesis=thesis, notes=(
        'Piecewise-quadratic Lyapunov SDP (1.27)-(1.29), pwa_controller.design.lmi '
        '(cvxpy + Clarabel), every certificate re-checked by eigenvalues. Expected answers: '
        'stable linear system feasible; (1.14) is unstable under switching (Fig. 1.5c), so '
        'neither a common nor a piecewise quadratic function can exist; Paper E loops: '
        'Hurwitz, so feasible. Diode loop: diode_circuit.pwa_model.diode_pwa_system '
        '(circuit V.3, Table B.5 gains, Table B.6 cells with d_II = 0.0048) shifted to its '
        'equilibrium; the thesis does no Lyapunov analysis (B.8: out of scope), the "thesis" '
        'values are what its simulations show: stable at 0.025 V and 0.5 V (B.6.2), limit '
        'cycle at 0.2 V, divergence for k_i = -30000 (Fig. B.20). The diode SDPs bound the '
        f'cells by the operating box DIODE_DOMAIN (x1, x2, x3: {box} V, A, V s); without it '
        '(unbounded cells I and IV) no certificate exists for any reference, so the result '
        'is local to that box. ' + notes), plots=[])


def _as_loop(pw, like):
    from .closed_loop import LoopResult

    return LoopResult(pw.t, pw.x, np.zeros(len(pw.t)), np.full(len(pw.t), like.r[0]),
                      pw.outcome != 'ok' or bool(np.any(np.abs(pw.x[:, 0]) > 2.0)),
                      dict(like.meta))


# --------------------------------------------------------------------------- benchmark
def diode_benchmark(quick: bool = False, repeats: int | None = None,
                    target: float = 1e-6, progress=None) -> dict:
    """Cost per simulated second of the sampled closed-loop 0.2 V run: polynomial model
    (``CircuitPlant``, LSODA) against the PWA model (``PWAPlant``, exact per cell), at equal
    numerical accuracy.

    Each model's accuracy is its largest ``|x1|`` error against its own tight solution
    (LSODA at rtol 1e-12). The PWA stepper is exact up to its root finding; the polynomial
    gets the loosest rtol on a ladder whose error is within ``max(pwa_error, target)``
    (``target`` = 1 uV, 1/300 of the rig's 16-bit LSB). Timings are wall clock, best of
    ``repeats``.
    """
    from .pwa_model import PWAPlant

    say = progress or (lambda m: None)
    p, h_poly, h_pwa = load_circuit(), load_kappa(), load_pwa_diode()
    t_end = 0.03 if quick else 0.1
    reps = repeats or (1 if quick else 3)

    def run(plant):
        t0 = time.perf_counter()
        res = run_closed_loop(p, None, 0.2, t_end=t_end, plant=plant)
        return time.perf_counter() - t0, res.x[:, 0]

    def best(make):
        out = None
        tb = np.inf
        for _ in range(reps):
            t, x = run(make())
            if t < tb:
                tb, out = t, x
        return tb, out

    tight = {'rtol': 1e-12, 'atol': (1e-13, 1e-16)}
    say('bench-diode: references (LSODA, rtol 1e-12)')
    _, ref_pwa = run(CircuitPlant(p, h_pwa, **tight))
    _, ref_poly = run(CircuitPlant(p, h_poly, **tight))
    t_pwa, x_pwa = best(lambda: PWAPlant(p))
    e_pwa = float(np.max(np.abs(x_pwa - ref_pwa)))
    say(f'  PWA exact: error {e_pwa:.3g} V, {t_pwa / t_end:.3g} s per simulated s')
    goal = max(e_pwa, target)
    ladder = []
    chosen = None
    for k in range(3, 12):
        rt = 10.0 ** -k
        _, x = run(CircuitPlant(p, h_poly, rtol=rt, atol=(rt * 0.5, rt * 5e-3)))
        e = float(np.max(np.abs(x - ref_poly)))
        ladder.append([rt, e])
        say(f'  polynomial rtol {rt:g}: error {e:.3g} V')
        if e <= goal:
            chosen = rt
            break
    if chosen is None:
        raise RuntimeError(f'diode_benchmark: no rtol reached {goal:.3g} V')
    t_poly, _ = best(lambda: CircuitPlant(p, h_poly, rtol=chosen,
                                          atol=(chosen * 0.5, chosen * 5e-3)))
    out = {'t_sim': t_end, 'pwa_cost': t_pwa / t_end, 'pwa_error_v': e_pwa,
           'poly_cost': t_poly / t_end, 'poly_rtol': chosen, 'poly_error_v': ladder[-1][1],
           'target_v': goal, 'speedup': t_poly / t_pwa, 'ladder': ladder,
           'model_difference_v': float(np.max(np.abs(ref_poly - ref_pwa)))}
    say(f'  polynomial at equal accuracy: rtol {chosen:g}, {out["poly_cost"]:.3g} s per '
        f'simulated s; speedup (poly / PWA) {out["speedup"]:.3g}')
    return out


def study_bench_diode(out_dir: Path, quick: bool) -> StudyResult:
    """bench-diode: the figures of :func:`diode_benchmark`."""
    b = diode_benchmark(quick, progress=_say)
    ours = {k: v for k, v in b.items() if k != 'ladder'}
    ours['ladder'] = b['ladder']
    notes = ('Sampled closed loop at 2 kHz, r = 0.2 V (limit cycle), Table B.5 gains; cost = '
             'wall seconds per simulated second on this machine, best of 3 (quick: 1, 0.03 '
             's). Equal accuracy = each model within max(PWA error, 1 uV) of its own tight '
             'solution. model_difference_v is how far the two models (identified polynomial '
             'and Table B.6) drift apart on this run: the limit cycles differ in shape.')
    return StudyResult(ours, {}, notes, [])


# --------------------------------------------------------------------------- Figs. A.7-A.9
def rise_time(t: np.ndarray, y: np.ndarray, lo: float = 0.1, hi: float = 0.9) -> float:
    """10-90 % rise time [s] of ``y`` from ``y[0]`` to ``y[-1]`` (first crossings)."""
    y0, y1 = float(y[0]), float(y[-1])
    if y1 == y0:
        raise ValueError('rise_time: the response does not move')
    f = (np.asarray(y, float) - y0) / (y1 - y0)
    return float(t[np.argmax(f >= hi)] - t[np.argmax(f >= lo)])


def linear_frf(p, h, u0: float, x1: float, f: np.ndarray) -> tuple[np.ndarray, float]:
    """Small-signal FRF ``x1 / u`` of (A.6)-(A.7) at the equilibrium ``x1`` (input ``u0``),
    and its -3 dB frequency [Hz]: ``1 / (L C s^2 + (R C + L g) s + 1 + R g)``, ``g = h'(x1)``.
    """
    g = float(h.slope(x1))
    s = 2j * np.pi * np.asarray(f, float)
    H = 1.0 / (p.L * p.C * s ** 2 + (p.R * p.C + p.L * g) * s + 1.0 + p.R * g)
    mag = np.abs(H) / abs(H[0])
    i3 = np.flatnonzero(mag < 10 ** (-3 / 20))
    return H, float(f[i3[0]]) if i3.size else float('nan')


def study_fig_a7_a9(out_dir: Path, quick: bool) -> StudyResult:
    """Figs. A.7 / B.7 (transient of the Table A.1 reference circuit), A.8 / B.8 (step
    responses of V.1-V.3, Table A.4) and A.9 / B.9 (FRF of V.3), on the rig's true diode."""
    h = load_physical_diode()
    plt = _plt()
    u_step = 10.0   # V: above the up threshold (7.1 V), so every circuit ends on the high branch
    fig, axs = plt.subplots(1, 3, figsize=(15, 4))
    ours: dict = {}
    for ax, name, t_end in ((axs[0], 'reference', 20e-9), (axs[1], 'V.1', 100e-9),
                            (axs[2], 'V.3', 0.5)):
        p = load_circuit(name)
        t, x = simulate_open_loop(p, h, lambda tt: u_step, t_end,
                                  t_eval=np.linspace(0.0, t_end, 4001))
        key = name.replace('.', '').lower()
        ours[f'rise_time_{key}_s'] = rise_time(t, x[:, 0])
        ours[f'final_x1_{key}_v'] = float(x[-1, 0])
        scale, unit = (1e9, 'ns') if t_end < 1e-6 else (1e3, 'ms')
        ax.plot(t * scale, x[:, 0], label='x1 = u_D [V]')
        ax.plot(t * scale, 100 * x[:, 1], label='100 x2 [A]')
        ax.set(title=f'{name}: step to {u_step:g} V, rise {ours[f"rise_time_{key}_s"] * scale:.3g}'
                     f' {unit}', xlabel=f't [{unit}]')
        ax.title.set_fontsize(9)
        ax.legend(fontsize=8)
    axs[0].set_ylabel('V, A')
    fig.tight_layout()
    names = ['fig-a7-a9_transients.png']
    fig.savefig(out_dir / names[0], dpi=110)
    plt.close(fig)
    p = load_circuit('V.2')
    t, x = simulate_open_loop(p, h, lambda tt: u_step, 0.3, t_eval=np.linspace(0, 0.3, 4001))
    ours['rise_time_v2_s'] = rise_time(t, x[:, 0])
    # FRF of V.3 at the two stable branches for u = 5 V (the A.5 offset)
    p = load_circuit('V.3')
    eq = equilibria(p, h, 5.0)
    f = np.logspace(0, 4, 801)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for x1, label in ((eq[0], 'low'), (eq[-1], 'high')):
        H, f3 = linear_frf(p, h, 5.0, x1, f)
        ours[f'bandwidth_{label}_hz'] = f3
        ours[f'x1_{label}_v'] = float(x1)
        a1.semilogx(f, 20 * np.log10(np.abs(H) / abs(H[0])), label=f'{label} branch, x1 = '
                    f'{x1:.3f} V: -3 dB at {f3:.0f} Hz')
        a2.semilogx(f, np.degrees(np.unwrap(np.angle(H))))
    a1.axvline(100.0, color='k', lw=0.5)
    a1.set(ylabel='|x1/u| (normalised) [dB]', title='V.3 small-signal FRF (cf. Fig. A.9)')
    a1.legend(fontsize=8)
    a2.set(xlabel='f [Hz]', ylabel='phase [deg]')
    fig.tight_layout()
    names.append('fig-a7-a9_frf.png')
    fig.savefig(out_dir / names[1], dpi=110)
    plt.close(fig)
    thesis: dict = {}
    expected = {'rise_time_v3_s': 100e-6}
    derivation = {'rise_time_v3_s': (
        'A.4: the circuit must respond slower than about 100 us to be sampled (a lower '
        'bound, not a value); V.3 was chosen as slow enough')}
    notes = ('Open-loop responses on the smooth true diode (diode_circuit.physical_diode) to a '
             f'step of u from 0 to {u_step:g} V (the pulse amplitude of Fig. A.7 is not '
             'printed; 10 V is above the up threshold, so the state ends on the high branch). '
             'Table A.1 reference circuit: "time constants ... a few nanoseconds" (A.4); V.1 '
             '(= the experimental set) in nanoseconds too; V.2/V.3 in milliseconds, above the '
             '~100 us A.4 asks for. FRF: the circuit linearised at the two stable equilibria '
             'for u = 5 V (the thesis simulated the full op-amp circuit in Multisim with a '
             '1N3715, so its phase goes beyond -180 deg; ours cannot); A.9 reads "starting '
             'from about 100 Hz, a magnitude decrease is already observable".')
    return StudyResult(ours, thesis, notes, names, expected, derivation)


# --------------------------------------------------------------------------- Figs. A.8 / B.8
PULSE_AMPLITUDE = 10.0   # V: the MicroLabBox's output limit (B.6: "limited by +-10V"); above
#                          the up threshold (7.1 V), so every circuit switches up and back
PULSE_WIDTHS = {'V.1': 100e-9, 'V.2': 50e-3, 'V.3': 100e-3}   # s: not printed; each several
#                          times the configuration's slowest (fall) time, so both edges settle
MEASURE_DT = 1e-6        # s: A.3, the MicroLabBox input channels sample at 1e6 Hz


def pulse_response(p, h, amplitude: float, width: float, n: int = 4001) -> dict:
    """Open-loop response from rest to one pulse ``u = amplitude`` on ``[0, width)``, 0 after,
    over ``2 width``: 10-90 % rise and fall times of ``x1``, the plateau, the trajectory."""
    t = np.linspace(0.0, 2 * width, 2 * n - 1)
    t, x = simulate_open_loop(p, h, lambda tt: amplitude if tt < width else 0.0, 2 * width,
                              t_eval=t, breakpoints=[width], max_step=width / 400)
    up = t < width
    return {'t': t, 'x': x, 'rise_s': rise_time(t[up], x[up, 0]),
            'fall_s': rise_time(t[~up], x[~up, 0]), 'high_v': float(x[up][-1, 0]),
            'high_a': float(x[up][-1, 1]), 'end_v': float(x[-1, 0])}


def study_fig_a8_b8(out_dir: Path, quick: bool) -> StudyResult:
    """Figs. A.8 / B.8: pulse responses of V.1-V.3 (Tables A.4 / B.4), the rig's true diode
    (the "experiment") against the identified polynomial (2.7) (the "simulation")."""
    truth, model = load_physical_diode(), load_kappa()
    n = 801 if quick else 4001
    plt = _plt()
    fig, axs = plt.subplots(1, 3, figsize=(15, 4))
    ours: dict = {}
    for ax, name in zip(axs, ('V.1', 'V.2', 'V.3')):
        p, w = load_circuit(name), PULSE_WIDTHS[name]
        key = name.replace('.', '').lower()
        rt = pulse_response(p, truth, PULSE_AMPLITUDE, w, n)
        rm = pulse_response(p, model, PULSE_AMPLITUDE, w, n)
        ours[f'rise_time_{key}_s'] = rt['rise_s']
        ours[f'fall_time_{key}_s'] = rt['fall_s']
        ours[f'high_x1_{key}_v'] = rt['high_v']
        ours[f'high_x2_{key}_ma'] = 1e3 * rt['high_a']
        ours[f'rise_time_{key}_model_s'] = rm['rise_s']
        ours[f'fall_time_{key}_model_s'] = rm['fall_s']
        ours[f'rise_ratio_model_{key}'] = rm['rise_s'] / rt['rise_s']
        ours[f'fall_ratio_model_{key}'] = rm['fall_s'] / rt['fall_s']
        ours[f'high_x1_diff_model_{key}_mv'] = 1e3 * (rm['high_v'] - rt['high_v'])
        ours[f'max_x1_diff_model_{key}_v'] = float(np.max(np.abs(rm['x'][:, 0] - rt['x'][:, 0])))
        ours[f'samples_in_rise_{key}'] = rt['rise_s'] / MEASURE_DT
        scale, unit = (1e9, 'ns') if w < 1e-6 else (1e3, 'ms')
        u = np.where(rt['t'] < w, PULSE_AMPLITUDE, 0.0)
        ax.plot(rt['t'] * scale, u / 20, 'k:', lw=0.8, label='u / 20 [V]')
        ax.plot(rt['t'] * scale, rt['x'][:, 0], label='x1 true (rig)')
        ax.plot(rm['t'] * scale, rm['x'][:, 0], '--', label='x1 identified (2.7)')
        ax.plot(rt['t'] * scale, 50 * rt['x'][:, 1], label='50 x2 true [A]')
        ax.set(title=f'{name}: rise {rt["rise_s"] * scale:.3g} {unit}, fall '
                     f'{rt["fall_s"] * scale:.3g} {unit}', xlabel=f't [{unit}]')
        ax.title.set_fontsize(9)
        ax.legend(fontsize=7)
    axs[0].set_ylabel('V, A')
    fig.suptitle(f'Figs. A.8 / B.8: {PULSE_AMPLITUDE:g} V pulse, Table A.4 configurations',
                 fontsize=10)
    fig.tight_layout()
    name = 'fig-a8-b8_pulses.png'
    fig.savefig(out_dir / name, dpi=110)
    plt.close(fig)
    expected = {'rise_time_v3_s': 100e-6, 'samples_in_rise_v1': 1.0}
    derivation = {
        'rise_time_v3_s': 'A.5: "the circuits time response is required to be slower than '
                          'about 100us" (a lower bound read as a value; V.3 was chosen as '
                          'slow enough)',
        'samples_in_rise_v1': 'A.5: the Table A.1 experimental set (= V.1) is "significantly '
                              'faster than available sampling time" (1 us, A.3): fewer than '
                              'one sample in the rise (an upper bound)'}
    notes = ('Fig. A.8 / B.8 show simulation against measurement for V.1-V.3 and print no '
             'numbers; the thesis reads them as "well in accord ... in both steady-state and '
             'transient (rise time) phases". Here the "measurement" is the rig\'s truth (the '
             'smooth diode, diode_circuit.physical_diode) and the "simulation" the identified '
             'quintic (2.7) (rise/fall_ratio_model, high_x1_diff_model). Pulse: 0 -> '
             f'{PULSE_AMPLITUDE:g} V (the +-10 V output limit of B.6; the amplitude is not '
             'printed) for 100 ns (V.1), 50 ms (V.2), 100 ms (V.3), then 0 V; 10-90 % times of '
             'x1. The fall is slower than the rise: x1 creeps down the high branch until the '
             'valley, then drops; max_x1_diff_model is the down jump arriving earlier on the '
             'model (its valley is higher). samples_in_rise at the 1 us sampling of A.3.'
             + (' Quick mode: 801 samples per pulse instead of 4001.' if quick else ''))
    return StudyResult(ours, {}, notes, [name], expected, derivation)


# --------------------------------------------------------------------------- Fig. B.16 / 2.8
def secant_cells(h, points: Sequence[float]) -> tuple[list[float], list[float]]:
    """Slopes and offsets of the secants of ``h`` between consecutive ``points`` [V]."""
    v = np.asarray(points, float)
    i = np.asarray(h(v), float)
    k = np.diff(i) / np.diff(v)
    d = i[:-1] - k * v[:-1]
    return [float(a) for a in k], [float(b) for b in d]


def study_fig_b16(out_dir: Path, quick: bool) -> StudyResult:
    """Fig. B.16 / 2.8: Table B.6 against the identified characteristic, and Table B.6
    re-derived as the secants of the identified polynomial through its printed breaks."""
    d = load_pwa_diode()
    poly, truth = load_kappa(), load_physical_diode()
    breaks = list(d.breaks)
    pts = [0.0, *breaks, DIODE_RANGE[1]]
    k_poly, d_poly = secant_cells(poly, pts)
    k_true, d_true = secant_cells(truth, pts)
    v = np.linspace(*DIODE_RANGE, 1001)
    ours = {'k_from_identified': k_poly, 'd_from_identified': d_poly,
            'k_from_true': k_true, 'd_from_true': d_true,
            'max_diff_b6_identified_ma': float(1e3 * np.max(np.abs(d(v) - poly(v)))),
            'max_diff_b6_true_ma': float(1e3 * np.max(np.abs(d(v) - truth(v)))),
            'rms_diff_b6_identified_ma': float(1e3 * np.sqrt(np.mean((d(v) - poly(v)) ** 2)))}
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(v, 1e3 * truth(v), 'k', lw=1.2, label='true (smooth)')
    ax.plot(v, 1e3 * poly(v), label='identified (2.7)')
    ax.plot(v, 1e3 * d(v), '--', label='Table B.6 (d_II = 0.0048)')
    ax.plot(pts, 1e3 * np.asarray(poly(np.array(pts))), 'o', mfc='none',
            label='secant points on (2.7)')
    for w in breaks:
        ax.axvline(w, color='k', ls='-.', lw=0.6)
    ax.set(xlabel='u_D [V]', ylabel='i_D [mA]', title='Fig. B.16 / 2.8: PWA characteristic')
    ax.legend(fontsize=8)
    fig.tight_layout()
    name = 'fig-b16_characteristic.png'
    fig.savefig(out_dir / name, dpi=110)
    plt.close(fig)
    b6 = _b6_printed()
    thesis = {'k_from_identified': b6['slopes'], 'd_from_identified': b6['printed_offsets']}
    expected = {'d_from_identified': b6['offsets']}
    derivation = {'d_from_identified': 'Table B.6 offsets with d_II read as 0.0048 A '
                                       '(docs/misprints.md)'}
    notes = ('Fig. 2.8: the cells are secants through points of the measured characteristic '
             '(circles at the cell boundaries). Here the secants of our identified '
             'polynomial through 0, the printed W1-W3 and 0.5 V (k/d_from_identified), and '
             'of the smooth true diode (k/d_from_true), beside the printed Table B.6. Our '
             'identified quintic rounds the peak off, so cell I is flatter than printed and '
             'cell II less steep; the true diode, fitted to the B.6 vertices, gives back cells '
             'close to the print.')
    return StudyResult(ours, thesis, notes, [name], expected, derivation)


def _b6_printed() -> dict:
    from .diode import _load_yaml
    return _load_yaml('diode_pwa_table_b6.yaml')
