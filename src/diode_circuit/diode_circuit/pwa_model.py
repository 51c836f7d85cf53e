"""The PWA model of B.7: the circuit with the four-cell diode of Table B.6 as a
``pwa_plant.pwa.PWASystem``, open loop and closed loop.

Open loop (the plant for the sampled loop and the rig node), ``x = (x1, x2)``, ``u``::

    x_dot = [[-k_n/C, 1/C], [-1/L, -R/L]] x + [0, 1/L] u + [-d_n/C, 0]

Closed loop (B.13)-(B.18), ``x = (x1, x2, x3)``, with the constant reference moved into the
affine term as PWLTool required (B.8): ``x_dot = A_n x + f_n`` with
``f_n = (-d_n/C, 0, -r)`` (the ``b r`` of (B.16) folded in), no input. The cells are the
slabs of (B.21)-(B.26) along ``x1`` (``pwa_plant.pwa.slab_cells``).

:func:`equilibrium_analysis` is what is decidable without a Lyapunov search: the closed
loop's equilibrium for ``r`` lies at ``x1 = r``, in exactly one cell, whose eigenvalues
decide its local stability; all-cells-unstable (``k_i < 0``) leaves no stable equilibrium.
:func:`lyapunov_certificate` goes further with the piecewise-quadratic Lyapunov SDP of
issue 6 (``pwa_controller.design.lmi.pwq_lyapunov``, (1.27)-(1.29), the project's generic SDP
tool) on the loop shifted to its equilibrium, over the operating box :data:`DIODE_DOMAIN`.
This module is the project's only implementation of the diode loop (B.13)-(B.18);
:func:`lmi_cases` are its known answers, run by the ``lmi-pwa`` reproduce entry and by
``python -m diode_circuit.pwa_model --lmi``.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from pwa_plant.pwa import PiecewiseAffine1D
from pwa_plant.pwa.simulate import PWAStepper
from pwa_plant.pwa.system import Cell, PWASystem, shift_to_equilibrium, slab_cells

from .circuit import CircuitParams
from .closed_loop import TABLE_B5, LoopGains, check_reference
from .diode import load_pwa_diode

__all__ = ['DIODE_DOMAIN', 'LMI_CASES', 'CellEquilibrium', 'PWAPlant', 'closed_loop_matrices',
           'diode_pwa_circuit', 'diode_pwa_system', 'equilibrium_analysis', 'lmi_cases',
           'lyapunov_certificate', 'main', 'shift_to_equilibrium']

# Boxes over [x; u] for the partition checks of pwa_plant (cells I and IV are unbounded).
_OPEN_DOMAIN = ((-1.0, 2.0), (-0.1, 0.1), (-50.0, 50.0))      # V, A, V
_CLOSED_DOMAIN = ((-1.0, 2.0), (-0.1, 0.1), (-0.01, 0.01))    # V, A, V s

# The operating box the Lyapunov certificates of the closed loop cover (absolute coordinates
# x = (x1, x2, x3)). Project's choice: the Table B.6 cells were identified on 0..0.5 V (B.4),
# the simulated loops of B.6 stay within these voltages, currents of a few mA and small |x3|.
# The SDP bounds every cell by this box (bound_domain): cells I and IV are unbounded, and an
# unbounded one-sided cell relaxes nothing in the S-procedure, so without the box no
# certificate exists for any reference; with it the result is local to the box.
DIODE_DOMAIN = ((-0.1, 0.7),     # x1 [V]
                (-0.05, 0.05),   # x2 [A], |x2| <= 50 mA
                (-0.05, 0.05))   # x3 [V s]


def _diode(diode: PiecewiseAffine1D | None) -> PiecewiseAffine1D:
    d = load_pwa_diode() if diode is None else diode
    if not isinstance(d, PiecewiseAffine1D):
        raise ValueError(f'diode must be a PiecewiseAffine1D (Table B.6), got '
                         f'{type(d).__name__}')
    return d


def diode_pwa_circuit(circuit: CircuitParams, diode: PiecewiseAffine1D | None = None
                      ) -> PWASystem:
    """Open-loop PWA circuit: states ``(x1, x2)``, input ``u`` [V], one cell per diode cell."""
    d = _diode(diode)
    p = circuit
    Gs = slab_cells(d.breaks, 0, 3)
    cells = [Cell(name, G, [[-k / p.C, 1.0 / p.C], [-1.0 / p.L, -p.R / p.L]],
                  [0.0, 1.0 / p.L], [-dd / p.C, 0.0])
             for name, G, k, dd in zip(d.names, Gs, d.slopes, d.offsets)]
    return PWASystem(cells, 2, 1, domain=_OPEN_DOMAIN)


def closed_loop_matrices(circuit: CircuitParams, k: float, d: float, reference: float,
                         gains: LoopGains = TABLE_B5) -> tuple[np.ndarray, np.ndarray]:
    """``A`` of (B.15) and ``f = (-d/C, 0, -r)`` of (B.16), (B.18) for one diode cell."""
    p, g = circuit, gains
    A = np.array([[-k / p.C, 1.0 / p.C, 0.0],
                  [-(1.0 + g.k1) / p.L, -(p.R + g.k2) / p.L, -g.ki / p.L],
                  [1.0, 0.0, 0.0]])
    f = np.array([-d / p.C, 0.0, -reference])
    return A, f


def diode_pwa_system(circuit: CircuitParams, reference: float, gains: LoopGains = TABLE_B5,
                     diode: PiecewiseAffine1D | None = None) -> PWASystem:
    """Closed loop (B.13)-(B.18) with the constant reference in the affine term (B.8).

    Parameters
    ----------
    circuit : CircuitParams
        V.3 in the thesis (Table B.5).
    reference : float
        Constant reference ``r`` [V], within the diode range 0..0.5 V.
    gains : LoopGains
        ``k1, k2, ki`` of (B.9); Table B.5 by default.
    diode : PiecewiseAffine1D, optional
        The cells; Table B.6 with the cell II offset fixed by default.

    Returns
    -------
    PWASystem
        ``n_x = 3`` (x1 [V], x2 [A], x3 [V s]), ``n_u = 0``, cells I..IV as (B.21)-(B.26),
        with a domain box for the partition and continuity checks.
    """
    r = check_reference(reference)
    d = _diode(diode)
    Gs = slab_cells(d.breaks, 0, 3)
    cells = []
    for name, G, k, dd in zip(d.names, Gs, d.slopes, d.offsets):
        A, f = closed_loop_matrices(circuit, k, dd, r, gains)
        cells.append(Cell(name, G, A, None, f))
    return PWASystem(cells, 3, 0, domain=_CLOSED_DOMAIN)


class PWAPlant:
    """The open-loop PWA circuit as a sampled plant (``step(u, dt)``, ``state``), exact per
    cell (``pwa_plant.pwa.simulate.PWAStepper``); drop-in for ``CircuitPlant``."""

    def __init__(self, circuit: CircuitParams, diode: PiecewiseAffine1D | None = None,
                 x0=(0.0, 0.0)):
        self.circuit = circuit
        self.system = diode_pwa_circuit(circuit, diode)
        # fastest growth of any cell (cell II's negative resistance): exp(rate * dt) must
        # stay representable for the exact step
        self.max_growth = max(float(np.max(np.linalg.eigvals(c.A).real))
                              for c in self.system.cells)
        self.reset(x0)

    def reset(self, x0=(0.0, 0.0)) -> None:
        self._st = PWAStepper(self.system, np.asarray(x0, float))
        self.t = 0.0

    @property
    def state(self) -> np.ndarray:
        return self._st.x

    def step(self, u: float, dt: float) -> np.ndarray:
        if not np.isfinite(u):
            raise ValueError(f'PWAPlant.step: input u = {u!r} V is not finite')
        if self.max_growth * dt > 300.0:
            raise ValueError(
                f'PWAPlant.step: circuit {self.circuit.name or "(unnamed)"} has a cell growing '
                f'like exp({self.max_growth:.3g} t); an exact step of dt = {dt:g} s overflows. '
                'Use a slower circuit (V.2, V.3) or the polynomial model for the nanosecond '
                'circuits')
        x = self._st.step(np.array([u]), dt)
        if self._st.outcome != 'ok':
            raise RuntimeError(f'PWAPlant.step: {self._st.message}')
        self.t += dt
        return x


@dataclass(frozen=True)
class CellEquilibrium:
    """The closed loop's equilibrium for ``r`` and the cell that holds it."""

    cell: str
    x: tuple[float, float, float]   # (x1, x2, x3) [V, A, V s]
    eigenvalues: tuple[complex, ...]
    stable: bool                    # all eigenvalues in the open left half-plane
    unstable_everywhere: bool       # no cell has a Hurwitz A (k_i < 0: B.8, Fig. B.20)


