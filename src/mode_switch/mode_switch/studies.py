"""Studies of Chapter 3.4 and Papers D and E for ``reproduce`` (registered in
``mode_switch/reproduce_entries.py``).

``fig-3.6``
    The three switching functions on one noisy force signal (Figs. 3.3, 3.5, 3.6).
``table-d2``
    The Paper D runs (0.03 m/s / 3500 N and 0.07 m/s / 7000 N) and their (D.17) indicators.
``fig-e8-e9``
    E.4.1 repeated over noise seeds: switches, switch times, position and force error
    statistics (mean and standard deviation over the runs, of the 100 Hz low-passed errors,
    as E.4.1 evaluates them).
``fig-e10-e13``
    The same for E.4.2 (dynamic environment).
``ff-limit-cycle``
    E.4.1 without the feed-forward term (the Paper D structure with the Paper E gains):
    the switch back from force to position control (Chapter 3.1).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pwa_controller.lpf import SecondOrderLowPass
from pwa_plant.reproduce_api import StudyResult

from .indicators import indicators
from .references import ForceSteps, HoldThenCosine
from .relays import DelayedRelay, HysteresisRelay, Relay
from .scenarios import (
    DT,
    PASSIVE_ANTAGONIST,
    TABLE_D2_SAMPLES,
    ScenarioResult,
    get_spec,
    run_scenario,
)

__all__ = ['switching_signal', 'count_switches', 'switching_study', 'repeat_scenario',
           'error_statistics', 'filtered_error', 'run_fig36', 'run_table_d2', 'run_fig_e8_e9',
           'run_fig_e10_e13', 'run_ff_limit_cycle']


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


# ----------------------------------------------------------------------- Chapter 3.4
def switching_signal(seed: int = 0, duration: float = 8.0, periods: int = 2,
                     noise_std: float = 500.0, dt: float = DT):
    """A load-force-like test signal: ``2000 - 3000 cos(2 pi t periods / duration)`` [N]
    plus Gaussian noise of ``noise_std`` clipped at +-3 std (D.3.4: peaks up to 1500 N).

    Returns ``t, clean, noisy``.
    """
    t = np.arange(int(round(duration / dt))) * dt
    clean = 2000.0 - 3000.0 * np.cos(2.0 * np.pi * periods * t / duration)
    rng = np.random.default_rng(seed)
    noise = np.clip(rng.normal(0.0, noise_std, t.size), -3 * noise_std, 3 * noise_std)
    return t, clean, clean + noise


def _run_relay(relay, sig) -> np.ndarray:
    out = np.empty(len(sig))
    out[0] = relay.reset(sig[0])
    for i in range(1, len(sig)):
        out[i] = relay.update(sig[i])
    return out


def count_switches(h) -> int:
    """Number of changes of a mode sequence."""
    return int(np.count_nonzero(np.diff(np.asarray(h))))


def switching_study(seed: int = 0, delay_samples: int = 40, **signal_kw) -> dict:
    """Relay, delayed relay and hysteresis relay (alpha = 1500, beta = -1500, xi = 2000 N)
    on :func:`switching_signal`; returns the series and the switch counts."""
    t, clean, noisy = switching_signal(seed, **signal_kw)
    xi = 2000.0
    h_clean = _run_relay(Relay(0.0, xi), clean)
    h_relay = _run_relay(Relay(0.0, xi), noisy)
    h_del = _run_relay(DelayedRelay(delay_samples, 0.0, xi), noisy)
    h_hyst = _run_relay(HysteresisRelay(1500.0, -1500.0, xi), noisy)
    return dict(t=t, clean=clean, noisy=noisy, h_clean=h_clean, h_relay=h_relay,
                h_delayed=h_del, h_hysteresis=h_hyst,
                crossings=count_switches(h_clean), switches_relay=count_switches(h_relay),
                switches_delayed=count_switches(h_del),
                switches_hysteresis=count_switches(h_hyst))


def run_fig36(out_dir: Path, quick: bool) -> StudyResult:
    seeds = range(2) if quick else range(20)
    runs = [switching_study(s) for s in seeds]
    r0 = runs[0]
    plt = _plt()
    fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
    axes[0].plot(r0['t'], r0['noisy'] - 2000.0, lw=0.4, color='0.6', label='F_H noisy')
    axes[0].plot(r0['t'], r0['clean'] - 2000.0, 'k', lw=1, label='F_H noise-free')
    for lvl in (1500.0, -1500.0):
        axes[0].axhline(lvl, color='r', ls='--', lw=0.8)
    axes[0].set_ylabel('F_H [N]')
    axes[0].legend(loc='upper right', fontsize=7)
    for ax, key, title in ((axes[1], 'h_relay', 'relay (3.3), Fig. 3.3'),
                           (axes[2], 'h_delayed', 'time-delayed relay (Fig. 3.4), Fig. 3.5'),
                           (axes[3], 'h_hysteresis', 'hysteresis relay (3.4), Fig. 3.6')):
        ax.step(r0['t'], r0[key], where='post', lw=0.8)
        ax.set_ylabel('h')
        ax.set_title(f'{title}: {count_switches(r0[key])} switches', fontsize=9)
    axes[-1].set_xlabel('t [s]')
    fig.tight_layout()
    name = 'fig-3.6_switching.png'
    fig.savefig(out_dir / name, dpi=110)
    plt.close(fig)
    ours = {
        'crossings': int(r0['crossings']),
        'switches_relay': int(np.mean([r['switches_relay'] for r in runs])),
        'switches_delayed': int(np.mean([r['switches_delayed'] for r in runs])),
        'switches_hysteresis': int(np.mean([r['switches_hysteresis'] for r in runs])),
        'switches_hysteresis_max': int(max(r['switches_hysteresis'] for r in runs)),
        'switches_relay_min': int(min(r['switches_relay'] for r in runs)),
        'seeds': len(runs),
    }
    notes = ('Signal 2000 - 3000 cos(pi t / 2) N over 8 s (4 crossings of F_H = 0), Gaussian '
             'noise std 500 N clipped at +-1500 N (D.3.4), relay input F_H = F_L - 2000 N. '
             'Relay: h = sign(F_H); delayed relay: 40 samples (20 ms, chosen); hysteresis: '
             'alpha = 1500, beta = -1500 N (E.24). Counts are means over the seeds. The thesis '
             'prints no counts: Figs. 3.3/3.5/3.6 show the relay chattering, the delayed relay '
             'switching late, the hysteresis relay switching once per crossing.')
    return StudyResult(ours=ours, thesis={}, notes=notes, plots=[name])


# ----------------------------------------------------------------------- repeated runs
def repeat_scenario(name, seeds: Sequence[int], model: str = 'full_order',
                    t_end: float | None = None, label: str | None = None,
                    **changes) -> list[ScenarioResult]:
    """Run a scenario once per seed (printing progress)."""
    out = []
    for i, s in enumerate(seeds):
        r = run_scenario(name, model=model, seed=s, t_end=t_end, record_true=True, **changes)
        out.append(r)
        ind = r.indicators
        _log(f'{label or get_spec(name).name}: run {i + 1}/{len(seeds)} (seed {s}) in '
             f'{r.loop.seconds:.1f} s; switches to force {ind["switches_to_force"]}, to '
             f'position {ind["switches_to_position"]}')
    return out


def _lowpass(sig: np.ndarray) -> np.ndarray:
    f = SecondOrderLowPass(100.0, 1.0 / DT)
    f.reset(float(sig[0]))
    return f.filter(sig)


def filtered_error(y: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``LPF(y) - LPF(ref)``: measurement and reference through the same 100 Hz filter.

    E.4.1: "the mean values and standard deviations of the control errors are evaluated from
    the signals processed by the second-order LPF with 100 Hz cutoff". Filtering only the
    measurement would add the filter's group delay times the ramp slope (2 zeta / omega_f =
    2.2 ms, 0.067 mm at the 30 mm/s of E.4.1) as a fake error. The filter is linear with its
    state reset to the first sample, so this equals the filtered error ``LPF(y - ref)``;
    samples where the reference is undefined (NaN) enter as zero error (they are outside the
    mode's window).
    """
    e = np.asarray(y, dtype=float) - np.asarray(ref, dtype=float)
    return _lowpass(np.where(np.isfinite(e), e, 0.0))


