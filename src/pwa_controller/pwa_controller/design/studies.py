"""Reproduce studies of issue 6: ``fig-e3-e4``, ``fig-e5``, ``fig-d3-d4``.

``reproduce_entries.py`` only lists them; the work is here and in the modules it calls. The
``lmi-pwa`` entry (the SDPs of :mod:`.lmi`, cases in :mod:`.hydraulic_lmi`, on the linear,
(1.14), Paper E and tunnel-diode cases) is registered by ``diode_circuit``, which owns the
diode loop.
"""

from __future__ import annotations

from pathlib import Path

from pwa_plant.reproduce_api import Entry, StudyResult

from . import hydraulic_models as dm

__all__ = ['ENTRIES', 'run_fig_e3_e4']


def _pairs(values) -> list[list[float]]:
    return [[float(z.real), float(z.imag)] for z in values]


def run_fig_e3_e4(out_dir: Path, quick: bool) -> StudyResult:
    """Table E.2 gains: closed-loop poles and bandwidths of both modes; Figs. E.3/E.4."""
    from .paper_e import load_plant_params, table_e2_report, write_figures

    params = load_plant_params('paper_e')
    rep = table_e2_report(params, 'paper_e', 'printed')
    der = table_e2_report(params, 'paper_e', 'derived')
    plots = write_figures(params, out_dir, 'fig-e3-e4', 'paper_e', 'printed')
    pos, force = rep[dm.POSITION], rep[dm.FORCE]
    op_p = dm.operating_point(params, dm.POSITION)
    op_f = dm.operating_point(params, dm.FORCE)
    ours = {
        'bandwidth_position_hz': pos.bandwidth_hz,
        'bandwidth_force_hz': force.bandwidth_hz,
        'poles_position': _pairs(pos.poles),
        'poles_force': _pairs(force.poles),
        'zeros_position': _pairs(pos.zeros),
        'zeros_force': _pairs(force.zeros),
        'derived_bandwidth_position_hz': der[dm.POSITION].bandwidth_hz,
        'derived_bandwidth_force_hz': der[dm.FORCE].bandwidth_hz,
        'derived_poles_position': _pairs(der[dm.POSITION].poles),
        'derived_poles_force': _pairs(der[dm.FORCE].poles),
        'derived_omega_position': op_p.omega, 'derived_k_s_position': op_p.k_s,
        'derived_d_s_position': op_p.d_s,
        'derived_omega_force': op_f.omega, 'derived_k_s_force': op_f.k_s,
        'derived_d_s_force': op_f.d_s,
    }
    thesis = {'bandwidth_position_hz': 21.0, 'bandwidth_force_hz': 2.5,
              'derived_omega_position': 2.23e3, 'derived_k_s_position': 1.0151e3,
              'derived_d_s_position': 30.755, 'derived_omega_force': 2.0125e3,
              'derived_k_s_force': 6.2499e3, 'derived_d_s_force': 0.0}
    notes = (
        'Linearised closed loops (E.27)/(E.29)-(E.35) built from hydraulics_paper_e.yaml and '
        'the Table E.2 gains (GAIN_PRESETS paper_e), at the E.3.5 operating point. Poles are '
        'the controllable and observable eigenvalues (the extended-state 1, F_L in position '
        'and x in force mode are not seen from r to y). Each mode: one complex pair (the '
        'hydraulics, far left) and two real dominant poles, as Fig. 4.1 describes. Bandwidth: '
        "-3 dB of r -> y (python-control); the thesis reads 'about 21 Hz' and 'about 2.5 Hz' "
        'off Fig. E.4. derived_*: operating point from the parameters (friction line = '
        'viscous asymptote (sigma, F_c) of the fitted Stribeck curve, P_L from the steady '
        'force balance): Omega_position within 0.1 %, k_s within 0.1 %, d_s = F_c of the fit '
        '(40.9 N vs 30.755); force mode at 3500 N gives Omega = 1803 vs printed 2012.5 (the '
        'printed value implies P_L = 1.9 MPa) and k_s = sigma, not 6250; the force-mode '
        'dominant poles and bandwidth move by < 2 %.')
    return StudyResult(ours=ours, thesis=thesis, notes=notes, plots=plots)


def run_fig_e5(out_dir: Path, quick: bool) -> StudyResult:
    """Multiple Lyapunov functions (E.36) along periodic switching (Fig. E.5)."""
    from .lyapunov import periodic_switching_study

    res = periodic_switching_study(periods=3 if quick else 6, out_dir=out_dir,
                                   prefix='fig-e5')
    return StudyResult(ours=res.ours(), thesis={'non_increasing': 1}, notes=res.notes(),
                       plots=res.plots)


def run_fig_d3_d4(out_dir: Path, quick: bool) -> StudyResult:
    """Paper D least-squares gain optimisation from the printed start points (Figs. D.3/D.4)."""
    from .optimise import optimisation_study

    return optimisation_study(out_dir, quick)


ENTRIES: list[Entry] = [
    Entry('fig-e3-e4', 'Figs. 4.1, E.3, E.4; E.3.5', run_fig_e3_e4,
          'closed-loop poles/zeros and bandwidths of both modes for the Table E.2 gains'),
    Entry('fig-e5', 'Fig. E.5; (E.36); 4.2', run_fig_e5,
          'multiple Lyapunov functions of both modes at periodic switching'),
    Entry('fig-d3-d4', 'Figs. D.3, D.4; Table D.1; (D.15), (D.16)', run_fig_d3_d4,
          'least-squares gain optimisation of both modes from the printed start points'),
]