def equilibrium_analysis(system: PWASystem) -> CellEquilibrium:
    """Equilibrium of a closed-loop :func:`diode_pwa_system` and its local stability.

    In each cell ``A x + f = 0`` is solved; the one solution lying in its own cell is the
    equilibrium (``x1 = r``). Local asymptotic stability follows from that cell's
    eigenvalues when the equilibrium is interior to the cell.
    """
    found = []
    hurwitz = []
    for q, c in enumerate(system.cells):
        ev = np.linalg.eigvals(c.A)
        hurwitz.append(bool(np.all(ev.real < 0)))
        x = np.linalg.solve(c.A, -c.f)
        if c.contains(x, np.zeros(0), tol=1e-12):
            found.append((q, x, ev))
    if not found:
        raise ValueError('equilibrium_analysis: no cell holds its own equilibrium')
    q, x, ev = found[0]
    return CellEquilibrium(system.names[q], tuple(float(v) for v in x),
                           tuple(complex(e) for e in ev), bool(np.all(ev.real < 0)),
                           not any(hurwitz))


def lyapunov_certificate(circuit: CircuitParams, reference: float,
                         gains: LoopGains = TABLE_B5, diode: PiecewiseAffine1D | None = None,
                         domain=DIODE_DOMAIN, expected: bool | None = None):
    """Piecewise-quadratic Lyapunov search (issue 6) for the closed loop at ``reference``.

    Builds :func:`diode_pwa_system`, shifts it to its equilibrium (:func:`equilibrium_analysis`)
    and runs ``pwa_controller.design.lmi.pwq_lyapunov`` with the cells bounded by the
    operating box ``domain`` (default :data:`DIODE_DOMAIN`; ``bound_domain=True``: a local
    certificate over the operating range).

    Parameters
    ----------
    circuit, reference, gains, diode
        As :func:`diode_pwa_system`.
    domain : sequence of three (lo, hi)
        The operating box in absolute coordinates (V, A, V s); it must hold the equilibrium.
    expected : bool, optional
        The known answer, stored in the result (``LMIResult.expected_ok``).

    Returns
    -------
    (LMIResult, CellEquilibrium)
        ``result.status`` is ``'feasible'`` (certified exponentially stable on the box),
        ``'infeasible'`` (no such function exists) or ``'inconclusive'``.

    Raises
    ------
    ValueError
        A malformed ``domain`` or one that does not hold the equilibrium (named), besides
        the errors of :func:`diode_pwa_system`.
    """
    from pwa_controller.design.lmi import pwq_lyapunov

    system = diode_pwa_system(circuit, reference, gains, diode)
    eq = equilibrium_analysis(system)
    dom = np.asarray(domain, float)
    if dom.shape != (3, 2) or not np.all(dom[:, 0] < dom[:, 1]):
        raise ValueError(f'lyapunov_certificate: domain must be three (lo, hi) pairs with '
                         f'lo < hi (x1 [V], x2 [A], x3 [V s]), got {np.asarray(domain).tolist()}')
    x = np.asarray(eq.x)
    if not np.all((dom[:, 0] < x) & (x < dom[:, 1])):
        raise ValueError(f'lyapunov_certificate: the equilibrium {x.tolist()} (cell {eq.cell}) '
                         f'lies outside the domain {dom.tolist()}')
    shifted = shift_to_equilibrium(system, eq.x, dom)
    return pwq_lyapunov(shifted, bound_domain=True, expected=expected), eq


