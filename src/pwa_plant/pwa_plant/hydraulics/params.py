"""Parameters of the hydraulic rig (Tables C.2-C.5, C.3, E.3.5, (D.14)) and their loading.

One YAML file per model set in ``pwa_plant/data/hydraulics_<name>.yaml``; every value there
carries its unit and its source. :func:`load_params` reads one and returns a validated,
frozen :class:`HydraulicParams`; a value that makes no physical sense is refused with a
``ValueError`` naming the parameter (and the file).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from pwa_plant.pwa import PiecewiseAffine1D

from .friction import TABLE_C5_NAMES, StribeckParams

__all__ = ['DT', 'DeadZone', 'HydraulicParams', 'load_params', 'PARAM_SETS']

DT = 5e-4   # s, the rig's 2 kHz sampling (C.5, C.6)

PARAM_SETS = ('paper_c', 'paper_d', 'paper_e')

TABLE_C4_NAMES = ('I', 'II', 'III', 'IV', 'V')


#: The dead-zone/saturation/creep map of :class:`DeadZone` (Table C.4) as Python statements,
#: its one definition: ``{nu}`` the spool position, ``{z}`` the opening assigned, ``{a}`` a
#: scratch name; the parameters by name (:meth:`DeadZone.source` fills them in).
DEADZONE_SOURCE = """\
{a} = {nu} if {nu} >= 0.0 else -{nu}
if {a} <= {creep_break}:
    {z} = {k_creep} * {nu}
elif {a} < {saturation_break}:
    {z} = {nu} - {beta} if {nu} > 0.0 else {nu} + {beta}
else:
    {z} = {alpha} if {nu} > 0.0 else -{alpha}