def _force_settle_window(res: ScenarioResult) -> tuple[float, float, float] | None:
    """(t0, t1, level) of the window where the held force has settled."""
    ind = res.indicators
    tf = ind['t_switch_force_s']
    if not np.isfinite(tf):
        return None
    plan = res.spec.force.build()
    if isinstance(plan, HoldThenCosine):
        return tf + plan.hold - 1.0, tf + plan.hold, plan.level
    if isinstance(plan, ForceSteps):
        t1 = tf + plan.times[1]
        return t1 - 0.5, t1, plan.levels[0]
    return res.loop.t[-1] - 1.0, res.loop.t[-1], plan.level


def error_statistics(results: Sequence[ScenarioResult]) -> dict:
    """The E.8/E.9 (E.12/E.13) numbers of repeated runs.

    The errors ``x - r(-1)`` and ``F_L - r(1)`` of measurement and reference both low-pass
    filtered (100 Hz, second order, as E.4.1 evaluates them; :func:`filtered_error`), taken
    where every run is in the respective mode, then averaged over runs sample by sample.

    Returns
    -------
    dict
        ``switches_to_force``, ``switches_to_position`` (maxima over runs),
        ``runs_once_each_way`` (runs with exactly one switch each way),
        ``t_switch_force_s``, ``t_switch_position_s`` (means), ``pos_err_mean_mm`` (time
        average of |mean over runs|), ``pos_err_bias_mm`` (time average of the signed mean),
        ``pos_err_std_mm`` (time average of the std over
        runs), ``pos_err_max_mm`` (largest |mean|), the same for force in N,
        ``force_settle_error_pct`` (mean over runs of |mean F_L - level| / level in the
        settle window, measured signal), ``force_settle_error_true_pct`` (same, noise-free),
        ``final_position_mm`` (mean), and the time axis and curves for plotting (arrays).
    """
    if not results:
        raise ValueError('error_statistics: no runs')
    n = min(r.loop.t.size for r in results)
    t = results[0].loop.t[:n]
    ep = np.array([filtered_error(r.loop['x'][:n], r.loop.ref_position[:n]) for r in results])
    ef = np.array([filtered_error(r.loop['f_l'][:n], r.loop.ref_force[:n]) for r in results])
    modes = np.array([r.loop.mode[:n] for r in results])
    in_pos = np.all(modes == -1, axis=0)
    in_force = np.all(modes == 1, axis=0)
    out: dict = {}
    inds = [r.indicators for r in results]
    out['switches_to_force'] = int(max(i['switches_to_force'] for i in inds))
    out['switches_to_position'] = int(max(i['switches_to_position'] for i in inds))
    out['runs_once_each_way'] = int(sum(i['switches_to_force'] == 1 and
                                        i['switches_to_position'] == 1 for i in inds))
    tfs = [i['t_switch_force_s'] for i in inds if np.isfinite(i['t_switch_force_s'])]
    out['t_switch_force_s'] = float(np.mean(tfs)) if tfs else float('nan')
    tp = [i['t_switch_position_s'] for i in inds if np.isfinite(i['t_switch_position_s'])]
    out['t_switch_position_s'] = float(np.mean(tp)) if tp else float('nan')
    for key, e, sel, scale in (('pos', ep, in_pos, 1e3), ('force', ef, in_force, 1.0)):
        unit = 'mm' if key == 'pos' else 'n'
        if sel.any():
            m = e[:, sel].mean(axis=0) * scale
            s = e[:, sel].std(axis=0) * scale
            out[f'{key}_err_mean_{unit}'] = float(np.mean(np.abs(m)))
            out[f'{key}_err_bias_{unit}'] = float(np.mean(m))
            out[f'{key}_err_std_{unit}'] = float(np.mean(s))
            out[f'{key}_err_max_{unit}'] = float(np.max(np.abs(m)))
        else:
            out[f'{key}_err_mean_{unit}'] = out[f'{key}_err_std_{unit}'] = float('nan')
            out[f'{key}_err_bias_{unit}'] = float('nan')
            out[f'{key}_err_max_{unit}'] = float('nan')
    errs, errs_true = [], []
    for r in results:
        w = _force_settle_window(r)
        if w is None:
            continue
        t0, t1, level = w
        sel = (r.loop.t >= t0) & (r.loop.t < t1) & (r.loop.mode == 1)
        if sel.any():
            errs.append(100.0 * abs(np.mean(r.loop['f_l'][sel]) - level) / level)
            errs_true.append(100.0 * abs(np.mean(r.loop.true('f_l')[sel]) - level) / level)
    out['force_settle_error_pct'] = float(np.mean(errs)) if errs else float('nan')
    out['force_settle_error_true_pct'] = float(np.mean(errs_true)) if errs_true else \
        float('nan')
    out['final_position_mm'] = float(np.mean([r.loop.true('x')[-1] for r in results]) * 1e3)
    out['overshoot_at_contact_true_n'] = float(np.mean(
        [r.indicators_true['overshoot_at_contact_n'] for r in results]))
    out['_t'] = t
    out['_ep'] = ep
    out['_ef'] = ef
    out['_in_pos'] = in_pos
    out['_in_force'] = in_force
    return out


