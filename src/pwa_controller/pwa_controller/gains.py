"""Gain sets of the hybrid position/force controller (E.22) and (D.6).

The controller acts on the extended state ``x_e = (x, x_dot, P_L, F_L, e)`` with the gain
vector ``k(h) = (K1, K2, K3, K4, Ki)``, one vector per mode ``h`` (-1 position, +1 force).
The presets ship in ``data/gains.yaml`` with their source:

``'paper_e'``
    Table E.2 with feed-forward ``FF = K1`` (position) and ``FF = K4`` (force), (E.22).
``'paper_d'``
    Table D.1 without feed-forward (D.6).

Everything is checked when the object is built: a gain vector of the wrong length, a
non-finite gain or an unknown mode raises ``ValueError`` naming the offending entry.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from importlib import resources

import yaml

__all__ = ['GAIN_PRESETS', 'GainSet', 'ModeGains', 'POSITION', 'FORCE', 'load_gain_presets']

#: Mode values (ARCHITECTURE.md, Paper E, E.3.1).
POSITION = -1
FORCE = 1

_GAIN_NAMES = ('K1', 'K2', 'K3', 'K4')


def _finite(name: str, value: object) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a number, got {value!r}') from None
    if not math.isfinite(v):
        raise ValueError(f'{name} must be finite, got {v}')
    return v


@dataclass(frozen=True)
class ModeGains:
    """The gains of one control mode.

    Parameters
    ----------
    k : sequence of 4 float
        State-feedback gains ``(K1, K2, K3, K4)`` on ``(x [m], x_dot [m/s], P_L [Pa],
        F_L [N])``; the valve command is normalised, so K1 is in 1/m, K2 in s/m, K3 in 1/Pa,
        K4 in 1/N.
    ki : float
        Integrator gain on ``e`` (``e_dot = y - r``): 1/(m s) in position, 1/(N s) in force.
    ff : float
        Feed-forward gain on the reference (1/m or 1/N); 0 for Paper D.
    """

    k: tuple[float, ...]
    ki: float
    ff: float = 0.0

    def __post_init__(self) -> None:
        try:
            k = tuple(self.k)
        except TypeError:
            raise ValueError(f'ModeGains: k must be a sequence of 4 gains (K1..K4), '
                             f'got {self.k!r}') from None
        if len(k) != 4:
            raise ValueError(f'ModeGains: k must have 4 gains (K1, K2, K3, K4), got {len(k)}')
        k = tuple(_finite(f'ModeGains: {_GAIN_NAMES[i]}', v) for i, v in enumerate(k))
        object.__setattr__(self, 'k', k)
        object.__setattr__(self, 'ki', _finite('ModeGains: Ki', self.ki))
        object.__setattr__(self, 'ff', _finite('ModeGains: FF', self.ff))

    @property
    def vector(self) -> tuple[float, float, float, float, float]:
        """``(K1, K2, K3, K4, Ki)``, the thesis' gain vector."""
        return (*self.k, self.ki)  # type: ignore[return-value]

    @classmethod
    def from_vector(cls, vector: Sequence[float], ff: float = 0.0) -> ModeGains:
        """Build from the thesis' 5-vector ``(K1, K2, K3, K4, Ki)``."""
        v = tuple(vector)
        if len(v) != 5:
            raise ValueError(f'ModeGains.from_vector: need 5 gains (K1, K2, K3, K4, Ki), '
                             f'got {len(v)}')
        return cls(k=v[:4], ki=v[4], ff=ff)


@dataclass(frozen=True)
class GainSet:
    """Position and force gains of the hybrid controller, with their source.

    Parameters
    ----------
    position, force : ModeGains
        Gains for ``h = -1`` and ``h = +1``.
    name : str
        Preset name (``'paper_e'``...).
    source : str
        Where the numbers come from (table of the thesis or the script that derived them).
    """

    position: ModeGains
    force: ModeGains
    name: str = 'custom'
    source: str = ''

    def __post_init__(self) -> None:
        for label in ('position', 'force'):
            if not isinstance(getattr(self, label), ModeGains):
                raise ValueError(f'GainSet.{label} must be a ModeGains, '
                                 f'got {type(getattr(self, label)).__name__}')

    def for_mode(self, mode: int) -> ModeGains:
        """Gains of mode ``-1`` (position) or ``+1`` (force)."""
        if mode == POSITION:
            return self.position
        if mode == FORCE:
            return self.force
        raise ValueError(f'mode must be -1 (position) or +1 (force), got {mode!r}')

    @property
    def has_feed_forward(self) -> bool:
        return self.position.ff != 0.0 or self.force.ff != 0.0

    def without_feed_forward(self) -> GainSet:
        """The same gains with ``FF = 0`` in both modes (the Paper D structure)."""
        return replace(self, position=replace(self.position, ff=0.0),
                       force=replace(self.force, ff=0.0),
                       name=f'{self.name}_no_ff', source=f'{self.source}; FF removed')

    def with_paper_e_feed_forward(self) -> GainSet:
        """``FF = K1`` in position and ``FF = K4`` in force, as (E.22) prescribes."""
        return replace(self, position=replace(self.position, ff=self.position.k[0]),
                       force=replace(self.force, ff=self.force.k[3]),
                       name=f'{self.name}_ff', source=f'{self.source}; FF = K1 / K4')

    @classmethod
    def from_mapping(cls, name: str, data: Mapping) -> GainSet:
        """Build from a YAML-style mapping (see ``data/gains.yaml``)."""
        modes = {}
        for label in ('position', 'force'):
            if label not in data:
                raise ValueError(f'gain set {name!r}: missing {label!r} gains')
            g = data[label]
            missing = [n for n in (*_GAIN_NAMES, 'Ki') if n not in g]
            if missing:
                raise ValueError(f'gain set {name!r}: {label} gains miss {missing}')
            extra = sorted(set(g) - {*_GAIN_NAMES, 'Ki'})
            if extra:
                raise ValueError(f'gain set {name!r}: unknown {label} gains {extra}')
            modes[label] = ModeGains(k=tuple(g[n] for n in _GAIN_NAMES), ki=g['Ki'])
        ff = data.get('feed_forward', False)
        if not isinstance(ff, bool):
            raise ValueError(f'gain set {name!r}: feed_forward must be true/false, got {ff!r}')
        gs = cls(modes['position'], modes['force'], name=name,
                 source=str(data.get('source', '')))
        if ff:
            gs = replace(gs.with_paper_e_feed_forward(), name=name, source=gs.source)
        return gs


def load_gain_presets() -> dict[str, GainSet]:
    """Read ``pwa_controller/data/gains.yaml`` into named :class:`GainSet` objects."""
    text = resources.files('pwa_controller').joinpath('data/gains.yaml').read_text()
    data = yaml.safe_load(text)
    return {name: GainSet.from_mapping(name, entry) for name, entry in data.items()}


#: Named gain presets: ``'paper_e'`` (Table E.2, FF) and ``'paper_d'`` (Table D.1, no FF).
GAIN_PRESETS: dict[str, GainSet] = load_gain_presets()