# (reference [V], k_i, expected feasible): B.6.2 converges at 0.025 and 0.5 V and cycles at
# 0.2 V (Figs. B.10-B.12, B.17-B.19); k_i < 0 diverges (B.8, Fig. B.20)
LMI_CASES = ((0.025, TABLE_B5.ki, True), (0.2, TABLE_B5.ki, False), (0.5, TABLE_B5.ki, True),
             (0.2, -TABLE_B5.ki, False))


def lmi_cases(circuit: CircuitParams | None = None, diode: PiecewiseAffine1D | None = None):
    """The diode loop's Lyapunov SDPs with known answers (Table B.5 gains, circuit V.3).

    Returns
    -------
    dict
        ``{name: (LMIResult, CellEquilibrium)}`` for r = 0.025, 0.2, 0.5 V and, at 0.2 V,
        ``k_i = -30000``; each ``LMIResult.expected`` set (feasible, infeasible, feasible,
        infeasible).
    """
    from dataclasses import replace

    from .circuit import load_circuit

    p = load_circuit() if circuit is None else circuit
    out = {}
    for r, ki, exp in LMI_CASES:
        g = replace(TABLE_B5, ki=ki)
        res, eq = lyapunov_certificate(p, r, g, diode, expected=exp)
        label = f'diode loop r = {r} V' + ('' if ki == TABLE_B5.ki else f', k_i = {ki:g}')
        out[f'{label} (equilibrium in cell {eq.cell})'] = (res, eq)
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m diode_circuit.pwa_model --lmi``: the diode loop's Lyapunov SDPs."""
    import argparse

    ap = argparse.ArgumentParser(prog='python -m diode_circuit.pwa_model',
                                 description='PWA model of the tunnel-diode loop (B.13)-(B.18)')
    ap.add_argument('--lmi', action='store_true',
                    help='piecewise-quadratic Lyapunov SDPs (1.27)-(1.29) on the closed loop '
                         f'at 0.025 / 0.2 / 0.5 V and k_i < 0, cells bounded by {DIODE_DOMAIN}')
    ap.add_argument('--circuit', default='V.3', help='circuit of Table B.1 (default V.3)')
    args = ap.parse_args(argv)
    if not args.lmi:
        ap.print_help()
        return 0
    from .circuit import load_circuit

    try:
        cases = lmi_cases(load_circuit(args.circuit))
    except ValueError as exc:
        print(f'diode_circuit.pwa_model: error: {exc}', file=sys.stderr)
        return 2
    ok = True
    for name, (res, _) in cases.items():
        print(f'{name}: {res.summary()}')
        ok = ok and res.expected_ok
    return 0 if ok else 1


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