def _finite_or_none(d: dict) -> dict:
    """Non-finite numbers (e.g. a switch that did not happen) become the string 'none'."""
    return {k: ('none' if isinstance(v, float) and not np.isfinite(v) else v)
            for k, v in d.items()}


def _public(stats: dict) -> dict:
    return _finite_or_none({k: v for k, v in stats.items() if not k.startswith('_')})


def _plot_errors(stats: dict, results, out_dir: Path, prefix: str, title: str) -> list[str]:
    plt = _plt()
    t = stats['_t']
    names = []
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    r0 = results[0].loop
    axes[0].plot(r0.t, r0.ref_position * 1e3, 'k--', lw=0.8, label='r(-1)')
    axes[0].plot(r0.t, r0.true('x') * 1e3, lw=0.8, label='x (seed 0)')
    axes[0].set_ylabel('x [mm]')
    axes[0].legend(fontsize=7)
    axes[1].plot(r0.t, r0['f_l'], lw=0.3, color='0.6', label='F_L measured')
    axes[1].plot(r0.t, r0.true('f_l'), lw=0.8, label='F_L true')
    axes[1].plot(r0.t, np.where(r0.mode == 1, r0.ref_force, np.nan), 'k--', lw=0.8,
                 label='r(1)')
    axes[1].set_ylabel('F_L [N]')
    axes[1].set_xlabel('t [s]')
    axes[1].legend(fontsize=7)
    axes[0].set_title(title, fontsize=9)
    fig.tight_layout()
    name = f'{prefix}_response.png'
    fig.savefig(out_dir / name, dpi=110)
    plt.close(fig)
    names.append(name)
    for key, sel_key, scale, ylabel, suffix in (
            ('_ep', '_in_pos', 1e3, 'position error [mm]', 'position_error'),
            ('_ef', '_in_force', 1.0, 'force error [N]', 'force_error')):
        e = stats[key] * scale
        sel = stats[sel_key]
        m = np.where(sel, e.mean(axis=0), np.nan)
        s = np.where(sel, e.std(axis=0), np.nan)
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.plot(t, m, lw=0.8, label=f'mean over {e.shape[0]} runs')
        ax.fill_between(t, m - s, m + s, alpha=0.3, label='+- 1 std')
        ax.set_xlabel('t [s]')
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=7)
        ax.set_title(f'{title}: {suffix.replace("_", " ")} (100 Hz LPF)', fontsize=9)
        fig.tight_layout()
        name = f'{prefix}_{suffix}.png'
        fig.savefig(out_dir / name, dpi=110)
        plt.close(fig)
        names.append(name)
    return names


