"""The Table E.2 design report: poles, zeros, bandwidths and Figs. 4.1/E.3/E.4 (E.3.5).

This is what ``design poles`` prints and the ``fig-e3-e4`` reproduce entry runs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import hydraulic_models as dm
from .analysis import ModeReport, mode_report, plot_bode, plot_pole_zero

__all__ = ['load_plant_params', 'mode_operating_point', 'table_e2_report', 'plant_poles',
           'write_figures', 'report_lines', 'OPERATING_CHOICES']

OPERATING_CHOICES = ('printed', 'derived')


def load_plant_params(name: str = 'paper_e'):
    """``pwa_plant.hydraulics.load_params(name)`` (the one parameter source)."""
    try:
        from pwa_plant.hydraulics import load_params
    except ImportError:   # the package __init__ may not re-export it yet
        from pwa_plant.hydraulics.params import load_params
    return load_params(name)


def mode_operating_point(params, mode: int, operating: str = 'printed',
                         friction: str = 'asymptote') -> dm.OperatingPoint:
    """``'printed'``: E.3.5's Omega, k_s, d_s; ``'derived'``:
    :func:`.hydraulic_models.operating_point`."""
    if operating == 'printed':
        return dm.printed_operating_point(params, mode)
    if operating == 'derived':
        return dm.operating_point(params, mode, friction=friction)
    raise ValueError(f'operating must be one of {OPERATING_CHOICES}, got {operating!r}')


def _gains(gains):
    if isinstance(gains, str):
        from pwa_controller.gains import GAIN_PRESETS

        if gains not in GAIN_PRESETS:
            raise ValueError(f'unknown gain preset {gains!r}; have {sorted(GAIN_PRESETS)}')
        return GAIN_PRESETS[gains]
    return gains


def table_e2_report(params, gains='paper_e', operating: str = 'printed',
                    friction: str = 'asymptote') -> dict[int, ModeReport]:
    """:class:`analysis.ModeReport` of both closed-loop modes (E.27) for a gain set."""
    gs = _gains(gains)
    consts = dm.hydraulic_constants(params)
    out = {}
    for mode in (dm.POSITION, dm.FORCE):
        op = mode_operating_point(params, mode, operating, friction)
        loop = dm.paper_e_closed_loop(consts, op, gs.for_mode(mode))
        out[mode] = mode_report(loop, name=f'{dm.mode_name(mode)} control ({gs.name}, '
                                           f'{operating} operating point)')
    return out


def plant_poles(params, mode: int, operating: str = 'printed',
                friction: str = 'asymptote') -> np.ndarray:
    """Eigenvalues of the open-loop plant (E.20) at the mode's operating point (4 states)."""
    consts = dm.hydraulic_constants(params)
    op = mode_operating_point(params, mode, operating, friction)
    plant = dm.paper_e_plant(consts, op)
    return np.linalg.eigvals(plant.A[:4, :4])


def write_figures(params, out_dir: Path, prefix: str, gains='paper_e',
                  operating: str = 'printed', friction: str = 'asymptote') -> list[str]:
    """Write ``<prefix>_pole_zero.png`` (Fig. 4.1/E.3) and ``<prefix>_bode.png`` (Fig. E.4)."""
    gs = _gains(gains)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    consts = dm.hydraulic_constants(params)
    groups = {}
    loops = {}
    for mode in (dm.POSITION, dm.FORCE):
        op = mode_operating_point(params, mode, operating, friction)
        loop = dm.paper_e_closed_loop(consts, op, gs.for_mode(mode))
        rep = mode_report(loop)
        label = dm.mode_name(mode)
        groups[f'{label} closed loop'] = {'poles': rep.poles, 'zeros': rep.zeros}
        groups[f'{label} plant (open loop)'] = {
            'poles': plant_poles(params, mode, operating, friction)}
        loops[f'{label} control'] = loop
    pz = f'{prefix}_pole_zero.png'
    bode = f'{prefix}_bode.png'
    plot_pole_zero(groups, out_dir / pz,
                   title=f'closed-loop poles/zeros vs plant ({gs.name}, {operating} op.)')
    plot_bode(loops, out_dir / bode, title=f'closed loop r -> y ({gs.name}, {operating} op.)')
    return [pz, bode]


def report_lines(reports: dict[int, ModeReport]) -> list[str]:
    """Printable lines of :func:`table_e2_report`."""
    lines = []
    for mode in (dm.POSITION, dm.FORCE):
        lines.extend(reports[mode].lines())
    return lines
