"""The tunnel-diode characteristic ``h(x1)``: the smooth physical characteristic of the
simulated rig (:mod:`diode_circuit.physical_diode`, the "true" diode), the fifth-order
polynomial (2.7) identified from it, the four-cell PWA model of Table B.6, plus the
data-sheet points of Table A.2.

Both models are callables ``h(v) -> i`` (V in, A out, arrays welcome) with ``slope(v)``
(``dh/dv`` in A/V), so the circuit, the identification and the closed loop take either.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources

import numpy as np
import yaml

from pwa_plant.pwa import PiecewiseAffine1D

__all__ = ['DIODE_MODELS', 'DIODE_RANGE', 'Datasheet', 'DiodePolynomial', 'PeakValley',
           'load_datasheet', 'load_kappa', 'load_pwa_diode', 'peak_valley', 'diode_model']

DIODE_RANGE = (0.0, 0.5)   # V: the range the characteristic was identified on (A.4, B.4)


def _load_yaml(name: str) -> dict:
    with resources.files('diode_circuit').joinpath('data', name).open('r') as f:
        return yaml.safe_load(f)


@dataclass(frozen=True)
class DiodePolynomial:
    """``h(v) = kappa1 v + ... + kappa5 v^5`` (2.7); no constant term, so ``h(0) = 0``.

    Parameters
    ----------
    kappa : sequence of 5 floats
        kappa_1 [A/V] ... kappa_5 [A/V^5]. A sequence of six is read as
        ``(kappa_0, ..., kappa_5)`` and refused unless ``kappa_0 == 0`` (the characteristic
        must pass through the origin).
    """

    kappa: tuple[float, ...]

    def __post_init__(self) -> None:
        k = tuple(float(c) for c in self.kappa)
        if len(k) == 6:
            if k[0] != 0.0:
                raise ValueError(f'DiodePolynomial: kappa_0 = {k[0]!r} A; the diode '
                                 'characteristic must pass through the origin (h(0) = 0)')
            k = k[1:]
        if len(k) != 5:
            raise ValueError(f'DiodePolynomial: need kappa_1..kappa_5 (5 values), got {len(k)}')
        for i, c in enumerate(k, start=1):
            if not np.isfinite(c):
                raise ValueError(f'DiodePolynomial: kappa_{i} = {c!r} is not finite')
        object.__setattr__(self, 'kappa', k)
        # numpy.polyval order, highest power first, constant 0
        object.__setattr__(self, '_p', np.array(k[::-1] + (0.0,)))
        object.__setattr__(self, '_dp', np.polyder(np.array(k[::-1] + (0.0,))))

    def __call__(self, v):
        return np.polyval(self._p, v)

    def slope(self, v):
        """``dh/dv`` [A/V]."""
        return np.polyval(self._dp, v)


def load_pwa_diode(printed: bool = False, continuous: bool = False) -> PiecewiseAffine1D:
    """The four-cell PWA characteristic of Table B.6 (``data/diode_pwa_table_b6.yaml``).

    Parameters
    ----------
    printed : bool
        ``False`` (default): with the cell II offset fixed to 0.0048 A (cells meet within
        0.06 mA). ``True``: exactly as printed (d_II = 0.048 A, jumps by 43 mA at W1).
    continuous : bool
        ``True``: the fixed cells with the breaks moved to where neighbouring lines meet
        (``PiecewiseAffine1D.from_cells``: 0.0413, 0.3259, 0.4352 V, within 1 mV of the
        printed W1..W3), so the characteristic is exactly continuous. On the fast circuits
        (reference, V.1) the small jumps of Table B.6 can make the closed-loop flow slide
        along a face, which the exact PWA simulation stops at; this variant cannot.
    """
    d = _load_yaml('diode_pwa_table_b6.yaml')
    offsets = d['printed_offsets'] if printed else d['offsets']
    if continuous:
        if printed:
            raise ValueError('load_pwa_diode: the printed table has no continuous variant '
                             '(cell II offset 0.048 A puts its break beyond W2)')
        return PiecewiseAffine1D.from_cells(tuple(d['slopes']), tuple(offsets),
                                            tuple(d['names']))
    return PiecewiseAffine1D(tuple(d['breaks']), tuple(d['slopes']), tuple(offsets),
                             tuple(d['names']))


def load_kappa(name: str = 'identified') -> DiodePolynomial:
    """The fitted polynomial ``data/diode_kappa.yaml[name]`` (see its provenance)."""
    d = _load_yaml('diode_kappa.yaml')
    if name not in d:
        raise ValueError(f'load_kappa: no polynomial {name!r}; have {sorted(d)}')
    return DiodePolynomial(tuple(d[name]['kappa']))


DIODE_MODELS = ('physical', 'polynomial', 'pwa', 'pwa_continuous')


def diode_model(kind: str = 'polynomial'):
    """``'physical'`` (the smooth fitted characteristic, the rig's truth:
    :func:`diode_circuit.physical_diode.load_physical_diode`), ``'polynomial'`` (the (2.7)
    identified from it, the default full-order model), ``'pwa'`` (Table B.6, d_II fixed) or
    ``'pwa_continuous'`` (:func:`load_pwa_diode` ``continuous``)."""
    if kind == 'physical':
        from .physical_diode import load_physical_diode
        return load_physical_diode()
    if kind == 'polynomial':
        return load_kappa()
    if kind == 'pwa':
        return load_pwa_diode()
    if kind == 'pwa_continuous':
        return load_pwa_diode(continuous=True)
    raise ValueError(f'diode_model: kind must be one of {DIODE_MODELS}, got {kind!r}')


@dataclass(frozen=True)
class Datasheet:
    """Table A.2 / B.2 points, volts and amperes."""

    peak_v: float
    peak_i: float
    valley_v: float
    valley_i: float
    forward_v: float
    forward_i: float


def load_datasheet() -> Datasheet:
    """The 1N3716 data-sheet points (``data/datasheet_1n3716.yaml``, Table A.2 / B.2)."""
    d = _load_yaml('datasheet_1n3716.yaml')
    return Datasheet(d['peak']['v'], d['peak']['i'], d['valley']['v'], d['valley']['i'],
                     d['forward']['v'], d['forward']['i'])


@dataclass(frozen=True)
class PeakValley:
    """Peak (first local maximum) and valley (the following minimum) of a characteristic."""

    peak_v: float    # V
    peak_i: float    # A
    valley_v: float  # V
    valley_i: float  # A


def peak_valley(h, v_range: Sequence[float] = DIODE_RANGE, n: int = 50001) -> PeakValley:
    """Locate peak and valley of ``h`` on a grid over ``v_range``.

    The peak is the first local maximum; the valley is the
    first point after the peak where the current stops falling (the start of cell III for
    the PWA model, whose flat cell III is followed by a small step down at W3).
    """
    v = np.linspace(v_range[0], v_range[1], n)
    i = np.asarray(h(v), float)
    rising = np.diff(i) > 0
    falls = np.flatnonzero(rising[:-1] & ~rising[1:])
    if falls.size == 0:
        raise ValueError('peak_valley: the characteristic has no local maximum in '
                         f'{tuple(v_range)} V (not a tunnel-diode curve)')
    ip = int(falls[0]) + 1
    stops = np.flatnonzero(np.diff(i[ip:]) >= 0)
    if stops.size == 0:
        raise ValueError('peak_valley: the characteristic keeps falling after its peak up to '
                         f'{v_range[1]} V (no valley)')
    iv = ip + int(stops[0])
    return PeakValley(float(v[ip]), float(i[ip]), float(v[iv]), float(i[iv]))