def _repeated_study(scenario: str, entry: str, out_dir: Path, quick: bool, title: str,
                    quick_t_end: float | None, quick_seeds: int = 2,
                    **changes) -> tuple[dict, list[str], list]:
    seeds = list(range(quick_seeds)) if quick else list(range(20))
    t_end = quick_t_end if quick else None
    results = repeat_scenario(scenario, seeds, t_end=t_end, label=entry, **changes)
    stats = error_statistics(results)
    plots = _plot_errors(stats, results, out_dir, entry, title)
    ours = _public(stats)
    ours['runs'] = len(results)
    ours['t_end_s'] = float(results[0].loop.t[-1])
    return ours, plots, results


def passive_antagonist_comparison(hard: ScenarioResult) -> dict:
    """E.4.1 in process with the dragged left cylinder (:data:`PASSIVE_ANTAGONIST`) against
    the hard-stop run ``hard`` of the same seed: true F_L on both ramps, switch-time shifts."""
    r = run_scenario('e41', seed=hard.seed, environment='antagonist',
                     param_overrides=PASSIVE_ANTAGONIST)
    i, h = r.indicators, hard.indicators
    t, f = r.loop.t, r.loop.true('f_l')
    out_ramp = (t >= 0.5) & (t <= i['t_switch_force_s'] - 0.5)
    back_ramp = (t >= i['t_switch_position_s'] + 1.0) & (t <= i['t_switch_position_s'] + 3.0)
    return {'f_l_ramp_out_passive_n': float(np.mean(f[out_ramp])),
            'f_l_ramp_back_passive_n': float(np.mean(f[back_ramp])),
            'f_l_ramp_out_hard_stop_n': float(np.mean(hard.loop.true('f_l')[out_ramp])),
            'switches_passive': int(i['switches_to_force'] + i['switches_to_position']),
            'switch_force_shift_passive_ms': 1e3 * (i['t_switch_force_s']
                                                    - h['t_switch_force_s']),
            'switch_position_shift_passive_ms': 1e3 * (i['t_switch_position_s']
                                                       - h['t_switch_position_s']),
            'overshoot_at_contact_passive_true_n':
                float(r.indicators_true['overshoot_at_contact_n']),
            'overshoot_at_contact_hard_stop_true_n':
                float(hard.indicators_true['overshoot_at_contact_n'])}


