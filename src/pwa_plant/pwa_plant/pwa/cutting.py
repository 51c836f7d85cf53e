"""Cutting a nonlinear model into a PWA model file.

A user writes the nonlinear model as Python: the affine part of the dynamics and its named
1-D nonlinear characteristics, each a function of one state or input entering the state
derivatives through a column (the form of :mod:`.modelfile`'s grid)::

    x_dot = A x + B u + f + sum_j e_j phi_j(v_j)

:class:`NonlinearModel` holds it (its :meth:`~NonlinearModel.rhs` is the exact nonlinear
vector field, for reference simulations), :func:`cut` replaces every ``phi_j`` by secant
cuts (2.22) over the variable's domain: breakpoints placed automatically for the
characteristic's error bound (:func:`~.linearise.secant_breakpoints`, the fewest cells within
``max_error``) or through given ``points`` (for characteristics that are already piecewise
linear, such as a saturation). :class:`CutReport` gives the achieved worst error of each
characteristic (:func:`~.linearise.error_report` over the domain) and the cell count.

:func:`load_nonlinear` reads a Python file defining ``MODEL = NonlinearModel(...)``.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .linearise import error_report, secant_breakpoints, secant_linearise
from .modelfile import Characteristic, PWAModel, Variable, _as_var
from .piecewise import PiecewiseAffine1D

__all__ = ['Nonlinearity', 'NonlinearModel', 'CutReport', 'cut', 'load_nonlinear']


@dataclass(frozen=True)
class Nonlinearity:
    """A named characteristic ``fn(v)`` of the variable ``of`` entering ``x_dot`` as
    ``enters * fn(v)`` (``enters`` maps state names to coefficients).

    Give ``max_error`` (automatic breakpoints: the fewest secant cells within it over the
    variable's domain) or ``points`` (the secant points, e.g. the corners of a saturation).
    ``through``: values that must be breakpoints with automatic placement (e.g. ``0`` for an
    odd characteristic, so the cells holding an equilibrium at 0 have no offset); the bound
    is met on each interval between them.
    """

    name: str
    of: str
    fn: Callable
    enters: Mapping[str, float]
    max_error: float | None = None
    points: Sequence[float] | None = None
    source: str = ''
    through: Sequence[float] = ()


@dataclass(frozen=True)
class NonlinearModel:
    """``x_dot = A x + B u + f + sum_j e_j fn_j(v_j)`` with names, units and a domain.

    ``states``/``inputs``: names or ``(name, unit)`` pairs; ``domain`` maps every state and
    input to ``(lo, hi)``; ``sources`` the source of each parameter (free text).
    """

    name: str
    states: Sequence
    inputs: Sequence
    A: Sequence
    B: Sequence
    f: Sequence
    nonlinearities: Sequence[Nonlinearity]
    domain: Mapping[str, tuple[float, float]]
    description: str = ''
    sources: Mapping[str, str] = field(default_factory=dict)
    affine_source: str = ''

    @property
    def variables(self) -> list[Variable]:
        return [_as_var(v) for v in list(self.states) + list(self.inputs)]

    def rhs(self, t, x, u) -> np.ndarray:
        """The nonlinear vector field (the signature of ``solve_ivp`` with an input)."""
        x = np.asarray(x, float)
        u = np.atleast_1d(np.asarray(u, float))
        z = np.concatenate([x, u])
        names = [v.name for v in self.variables]
        snames = names[:len(x)]
        B = np.asarray(self.B, float).reshape(len(x), -1)
        out = np.asarray(self.A, float) @ x + (B @ u if B.size else 0.0) \
            + np.asarray(self.f, float)
        for nl in self.nonlinearities:
            v = z[names.index(nl.of)]
            val = float(nl.fn(v))
            for s, e in nl.enters.items():
                out[snames.index(s)] += e * val
        return out


@dataclass(frozen=True)
class CutReport:
    """Per characteristic ``(name, cells, achieved max error, requested bound or None,
    where the worst error is)``; ``n_cells`` of the resulting system."""

    rows: tuple[tuple[str, int, float, float | None, float], ...]
    n_cells: int

    def lines(self) -> list[str]:
        out = [f'{"characteristic":16s} {"cells":>5s} {"max error":>11s} {"bound":>11s}']
        for name, n, err, bound, at in self.rows:
            b = f'{bound:11.3g}' if bound is not None else '  (points)'
            out.append(f'{name:16s} {n:5d} {err:11.3g} {b}   worst at {at:.6g}')
        out.append(f'cells of the system: {self.n_cells}')
        return out


def cut(model: NonlinearModel, max_error: Mapping[str, float] | None = None,
        max_cells: int = 200) -> tuple[PWAModel, CutReport]:
    """Cut every characteristic of ``model`` into secant cells over its variable's domain.

    ``max_error`` overrides the bound of named characteristics. Returns the PWA model (grid
    form, ready for :func:`~.modelfile.save_model`) and the report of achieved errors.
    """
    max_error = dict(max_error or {})
    names = [v.name for v in model.variables]
    unknown = set(max_error) - {nl.name for nl in model.nonlinearities}
    if unknown:
        raise ValueError(f'cut: no characteristic named {sorted(unknown)}; characteristics '
                         f'are {[nl.name for nl in model.nonlinearities]}')
    snames = [_as_var(v).name for v in model.states]
    chars, rows = [], []
    for nl in model.nonlinearities:
        if nl.of not in names:
            raise ValueError(f'cut: characteristic {nl.name!r}: of = {nl.of!r} is not a state '
                             f'or input (one of {names})')
        if nl.of not in model.domain:
            raise ValueError(f'cut: characteristic {nl.name!r}: no domain for {nl.of!r}')
        lo, hi = (float(v) for v in model.domain[nl.of])
        bound = max_error.get(nl.name, nl.max_error)
        fn = _array_fn(nl.fn)
        if nl.name in max_error or nl.points is None:
            if bound is None:
                raise ValueError(f'cut: characteristic {nl.name!r} needs max_error or points')
            knots = [lo] + sorted(float(p) for p in nl.through if lo < p < hi) + [hi]
            pts: list[float] = []
            for a, b in zip(knots, knots[1:]):
                part = secant_breakpoints(fn, a, b, max_error=float(bound),
                                          max_cells=max_cells)
                pts += ([a] if not pts else []) + list(part.breaks) + [b]
            pwa = secant_linearise(fn, pts)
            how = f'secant cuts (2.22), breakpoints for max error {float(bound):.3g}'
            if len(knots) > 2:
                how += f' through {", ".join(f"{k:g}" for k in knots[1:-1])}'
        else:
            bound = None
            pwa = secant_linearise(fn, sorted(float(p) for p in nl.points))
            how = 'secants through the given points'
        pwa = PiecewiseAffine1D(pwa.breaks, pwa.slopes, pwa.offsets,
                                tuple(f'{nl.name}{i}' for i in range(pwa.n_cells)))
        rep = error_report(fn, pwa, lo, hi)
        worst = max(rep, key=lambda r: r.max_error)
        e = np.zeros(len(snames))
        for s, v in nl.enters.items():
            if s not in snames:
                raise ValueError(f'cut: characteristic {nl.name!r}: enters {s!r}, not a state '
                                 f'(one of {snames})')
            e[snames.index(s)] = float(v)
        src = f'{nl.source + "; " if nl.source else ""}{how} on [{lo:.6g}, {hi:.6g}], ' \
              f'achieved {worst.max_error:.3g} (pwa cut)'
        chars.append(Characteristic(nl.name, nl.of, pwa, tuple(e.tolist()), src))
        rows.append((nl.name, pwa.n_cells, float(worst.max_error),
                     None if bound is None else float(bound), float(worst.at)))
    nx = len(snames)
    nu = len(model.inputs)
    affine = {'A': np.asarray(model.A, float).reshape(nx, nx).tolist(),
              'B': np.asarray(model.B, float).reshape(nx, nu).tolist(),
              'f': np.asarray(model.f, float).reshape(nx).tolist()}
    if model.affine_source:
        affine['source'] = model.affine_source
    pm = PWAModel.from_grid(model.name, model.states, model.inputs, affine, chars,
                            model.domain, description=model.description,
                            sources=dict(model.sources))
    return pm, CutReport(tuple(rows), len(pm.system.cells))


def _array_fn(fn: Callable) -> Callable:
    def g(v):
        try:
            out = np.asarray(fn(v), dtype=float)
            if out.shape == np.shape(v):
                return out
        except (TypeError, ValueError):
            pass
        return np.vectorize(lambda s: float(fn(s)))(v)
    return g


def load_nonlinear(path) -> NonlinearModel:
    """The ``MODEL`` (a :class:`NonlinearModel`) defined by the Python file ``path``."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f'{path}: no such file')
    spec = importlib.util.spec_from_file_location(f'_pwa_model_{path.stem}', path)
    mod = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(mod)
    except Exception as exc:   # the user's file: report, do not hide
        raise ValueError(f'{path}: importing it failed: {type(exc).__name__}: {exc}') from None
    model = getattr(mod, 'MODEL', None)
    if not isinstance(model, NonlinearModel):
        raise ValueError(f'{path}: defines no MODEL = NonlinearModel(...) '
                         '(see pwa_plant.pwa.cutting)')
    return model
