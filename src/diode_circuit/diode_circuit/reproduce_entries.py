"""Studies of the thesis that diode_circuit contributes to ``reproduce`` (Papers A and B).

See pwa_plant.reproduce_api for the contract; the study code is in diode_circuit.studies.
"""

from __future__ import annotations

from pathlib import Path

from pwa_plant.reproduce_api import Entry, StudyResult

from . import studies

__all__ = ['ENTRIES']


def _bench_pwa(out_dir: Path, quick: bool) -> StudyResult:
    from pwa_plant.thesis.benchmark import msd_benchmark

    msd = msd_benchmark(quick=quick, progress=studies._say)
    diode = studies.diode_benchmark(quick, progress=studies._say)
    ours = {'speedup_msd': msd['speedup_msd'], 'speedup_msd_free': msd['speedup_msd_free'],
            'msd_pwa_cost': msd['pwa_cost'], 'msd_nl_cost': msd['nl_cost'],
            'speedup_diode': diode['speedup'], 'diode_pwa_cost': diode['pwa_cost'],
            'diode_poly_cost': diode['poly_cost']}
    notes = ('Nonlinear cost over PWA cost at equal error (costs: wall seconds per simulated '
             'second). speedup_msd: pwa_plant.thesis.benchmark.msd_benchmark (sampled stepping, '
             'solve_ivp loosened to the PWA model error). speedup_diode: '
             'diode_circuit.studies.diode_benchmark (sampled closed loop at 0.2 V, both models '
             'at equal numerical accuracy against their own tight solutions).')
    return StudyResult(ours, {}, notes, [])


ENTRIES: list[Entry] = [
    Entry('fig-b6', 'Fig. B.6 / A.6, Tables A.2, A.3, B.3', studies.study_fig_b6,
          'diode identification on a simulated rig: kappa, error, peak and valley'),
    Entry('fig-a7-a9', 'Figs. A.7-A.9 / B.7-B.9, Tables A.1, A.4', studies.study_fig_a7_a9,
          'step responses of the reference circuit and V.1-V.3, small-signal FRF of V.3'),
    Entry('fig-a8-b8', 'Figs. A.8 / B.8, Tables A.4 / B.4', studies.study_fig_a8_b8,
          'pulse responses of V.1-V.3 on the true diode against the identified model'),
    Entry('fig-b16', 'Fig. B.16 / 2.8, Table B.6', studies.study_fig_b16,
          'Table B.6 against the identified characteristic; its secants re-derived'),
    Entry('fig-a10', 'Fig. A.10', studies.study_fig_a10,
          '10 Hz sine sweep on V.3: two-level hysteresis, switch voltages'),
    Entry('table-a5', 'Table A.5, Figs. A.12-A.15', studies.study_table_a5,
          'bipolar pulse trains: minimum pulse width and amplitude that still switch'),
    Entry('fig-b10-b12', 'Figs. B.10-B.12, Table B.5', studies.study_fig_b10_b12,
          'integral-state feedback at 0.025 / 0.2 / 0.5 V and k_i = -30000'),
    Entry('fig-b17-b20', 'Figs. B.17-B.20, Table B.6', studies.study_fig_b17_b20,
          'PWA model (reference in the affine term) against the polynomial model'),
    Entry('lmi-pwa', '(1.27)-(1.29); (1.14); E.3.5; B.7-B.8', studies.study_lmi_pwa,
          'piecewise-quadratic Lyapunov SDPs: linear, switched (1.14), Paper E, diode loop'),
    Entry('bench-diode', 'B.7-B.8 (speed)', studies.study_bench_diode,
          'cost per simulated second, polynomial vs PWA, closed loop at 0.2 V'),
    Entry('bench-pwa', 'section 5.2, Ch. 2.4', _bench_pwa,
          'nonlinear over PWA cost at equal error: mass-spring-damper and tunnel diode'),
]