def run_fig_e8_e9(out_dir: Path, quick: bool) -> StudyResult:
    ours, plots, results = _repeated_study('e41', 'fig-e8-e9', out_dir, quick,
                                           'E.4.1 hard stop, Table E.2 gains with FF', None)
    ours.update(passive_antagonist_comparison(results[0]))
    notes = ('E.4.1 on the full-order model, force noise std 350 N (derived from D.3.4, '
             'see mode_switch.scenarios), one run per seed (quick: 2 seeds). Only the force '
             'sensor is noisy (D.3.4 gives no other noise level), so the outbound ramp is '
             'the same in every run (zero spread); runs differ after the contact. Errors of '
             'measurement and reference both 100 Hz low-passed (E.4.1; filtering only the '
             'measurement showed its 2.2 ms group delay as a 0.067 mm error on the ramps), '
             'mean/std over runs sample by sample; *_bias = time average of the signed mean, '
             '*_mean = time average of |mean|, *_std = time average of std, *_max = largest '
             '|mean|. The thesis prints no numbers for Figs. E.8/E.9; it reports one switch '
             'each way, the switch back near 8.5 s (Fig. E.6 zoom) and a return to the start '
             'position. Force-plan timing (hold 2 s, fall 5 s) is chosen (not printed). '
             'The runs use the hard stop, so F_L is 0 on the ramps; E.4.1 says the dragged '
             'left cylinder (BDCV in zero position, both lines to tank) adds a passive load '
             'there (Fig. E.7). *_passive: seed 0 in process with that left cylinder '
             '(mode_switch.scenarios.PASSIVE_ANTAGONIST, in process only: the plant node '
             'cannot take these PRV/BDCV values; docs/misprints.md): mean true F_L on the '
             'outbound and the return ramp, switch-time shifts against the hard-stop run, '
             'and the true force overshoot at contact (the left mass and friction damp it).')
    thesis = {'switches_to_force': 1, 'switches_to_position': 1, 'final_position_mm': 0.0}
    return StudyResult(ours=ours, thesis=thesis, notes=notes, plots=plots)


