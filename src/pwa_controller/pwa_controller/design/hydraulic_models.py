"""Linearised hydraulic closed-loop models for gain design: Paper E (E.19)-(E.35).

Every model here is a generic :class:`~.models.AffineModel` ``x_dot = A x + B w + f``,
``y = C x`` (``w`` the inputs), with the extended form of (1.21)/(E.26) ``x_bar = [x; 1]``
available through :meth:`~.models.AffineModel.extended`. The hydraulic models are built
from a plant parameter object (``pwa_plant.hydraulics.HydraulicParams`` or anything with the
same attributes) and an :class:`OperatingPoint`, never typed in by hand. (The tunnel-diode
loop (B.13)-(B.18) is ``diode_circuit.pwa_model.diode_pwa_system``, not here.)

Sign convention of the integral state. The project's contract (docs/ARCHITECTURE.md, E.3.1)
is ``e_dot = y - r`` and ``u_c = FF r - k x_e`` with ``+Ki`` on ``e``. The printed matrices
(E.29)/(E.32) use ``e_dot = r - y`` with ``a35 = +4E/V_t K Omega K_i``, i.e. the state ``-e``.
The two are the same system under the similarity ``e -> -e`` (same poles, same transfer
function ``r -> y``); :func:`paper_e_printed_matrix` keeps the literal form for the cross-check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .models import AffineModel

__all__ = [
    'POSITION', 'FORCE', 'AffineModel', 'HydraulicConstants', 'OperatingPoint',
    'FRICTION_METHODS', 'friction_line', 'hydraulic_constants', 'omega_from_load_pressure',
    'operating_point', 'printed_operating_point', 'paper_e_plant', 'paper_e_closed_loop',
    'paper_e_printed_matrix', 'GAIN_NAMES', 'STATE_NAMES',
    'gain_vector', 'feed_forward', 'mode_name',
]

POSITION = -1   # h = -1 (E.3.1)
FORCE = 1       # h = +1

# Hard-stop stiffness c = E_s A_s / L0 = 210e9 * 5e-4 / 0.88 (D.14); Paper E rounds to 1.2e8.
HARD_STOP_STIFFNESS = 1.2e8  # N/m, (D.14), E.3.5


def mode_name(mode: int) -> str:
    """``'position'`` for h = -1, ``'force'`` for h = +1; ValueError otherwise."""
    if mode == POSITION:
        return 'position'
    if mode == FORCE:
        return 'force'
    raise ValueError(f'mode must be -1 (position) or +1 (force), got {mode!r}')


@dataclass(frozen=True)
class HydraulicConstants:
    """The reduced-model constants of (E.12)-(E.15), taken from the plant parameters."""

    m: float        # kg, moving mass
    A_bar: float    # m^2, mean piston area 0.5 (A_A + A_B) (E.14)
    E: float        # Pa, bulk modulus
    V_t: float      # m^3, V_A + V_B (E.14)
    K: float        # m^3/(s sqrt(Pa)), valve flow coefficient (E.7)
    P_S: float      # Pa, supply pressure
    c: float = HARD_STOP_STIFFNESS  # N/m, environment stiffness in force mode (D.14)
    source: str = ''


def hydraulic_constants(params, *, A_bar: float | None = None,
                        c: float | None = None) -> HydraulicConstants:
    """Read ``m, A_A, A_B, E, V_A, V_B, K, P_S`` from a plant parameter object.

    Parameters
    ----------
    params : HydraulicParams or object with those attributes
        ``pwa_plant.hydraulics.load_params('paper_e')``.
    A_bar : float, optional
        Override of the mean area; default ``params.A_bar`` if it has one (Paper E rounds
        1.03e-3 to 1e-3 m^2, E.3.5), else ``0.5 (A_A + A_B)`` (E.14).
    c : float, optional
        Environment stiffness (N/m); default the params' hard-stop stiffness if it has one,
        else 1.2e8 N/m (D.14).
    """
    missing = [k for k in ('m', 'A_A', 'A_B', 'E', 'V_A', 'V_B', 'K', 'P_S')
               if not hasattr(params, k)]
    if missing:
        raise ValueError(f'plant parameters lack {", ".join(missing)} '
                         f'(got {type(params).__name__})')
    if c is None:
        for key in ('c_stop',):
            if hasattr(params, key):
                c = float(getattr(params, key))
                break
        else:
            c = HARD_STOP_STIFFNESS
    if A_bar is None:
        A_bar = getattr(params, 'A_bar', None)
    a_bar = 0.5 * (float(params.A_A) + float(params.A_B)) if A_bar is None else float(A_bar)
    consts = HydraulicConstants(
        m=float(params.m), A_bar=a_bar, E=float(params.E),
        V_t=float(params.V_A) + float(params.V_B), K=float(params.K), P_S=float(params.P_S),
        c=float(c), source=str(getattr(params, 'name', '') or type(params).__name__))
    for key in ('m', 'A_bar', 'E', 'V_t', 'K', 'P_S', 'c'):
        value = getattr(consts, key)
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f'plant parameter {key} must be positive and finite, got {value}')
    return consts


def omega_from_load_pressure(P_S: float, P_L: float) -> float:
    """``Omega = sqrt(0.5 (P_S - P_L))`` of (E.28) for ``z > 0``; ValueError if P_L >= P_S."""
    if not P_L < P_S:
        raise ValueError(f'load pressure P_L = {P_L} Pa must be below the supply P_S = {P_S} Pa '
                         '(E.28 needs 0 <= Omega <= sqrt(P_S / 2))')
    return math.sqrt(0.5 * (P_S - P_L))


@dataclass(frozen=True)
class OperatingPoint:
    """Where a mode is linearised: Omega of (E.28) and the Stribeck line (E.18).

    ``velocity``, ``load_pressure`` and ``load_force`` are the steady state the numbers came
    from (NaN where not used); ``source`` says how they were obtained.
    """

    mode: int
    omega: float        # sqrt(Pa), (E.28)
    k_s: float          # N s/m, slope of the linearised Stribeck function (E.18)
    d_s: float          # N, offset of the linearised Stribeck function (E.18)
    velocity: float = float('nan')       # m/s
    load_pressure: float = float('nan')  # Pa
    load_force: float = float('nan')     # N
    source: str = ''

    def __post_init__(self) -> None:
        mode_name(self.mode)
        for key in ('omega', 'k_s', 'd_s'):
            if not math.isfinite(getattr(self, key)):
                raise ValueError(f'OperatingPoint.{key} must be finite, got {getattr(self, key)}')
        if self.omega <= 0:
            raise ValueError(f'OperatingPoint.omega must be positive, got {self.omega}')


def printed_operating_point(params, mode: int) -> OperatingPoint:
    """The operating point printed in E.3.5, as the plant parameters carry it.

    Reads ``omega_position, k_s_position, d_s_position`` (h = -1) or ``omega_force,
    k_s_force, d_s_force`` (h = +1) from ``params`` (``hydraulics_paper_e.yaml``, source
    E.3.5).
    """
    label = mode_name(mode)
    keys = [f'omega_{label}', f'k_s_{label}', f'd_s_{label}']
    missing = [k for k in keys if not hasattr(params, k)]
    if missing:
        raise ValueError(f'plant parameters lack {", ".join(missing)} (the E.3.5 operating '
                         f'point); use operating_point() to derive one')
    v = 0.03 if mode == POSITION else 0.0
    return OperatingPoint(mode, float(getattr(params, keys[0])), float(getattr(params, keys[1])),
                          float(getattr(params, keys[2])), velocity=v,
                          load_force=0.0 if mode == POSITION else 3500.0,
                          source='E.3.5 (printed, via the plant parameters)')


FRICTION_METHODS = ('cell', 'tangent', 'asymptote')


def friction_line(params, velocity: float, method: str = 'cell') -> tuple[float, float, str]:
    """``(k_s, d_s)`` of (E.18) at ``velocity`` from the params' friction description.

    Parameters
    ----------
    params : HydraulicParams
    velocity : float, m/s
    method : {'cell', 'tangent', 'asymptote'}
        ``'cell'``: the Table C.5 cell of ``params.stribeck_linearised`` that holds
        ``velocity``. ``'tangent'``: tangent of the smooth Stribeck curve (E.11) with
        ``params.stribeck`` at ``velocity``. ``'asymptote'``: the viscous line beyond the
        Stribeck region, ``k_s = sigma``, ``d_s = F_c sign(v)`` (what E.3.5's position-mode
        numbers look like: k_s = 1015.1 ~ sigma).
    """
    if method not in FRICTION_METHODS:
        raise ValueError(f'friction method must be one of {FRICTION_METHODS}, got {method!r}')
    v = float(velocity)
    if method == 'cell':
        pwa = getattr(params, 'stribeck_linearised', None)
        if pwa is None or not hasattr(pwa, 'slope'):
            raise ValueError("plant parameters have no stribeck_linearised (Table C.5) for "
                             "friction method 'cell'")
        k = float(pwa.slope(v))
        return k, float(pwa(v)) - k * v, f'Table C.5 cell {pwa.names[pwa.cell(v)]} at {v} m/s'
    sp = getattr(params, 'stribeck', None)
    if sp is None or not all(hasattr(sp, a) for a in ('f_c', 'sigma')):
        raise ValueError(f"plant parameters have no Stribeck parameters for friction method "
                         f"{method!r}")
    if method == 'asymptote':
        return float(sp.sigma), float(sp.f_c) * float(np.sign(v)), 'Stribeck (sigma, F_c)'
    from pwa_plant.hydraulics.friction import stribeck

    h = max(1e-7, 1e-5 * abs(v))
    k = float((stribeck(v + h, sp) - stribeck(v - h, sp)) / (2 * h))
    return k, float(stribeck(v, sp)) - k * v, f'tangent of (E.11) at {v} m/s'


def operating_point(params, mode: int, *, velocity: float | None = None,
                    load_force: float | None = None, friction: str = 'asymptote',
                    k_s: float | None = None, d_s: float | None = None) -> OperatingPoint:
    """Derive the linearisation point of a mode from the plant parameters (E.3.5).

    Position mode (h = -1): steady ramp velocity ``v`` (default 0.03 m/s, E.4.1); the
    friction line (k_s, d_s) at ``v`` (:func:`friction_line`); the load pressure from the
    steady force balance of (E.15) with ``F_L = 0``: ``A_bar P_L = k_s v + d_s``; then Omega
    from (E.28). Force mode (h = +1): ``v = 0`` against the stop holding ``F_L`` (default
    3500 N, E.4.1): ``A_bar P_L = F_L + d_s``.

    ``k_s``/``d_s`` override the friction line. The default friction line is the viscous
    asymptote ``(sigma, F_c)``: E.3.5's position numbers (k_s = 1015.1 N s/m) are that line,
    whereas at 0.03 m/s the Table C.5 cell (VI, slope -0.82) and the tangent of the fitted
    curve (slope -271) sit on the falling Stribeck branch and leave the linearised hydraulic
    pole pair without damping (unstable with the Table E.2 gains).
    """
    mode_name(mode)
    consts = hydraulic_constants(params)
    if mode == POSITION:
        v = 0.03 if velocity is None else float(velocity)
        force = 0.0 if load_force is None else float(load_force)
    else:
        v = 0.0 if velocity is None else float(velocity)
        force = 3500.0 if load_force is None else float(load_force)
    src = 'given'
    if k_s is None or d_s is None:
        k_line, d_line, src = friction_line(params, v, friction)
        k_s = k_line if k_s is None else k_s
        d_s = d_line if d_s is None else d_s
    p_l = (k_s * v + d_s + force) / consts.A_bar
    omega = omega_from_load_pressure(consts.P_S, p_l)
    return OperatingPoint(mode, omega, float(k_s), float(d_s), velocity=v, load_pressure=p_l,
                          load_force=force,
                          source=f'derived: friction {src}; P_L = {p_l:.4g} Pa from the '
                                 f'steady force balance (E.15); Omega from (E.28)')


STATE_NAMES = ('x [m]', 'x_dot [m/s]', 'P_L [Pa]', 'F_L [N]', 'e')
GAIN_NAMES = ('K1', 'K2', 'K3', 'K4', 'Ki')


def gain_vector(gains) -> np.ndarray:
    """``k = (K1, K2, K3, K4, Ki)`` from a ModeGains-like object, a mapping or a sequence."""
    if hasattr(gains, 'vector'):
        k = list(gains.vector)
    elif isinstance(gains, dict):
        try:
            k = [gains[g] for g in GAIN_NAMES]
        except KeyError as exc:
            raise ValueError(f'gain mapping lacks {exc.args[0]} (need {GAIN_NAMES})') from None
    elif all(hasattr(gains, g) for g in GAIN_NAMES):
        k = [getattr(gains, g) for g in GAIN_NAMES]
    elif all(hasattr(gains, g.lower()) for g in GAIN_NAMES):
        k = [getattr(gains, g.lower()) for g in GAIN_NAMES]
    else:
        k = list(np.ravel(np.asarray(gains, float)))
    k = np.asarray(k, float)
    if k.shape != (5,):
        raise ValueError(f'gains must be (K1, K2, K3, K4, Ki), got {k.size} values')
    if not np.all(np.isfinite(k)):
        raise ValueError(f'gains must be finite, got {k.tolist()}')
    return k


def paper_e_plant(consts: HydraulicConstants, op: OperatingPoint) -> AffineModel:
    """The reduced plant with the integral error, before feedback: (E.19)-(E.21) extended.

    States ``x_e = (x, x_dot, P_L, F_L, e)``; inputs ``(u, r)`` with ``u = z`` the valve
    opening after the ideal dead-zone compensation (E.28) and ``r`` the reference;
    ``e_dot = y - r``. In position mode the rod moves freely (F_L does not act, as in (E.29));
    in force mode the environment is the spring ``F_L_dot = c x_dot`` (E.32).
    """
    mode_name(op.mode)
    g = 4.0 * consts.E / consts.V_t
    A = np.zeros((5, 5))
    A[0, 1] = 1.0
    A[1, 1] = -op.k_s / consts.m
    A[1, 2] = consts.A_bar / consts.m
    A[2, 1] = -g * consts.A_bar
    if op.mode == FORCE:
        A[1, 3] = -1.0 / consts.m
        A[3, 1] = consts.c
        A[4, 3] = 1.0
    else:
        A[4, 0] = 1.0
    B = np.zeros((5, 2))
    B[2, 0] = g * consts.K * op.omega
    B[4, 1] = -1.0
    f = np.array([0.0, -op.d_s / consts.m, 0.0, 0.0, 0.0])
    C = np.zeros((1, 5))
    C[0, 0 if op.mode == POSITION else 3] = 1.0
    return AffineModel(A, B, f, C, STATE_NAMES, ('u', 'r'),
                       ('x [m]',) if op.mode == POSITION else ('F_L [N]',),
                       name=f'Paper E {mode_name(op.mode)} plant + integrator (E.19)-(E.21)')


def feed_forward(gains, mode: int) -> float:
    """FF of (E.22): ``gains.ff`` for a ModeGains, else ``K1`` (position) / ``K4`` (force)."""
    if hasattr(gains, 'ff'):
        return float(gains.ff)
    k = gain_vector(gains)
    return float(k[0] if mode == POSITION else k[3])


def paper_e_closed_loop(consts: HydraulicConstants, op: OperatingPoint, gains,
                        ff: float | None = None) -> AffineModel:
    """The closed loop (E.27) with (E.29)-(E.35): ``u = FF r - k x_e``, input ``r``.

    ``gains`` is a ``pwa_controller.gains.ModeGains`` (its ``ff`` is used), a mapping
    ``{'K1': ...}`` or a 5-sequence ``(K1, K2, K3, K4, Ki)``; for the latter two ``FF = K1``
    in position mode and ``K4`` in force mode (E.22) unless ``ff`` is given.
    """
    plant = paper_e_plant(consts, op)
    k = gain_vector(gains)
    ff = feed_forward(gains, op.mode) if ff is None else float(ff)
    bu = plant.B[:, [0]]
    A = plant.A - bu @ k.reshape(1, 5)
    B = bu * ff + plant.B[:, [1]]
    return AffineModel(A, B, plant.f, plant.C, plant.states, ('r',), plant.outputs,
                       name=f'Paper E {mode_name(op.mode)} closed loop (E.27)-(E.35)')


def paper_e_printed_matrix(consts: HydraulicConstants, op: OperatingPoint,
                           gains) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A_bar, b_bar, c_bar)`` exactly as printed in (E.29)-(E.35) (6 x 6, e_dot = r - y)."""
    k1, k2, k3, k4, ki = gain_vector(gains)
    g = 4.0 * consts.E / consts.V_t
    ko = g * consts.K * op.omega
    A = np.zeros((6, 6))
    A[0, 1] = 1.0
    A[1, 1] = -op.k_s / consts.m
    A[1, 2] = consts.A_bar / consts.m
    A[1, 5] = -op.d_s / consts.m
    A[2, :5] = [-ko * k1, -(ko * k2 + g * consts.A_bar), -ko * k3, -ko * k4, ko * ki]
    b = np.zeros(6)
    c = np.zeros(6)
    if op.mode == FORCE:
        A[1, 3] = -1.0 / consts.m
        A[3, 1] = consts.c
        A[4, 3] = -1.0
        b[2] = ko * k4
        c[3] = 1.0
    else:
        A[4, 0] = -1.0
        b[2] = ko * k1
        c[0] = 1.0
    b[4] = 1.0
    return A, b, c