"""
_DEADZONE_CONSTANTS = ('beta', 'alpha', 'k_creep', 'creep_break', 'saturation_break')


@dataclass(frozen=True)
class DeadZone:
    """The valve's dead-zone and saturation (C.2) with the creep of C.6.2 (Table C.4).

    ``z = k_creep * nu`` inside the dead band, ``z = nu - beta sign(nu)`` outside it,
    ``z = alpha sign(nu)`` beyond ``alpha + beta``. These are exactly the five lines of
    Table C.4; the breaks are placed where neighbouring lines meet (``+-beta/(1 - k_creep)``,
    ``+-(alpha + beta)``). Table C.4 read with breaks at ``+-beta`` jumps by
    ``k_creep * beta = 0.004`` there (PARAMETERS.md); meeting points keep every printed
    slope and offset and make the map continuous, at the price of a dead band 4 % wider
    (0.1042 instead of 0.1). The full-order, reduced and PWA models and the controller's
    compensator (E.23) all use this one map.

    Attributes
    ----------
    beta : float
        Dead-band half width [1 = full opening], Table C.4 (0.1).
    alpha : float
        Saturation of the opening [1], Table C.4 (1).
    k_creep : float
        Slope inside the dead band [1], Table C.4 cell III (0.04); 0 gives (C.2) exactly.
    """

    beta: float = 0.1      # 1
    alpha: float = 1.0     # 1
    k_creep: float = 0.04  # 1

    def __post_init__(self) -> None:
        for name in ('beta', 'alpha', 'k_creep'):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f'DeadZone: {name} is not finite')
        if not 0.0 <= self.beta < 1.0:
            raise ValueError(f'DeadZone: beta must be in [0, 1), got {self.beta}')
        if self.alpha <= 0.0:
            raise ValueError(f'DeadZone: alpha must be > 0, got {self.alpha}')
        if not 0.0 <= self.k_creep < 1.0:
            raise ValueError(f'DeadZone: k_creep must be in [0, 1), got {self.k_creep}')
        if self.creep_break >= self.alpha + self.beta:
            raise ValueError('DeadZone: thresholds out of order: creep break '
                             f'{self.creep_break} >= saturation break {self.alpha + self.beta}')

    @property
    def creep_break(self) -> float:
        """Where the creep line meets ``nu - beta``: ``beta / (1 - k_creep)`` [1]."""
        return self.beta / (1.0 - self.k_creep)

    @property
    def saturation_break(self) -> float:
        """``alpha + beta`` [1]."""
        return self.alpha + self.beta

    @property
    def linearised(self) -> PiecewiseAffine1D:
        """Table C.4 as a :class:`PiecewiseAffine1D` (cells I-V, breaks at the meeting points)."""
        return PiecewiseAffine1D.from_cells(
            (0.0, 1.0, self.k_creep, 1.0, 0.0),
            (-self.alpha, self.beta, 0.0, -self.beta, self.alpha), TABLE_C4_NAMES)

    @staticmethod
    def source(nu: str, z: str, a: str = 'a', **names: str) -> str:
        """The map as Python statements assigning ``z`` from ``nu`` (both names; ``a`` a
        scratch name), formatted from :data:`DEADZONE_SOURCE`: the one definition, which
        :meth:`__call__` is compiled from and the rig kernels inline
        (:mod:`~pwa_plant.hydraulics.kernels`). ``names`` gives the expressions of
        ``beta, alpha, k_creep, creep_break, saturation_break`` (default ``self.<name>``)."""
        fill = {k: names.get(k, f'self.{k}') for k in _DEADZONE_CONSTANTS}
        return DEADZONE_SOURCE.format(nu=nu, z=z, a=a, **fill)


def _compile_deadzone_call():
    """``DeadZone.__call__(self, nu) -> z`` from :data:`DEADZONE_SOURCE` (the properties
    ``creep_break``, ``saturation_break`` give the same floats as the kernels' bound ones)."""
    src = DeadZone.source('nu', 'z')
    body = ''.join('    ' + line + '\n' for line in src.splitlines())
    ns: dict = {}
    exec(compile(f'def __call__(self, nu: float) -> float:\n{body}    return z\n',
                 '<DeadZone.__call__>', 'exec'), ns)
    call = ns['__call__']
    call.__doc__ = 'Orifice opening ``z`` for spool position ``nu`` (scalar, fast).'
    call.__qualname__ = 'DeadZone.__call__'
    return call


DeadZone.__call__ = _compile_deadzone_call()


def _positive(obj: Any, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f'HydraulicParams: {name} must be a finite number > 0, got {v!r}')


def _nonneg(obj: Any, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise ValueError(f'HydraulicParams: {name} must be a finite number >= 0, got {v!r}')


@dataclass(frozen=True)
class HydraulicParams:
    """Everything the rig models and the controller design need, SI units.

    Build it with :func:`load_params`; change a value with ``dataclasses.replace`` (the
    result is validated again). ``sources`` maps each YAML key to its source.
    """

    name: str
    # piston and mass (Table C.3, E.3.5)
    m: float                 # kg, moving mass
    A_A: float               # m^2, piston (cap) side area
    A_B: float               # m^2, rod side (annulus) area
    A_bar: float             # m^2, averaged area 0.5 (A_A + A_B) used by (C.14)/(E.14)
    K: float                 # m^3/(s sqrt(Pa)), valve flow coefficient (C.7)
    E: float                 # Pa, bulk modulus
    V_A: float               # m^3, line volume valve -> A
    V_B: float               # m^3, line volume valve -> B
    C_L: float               # m^3/(s Pa), internal leakage
    P_S: float               # Pa, supply pressure
    P_T: float               # Pa, tank pressure
    stroke: float            # m, cylinder stroke l
    # servo valve (Table C.2)
    valve_openings: tuple[float, ...]    # 1, |u| at which omega0 was identified
    valve_omega0: tuple[float, ...]      # rad/s
    valve_zeta: float                    # 1
    valve_envelope_hold: float           # s, how long the opening envelope holds a peak
    valve_envelope_tau: float            # s, its decay afterwards
    deadzone: DeadZone
    # friction (C.11) and its linearisation (Table C.5, fixed)
    stribeck: StribeckParams
    stribeck_k_w: tuple[float, ...]      # N s/m, Table C.5 slopes (cells I-VII)
    stribeck_d_w: tuple[float, ...]      # N, Table C.5 offsets
    # numerics
    dp_reg: float            # Pa, orifice square-root regularisation
    # environments
    x_s: float               # m, hard-stop position (D.4)
    c_stop: float            # N/m, hard-stop stiffness (D.14)
    c_end: float             # N/m, the cylinder's own end stops at 0 and stroke
    # antagonist cylinder (E.4.2); values the thesis does not print are marked in the YAML
    m_left: float            # kg
    A_C: float               # m^2, left cylinder cap side (pushes against extension)
    A_D: float               # m^2, left cylinder rod side
    V_C: float               # m^3
    V_D: float               # m^3
    K_bdcv: float            # m^3/(s sqrt(Pa)), BDCV fully open
    bdcv_opening: float      # 1, BDCV feed-forward opening (E.4.2): K_bdcv times this
    prv_low: float           # Pa
    prv_high: float          # Pa
    prv_period: float        # s
    prv_width: float         # 1, fraction of the period at high
    prv_tau: float           # s, PRV pressure lag
    # Paper E linearisation (E.3.5) for the controller design
    omega_position: float    # sqrt(Pa), Omega of (E.28) in position control
    k_s_position: float      # N s/m
    d_s_position: float      # N
    omega_force: float       # sqrt(Pa)
    k_s_force: float         # N s/m
    d_s_force: float         # N
    # range checks
    p_min_report: float      # Pa, a pressure below -p_min_report is reported
    x_tol_report: float      # m, a position beyond the stroke by more is reported
    sources: dict[str, str] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        _positive(self, 'm', 'A_A', 'A_B', 'A_bar', 'K', 'E', 'V_A', 'V_B', 'P_S', 'stroke',
                  'valve_zeta', 'valve_envelope_hold', 'valve_envelope_tau', 'dp_reg', 'x_s',
                  'c_stop', 'c_end',
                  'm_left', 'A_C', 'A_D', 'V_C', 'V_D', 'K_bdcv', 'prv_high', 'prv_period',
                  'prv_tau', 'omega_position', 'omega_force', 'p_min_report', 'x_tol_report')
        _nonneg(self, 'C_L', 'P_T', 'prv_low', 'k_s_position', 'd_s_position', 'k_s_force',
                'd_s_force')
        if self.P_T >= self.P_S:
            raise ValueError(f'HydraulicParams: P_T ({self.P_T}) must be below P_S ({self.P_S})')
        if self.A_B >= self.A_A:
            raise ValueError(f'HydraulicParams: A_B ({self.A_B}) must be smaller than A_A '
                             f'({self.A_A}) for a single-rod cylinder')
        if not 0 < self.x_s < self.stroke:
            raise ValueError(f'HydraulicParams: x_s ({self.x_s}) must lie inside the stroke '
                             f'(0, {self.stroke})')
        if not 0 < self.bdcv_opening <= 1:
            raise ValueError(f'HydraulicParams: bdcv_opening must be in (0, 1], got '
                             f'{self.bdcv_opening}')
        if not 0 < self.prv_width < 1:
            raise ValueError(f'HydraulicParams: prv_width must be in (0, 1), got {self.prv_width}')
        if self.prv_low >= self.prv_high:
            raise ValueError(f'HydraulicParams: prv_low ({self.prv_low}) must be below '
                             f'prv_high ({self.prv_high})')
        if self.prv_high > self.P_S:
            raise ValueError(f'HydraulicParams: prv_high ({self.prv_high}) exceeds P_S')
        op, om = tuple(self.valve_openings), tuple(self.valve_omega0)
        object.__setattr__(self, 'valve_openings', tuple(float(v) for v in op))
        object.__setattr__(self, 'valve_omega0', tuple(float(v) for v in om))
        if len(op) != len(om) or not op:
            raise ValueError('HydraulicParams: valve_openings and valve_omega0 need the same, '
                             'non-zero length')
        for i, v in enumerate(op):
            if not 0 < v <= 1:
                raise ValueError(f'HydraulicParams: valve_openings[{i}] = {v} not in (0, 1]')
            if i and not op[i - 1] < v:
                raise ValueError('HydraulicParams: valve_openings out of order at index '
                                 f'{i} ({op[i - 1]} >= {v})')
        for i, w in enumerate(om):
            if not (math.isfinite(w) and w > 0):
                raise ValueError(f'HydraulicParams: valve_omega0[{i}] must be > 0, got {w}')
        if not isinstance(self.deadzone, DeadZone):
            raise ValueError('HydraulicParams: deadzone must be a DeadZone')
        if not isinstance(self.stribeck, StribeckParams):
            raise ValueError('HydraulicParams: stribeck must be a StribeckParams')
        kw = tuple(float(v) for v in self.stribeck_k_w)
        dw = tuple(float(v) for v in self.stribeck_d_w)
        object.__setattr__(self, 'stribeck_k_w', kw)
        object.__setattr__(self, 'stribeck_d_w', dw)
        if len(kw) != 7 or len(dw) != 7:
            raise ValueError('HydraulicParams: stribeck_k_w and stribeck_d_w need 7 cells '
                             f'(Table C.5), got {len(kw)} and {len(dw)}')
        try:
            lin = PiecewiseAffine1D.from_cells(kw, dw, TABLE_C5_NAMES)
        except ValueError as exc:
            raise ValueError(f'HydraulicParams: stribeck_k_w/stribeck_d_w: {exc}') from None
        object.__setattr__(self, '_stribeck_linearised', lin)

    # derived quantities -------------------------------------------------------------------
    @property
    def V_t(self) -> float:
        """Total line volume ``V_A + V_B`` [m^3] of (C.14)."""
        return self.V_A + self.V_B

    @property
    def stribeck_linearised(self) -> PiecewiseAffine1D:
        """Table C.5 (cell IV slope fixed) as a :class:`PiecewiseAffine1D` [N over m/s]."""
        return self._stribeck_linearised   # type: ignore[attr-defined]

    @property
    def hydraulic_frequency(self) -> float:
        """``sqrt(4 E A_bar^2 / (V_t m))`` [rad/s]: the oil-spring/mass resonance."""
        return math.sqrt(4.0 * self.E * self.A_bar ** 2 / (self.V_t * self.m))

    def omega0(self, opening: float) -> float:
        """Valve natural frequency [rad/s] at opening ``|u|``: Table C.2, linear in between,
        held constant outside the identified openings."""
        op, om = self.valve_openings, self.valve_omega0
        a = abs(opening)
        if a <= op[0]:
            return om[0]
        for i in range(1, len(op)):
            if a <= op[i]:
                s = (a - op[i - 1]) / (op[i] - op[i - 1])
                return om[i - 1] + s * (om[i] - om[i - 1])
        return om[-1]

    def replace(self, **changes: Any) -> HydraulicParams:
        """A copy with ``changes`` applied (validated)."""
        return dataclasses.replace(self, **changes)


_COMPOSITE = {
    'deadzone_beta': ('deadzone', 'beta'), 'deadzone_alpha': ('deadzone', 'alpha'),
    'deadzone_k_creep': ('deadzone', 'k_creep'),
    'stribeck_f_c': ('stribeck', 'f_c'), 'stribeck_f_s': ('stribeck', 'f_s'),
    'stribeck_sigma': ('stribeck', 'sigma'), 'stribeck_chi': ('stribeck', 'chi'),
    'stribeck_delta': ('stribeck', 'delta'), 'stribeck_gamma': ('stribeck', 'gamma'),
}


def _resolve(name_or_path: str | Path) -> tuple[str, str]:
    text_name = str(name_or_path)
    if text_name in PARAM_SETS:
        ref = resources.files('pwa_plant') / 'data' / f'hydraulics_{text_name}.yaml'
        return ref.read_text(encoding='utf-8'), f'hydraulics_{text_name}.yaml'
    path = Path(name_or_path)
    if not path.is_file():
        raise ValueError(f'load_params: {name_or_path!r} is neither one of {PARAM_SETS} '
                         'nor a YAML file')
    return path.read_text(encoding='utf-8'), str(path)


def _number(origin: str, key: str, v: Any) -> float:
    """A YAML value as float; YAML 1.1 reads ``1e-6`` (no dot) as a string, accept it."""
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            pass
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f'{origin}: parameter {key!r} must be numeric, got {v!r}')
    return float(v)


def load_params(name_or_path: str | Path = 'paper_e', **overrides: Any) -> HydraulicParams:
    """Load and validate a parameter set.

    Parameters
    ----------
    name_or_path : str or Path
        ``'paper_c'``, ``'paper_d'``, ``'paper_e'`` (package data) or a YAML file of the
        same layout (``parameters: {key: {value, unit, source}}``).
    **overrides
        Values replacing the file's (same keys), e.g. ``P_S=8.5e6``.

    Returns
    -------
    HydraulicParams

    Raises
    ------
    ValueError
        A missing, unknown or physically meaningless parameter, named with its file.
    """
    text, origin = _resolve(name_or_path)
    doc = yaml.safe_load(text)
    if not isinstance(doc, dict) or not isinstance(doc.get('parameters'), dict):
        raise ValueError(f'{origin}: expected a mapping with a "parameters" mapping')
    raw: dict[str, Any] = {}
    sources: dict[str, str] = {}
    for key, entry in doc['parameters'].items():
        if not isinstance(entry, dict) or 'value' not in entry:
            raise ValueError(f'{origin}: parameter {key!r} needs a mapping with "value"')
        if 'source' not in entry:
            raise ValueError(f'{origin}: parameter {key!r} has no "source"')
        raw[key] = entry['value']
        sources[key] = str(entry['source'])
    for key, value in overrides.items():
        raw[key] = value
        sources[key] = 'override'
    kwargs: dict[str, Any] = {}
    composite: dict[str, dict[str, float]] = {'deadzone': {}, 'stribeck': {}}
    fields = {f.name for f in dataclasses.fields(HydraulicParams)} - {'name', 'sources'}
    for key, value in raw.items():
        if isinstance(value, list):
            value = tuple(value)
        if key in _COMPOSITE:
            group, attr = _COMPOSITE[key]
            composite[group][attr] = value
        elif key in fields:
            kwargs[key] = value
        else:
            raise ValueError(f'{origin}: unknown parameter {key!r}')
    missing = sorted(fields - set(kwargs) - {'deadzone', 'stribeck'})
    if missing:
        raise ValueError(f'{origin}: missing parameter(s) {", ".join(missing)}')
    for key, value in list(kwargs.items()):
        items = value if isinstance(value, tuple) else (value,)
        items = tuple(_number(origin, key, v) for v in items)
        kwargs[key] = items if isinstance(value, tuple) else items[0]
    for group in composite.values():
        for attr, value in group.items():
            group[attr] = _number(origin, attr, value)
    try:
        kwargs['deadzone'] = DeadZone(**{k: float(v) for k, v in composite['deadzone'].items()})
        kwargs['stribeck'] = StribeckParams(
            **{k: float(v) for k, v in composite['stribeck'].items()})
        return HydraulicParams(name=str(doc.get('name', origin)), sources=sources, **kwargs)
    except (TypeError, ValueError) as exc:
        raise ValueError(f'{origin}: {exc}') from None