def run_fig_e10_e13(out_dir: Path, quick: bool) -> StudyResult:
    ours, plots, results = _repeated_study('e42', 'fig-e10-e13', out_dir, quick,
                                           'E.4.2 dynamic environment', 11.0, quick_seeds=1)
    lo, hi, fmax = [], [], []
    for r in results:
        sw = r.indicators
        t0, t1 = sw['t_switch_force_s'], sw['t_switch_position_s']
        if np.isfinite(t0) and np.isfinite(t1):
            w = (r.loop.t >= t0) & (r.loop.t < t1)
            lo.append(r.loop.true('x')[w].min())
            hi.append(r.loop.true('x')[w].max())
            fmax.append(r.loop.true('f_l')[w].max())
    ours['x_force_min_mm'] = 1e3 * min(lo) if lo else 'none'
    ours['x_force_max_mm'] = 1e3 * max(hi) if hi else 'none'
    ours['f_l_force_max_true_n'] = max(fmax) if fmax else 'none'
    notes = ('E.4.2 on the full-order model with the antagonist environment of pwa_plant: '
             'the BDCV at a fixed feed-forward opening (0.14 of the assumed full K_bdcv), '
             'the PRV before it pulsed from 0.5 to 27.8 bar from 4 s to 10 s with a 10 ms lag '
             '(hydraulics_paper_e.yaml; reasoning in mode_switch.scenarios); quick: 1 seed, '
             '11 s. The position reference after the switch back is recomputed from the '
             'measured position (offset fading over 2 s). Ramp amplitude, sinusoid and '
             'force-step timing are chosen (not printed). The thesis reports a switch to '
             'force after 4 s and back after 10 s, and that the rod stays off the stroke ends '
             'while the force is held (x_force_min_mm / x_force_max_mm: extremes over the '
             'runs between the two switches). force_settle_error_pct: window 1.5-2.0 s after '
             'the switch, i.e. the end of the 3375 N step, while the antagonist still yields.')
    thesis = {'switches_to_force': 1, 'switches_to_position': 1}
    return StudyResult(ours=ours, thesis=thesis, notes=notes, plots=plots)


FF_VARIANTS = (
    # key suffix, changes to the e41 spec, label
    ('', dict(gains='paper_d'), 'Table D.1 gains, no FF (Paper D structure)'),
    ('_e2_no_ff', dict(feed_forward=False), 'Table E.2 gains, FF removed'),
    ('_with_ff', dict(), 'Table E.2 gains with FF (E.22)'),
    ('_d1_with_ff', dict(gains='paper_d', feed_forward=True), 'Table D.1 gains plus FF'),
)


def run_ff_limit_cycle(out_dir: Path, quick: bool) -> StudyResult:
    seeds = [0] if quick else [0, 1, 2, 3, 4]
    t_end = 10.5 if quick else None   # quick: 2 s past the switch back, not the way home
    ours: dict = {}
    runs = {}
    for suffix, changes, label in FF_VARIANTS:
        res = repeat_scenario('e41', seeds, t_end=t_end, label=f'ff-limit-cycle {label}',
                              **changes)
        runs[suffix] = res
        ind = [r.indicators for r in res]
        ours[f'switches_to_force{suffix}'] = int(max(i['switches_to_force'] for i in ind))
        ours[f'switches_to_position{suffix}'] = int(max(i['switches_to_position'] for i in ind))
        ours[f'final_position_mm{suffix}'] = float(
            np.mean([r.loop.true('x')[-1] for r in res]) * 1e3)
        ours[f't_switch_position_s{suffix}'] = float(np.mean([i['t_switch_position_s']
                                                              for i in ind]))
    r = runs[''][0].loop
    tp = runs[''][0].indicators['t_switch_position_s']
    after = r.t >= tp
    ours['u_saturated_fraction_after_switch_back'] = float(np.mean(np.abs(r.u[after]) >= 0.999))
    i0 = int(np.argmax(after))
    ours['u_c_at_switch_back'] = float(r.u_c[i0])
    ours['minus_k1_x_at_switch_back'] = float(-73.3 * r.true('x')[i0])
    ours['runs_per_variant'] = len(seeds)
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for suffix, _, label in FF_VARIANTS[:3]:
        res = runs[suffix][0].loop
        axes[0].plot(res.t, res.true('x') * 1e3, lw=0.8, label=label)
        axes[1].plot(res.t, res.true('f_l'), lw=0.8, label=label)
        axes[2].step(res.t, res.mode, where='post', lw=0.8, label=label)
    axes[0].set_ylabel('x [mm]')
    axes[1].set_ylabel('F_L [N]')
    axes[2].set_ylabel('h')
    axes[2].set_xlabel('t [s]')
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    name = 'ff-limit-cycle_runs.png'
    fig.savefig(out_dir / name, dpi=110)
    plt.close(fig)
    notes = ('E.4.1 (full-order model, force noise std 350 N) without the feed-forward term. '
             'Main keys: the Paper D structure (Table D.1 gains, FF = 0) - the force phase '
             'holds 3500 N, but at the switch back u_c = -K1 x - K3 P_L with the integrator '
             'reset saturates the valve (u_c_at_switch_back, minus_k1_x_at_switch_back), the '
             'rod shoots back, the integrator winds up and drives it into the stop again: '
             'the limit cycle of switching between the modes described in Chapter 3.1. '
             '*_e2_no_ff: the Table E.2 gains with FF removed already lose the contact '
             '(-K4 F_L - K3 P_L without FF pulls the rod back), also a mode limit cycle. '
             '*_with_ff and *_d1_with_ff: with FF = K1 / K4 both gain sets switch once each '
             'way and return home. The thesis prints no switch counts.')
    thesis = {'switches_to_force_with_ff': 1, 'switches_to_position_with_ff': 1,
              'final_position_mm_with_ff': 0.0}
    return StudyResult(ours=_finite_or_none(ours), thesis=thesis, notes=notes, plots=[name])


# ----------------------------------------------------------------------- Table D.2
TABLE_D2 = {
    'sse_position_m_003': 0.7e-3, 'sse_force_n_003': 10.7, 'ise_position_003': 0.012,
    'ise_force_003': 1.25e9, 'mse_position_003': 5.65e-7, 'mse_force_003': 178e3,
    'sse_position_m_007': 1.6e-3, 'sse_force_n_007': 1.72, 'ise_position_007': 0.0237,
    'ise_force_007': 3.72e9, 'mse_position_007': 2.65e-6, 'mse_force_007': 197e3,
}


def run_table_d2(out_dir: Path, quick: bool) -> StudyResult:
    ours: dict = {}
    plots = []
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(10, 6))
    for col, (scen, tag) in enumerate((('paper-d-003', '003'), ('paper-d-007', '007'))):
        spec = get_spec(scen)
        t_end = None
        if quick:
            t_end = 0.11 / spec.position.slope + 1.0
        _log(f'table-d2: running {scen}')
        res = run_scenario(scen, seed=0, t_end=t_end)
        L = res.loop
        ind = indicators(L.t, L.mode, L.ref, L['x'], L['f_l'])
        ours[f'sse_position_m_{tag}'] = abs(ind['sse_position'])
        ours[f'sse_force_n_{tag}'] = abs(ind['sse_force'])
        ours[f'ise_position_{tag}'] = ind['ise_sum_position']
        ours[f'ise_force_{tag}'] = ind['ise_sum_force']
        ours[f'ise_integral_position_{tag}'] = ind['ise_position']
        ours[f'ise_integral_force_{tag}'] = ind['ise_force']
        ours[f'mse_position_{tag}'] = ind['mse_position']
        ours[f'mse_force_{tag}'] = ind['mse_force']
        ours[f'samples_position_{tag}'] = ind['n_position']
        ours[f'samples_force_{tag}'] = ind['n_force']
        ours[f'sse_position_signed_m_{tag}'] = ind['sse_position']
        ours[f'sse_force_signed_n_{tag}'] = ind['sse_force']
        ours[f't_switch_force_s_{tag}'] = ind['t_switch_force_s']
        ours[f'switches_{tag}'] = len(ind['switch_times_s'])
        ours[f'overshoot_at_contact_n_{tag}'] = ind['overshoot_at_contact_n']
        ours[f'overshoot_at_contact_true_n_{tag}'] = res.indicators_true['overshoot_at_contact_n']
        axes[0, col].plot(L.t, L.ref_position * 1e3, 'k--', lw=0.8, label='r(-1)')
        axes[0, col].plot(L.t, L['x'] * 1e3, lw=0.8, label='x')
        axes[0, col].set_title(spec.description, fontsize=8)
        axes[0, col].set_ylabel('x [mm]')
        axes[1, col].plot(L.t, L['f_l'], lw=0.3, color='0.6', label='F_L measured')
        axes[1, col].plot(L.t, L.true('f_l'), lw=0.8, label='F_L true')
        axes[1, col].plot(L.t, np.where(L.mode == 1, L.ref_force, np.nan), 'k--', lw=0.8,
                          label='r(1)')
        axes[1, col].set_ylabel('F_L [N]')
        axes[1, col].set_xlabel('t [s]')
        axes[1, col].legend(fontsize=7)
    fig.tight_layout()
    name = 'table-d2_runs.png'
    fig.savefig(out_dir / name, dpi=110)
    plt.close(fig)
    plots.append(name)
    notes = ('Paper D parameters and Table D.1 gains (no FF), full-order model, force noise '
             'std 350 N, seed 0 (quick: runs end 1 s after the nominal contact). Errors '
             'e = y - r on the measured signals. SSE = |mean e| over the last 0.5 s of each '
             'phase (0.05 s before a switch left out; signed values under *_signed_*). '
             'ISE is reported as the sample sum sum(e_i^2), because Table D.2 ISE / MSE equals '
             'a sample count (e.g. 1.25e9 / 178e3 = 7022 samples); the integral int e^2 dt of '
             '(D.17) is under ise_integral_*. The thesis indicators come from rig '
             'measurements, ours from the simulated rig.')
    expected, derivation = {}, {}
    for tag in ('003', '007'):
        for i, phase in enumerate(('position', 'force')):
            key = f'samples_{phase}_{tag}'
            expected[key] = TABLE_D2_SAMPLES[tag][i]
            derivation[key] = (f'Table D.2 ise_{phase}_{tag} / mse_{phase}_{tag} = '
                               f'{TABLE_D2[f"ise_{phase}_{tag}"]:g} / '
                               f'{TABLE_D2[f"mse_{phase}_{tag}"]:g}')
    notes += (' The force phase lasts the sample count Table D.2 implies (expected '
              'samples_force_*; the run ends at nominal contact + that count, see '
              'mode_switch.scenarios.TABLE_D2_SAMPLES). The position counts (21239 and 8943 '
              'samples, 10.6 s and 4.5 s) are longer than the ramps to the stop (3.7 s, '
              '1.6 s): the thesis\' position phase must include time before the ramp, '
              'which it does not describe, so ours cover the ramp only.')
    if quick:
        notes += ' Quick: runs end 1 s after the nominal contact, so counts are short.'
    return StudyResult(ours=_finite_or_none(ours), thesis=dict(TABLE_D2), notes=notes,
                       plots=plots, expected=expected, expected_derivation=derivation)
