"""The hydraulic power unit as the valve sees it: a supply pressure that sags under flow.

Every model of :mod:`plant` holds ``P_S`` constant. On the rig it was not: "the supply pressure
was varying from the 100 bar set value during the drive" (C.7, Fig. C.9), and Paper E runs
"with a maximum flow limited to 40 l/min" (E.4). :class:`Supply` is a quasi-static model of
both effects:

* the pump holds ``p_set`` while the valve draws less than ``q_max``; beyond, it delivers
  ``q_max`` and the pressure falls to what the valve passes at that flow;
* a line conductance ``k_line`` (hoses, filter, the pump's pressure-compensator droop)
  between pump and valve: ``Q = k_line sqrt(p_pump - P_S)``;

and a first-order lag ``tau`` (line and accumulator compliance). The valve draws
``Q = K |z| sqrt(P_S - P_x)`` from the supply (``P_x`` the chamber it feeds, (C.7)).

:func:`pwa_plant.hydraulics.validation.open_loop_run` with ``supply=`` steps a full-order
:class:`~pwa_plant.hydraulics.HydraulicPlant` and moves its ``P_S`` every step
(:meth:`HydraulicPlant.set_supply_pressure`), the way the thesis fed the measured supply into
its full-order simulation (C.7).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ['LPM', 'Supply', 'fit_line_conductance', 'valve_demand']

LPM = 1e-3 / 60.0   # m^3/s per l/min


@dataclass(frozen=True)
class Supply:
    """Pump at ``p_set`` [Pa] with flow limit ``q_max`` [m^3/s], line conductance
    ``k_line`` [m^3/(s sqrt(Pa))] (``inf``: no line loss) and lag ``tau`` [s]."""

    p_set: float = 100e5
    q_max: float = 40.0 * LPM
    k_line: float = math.inf
    tau: float = 0.0

    def __post_init__(self) -> None:
        for name in ('p_set', 'q_max', 'k_line'):
            v = getattr(self, name)
            if not v > 0 or math.isnan(v):
                raise ValueError(f'Supply: {name} = {v!r} must be positive')
        if not (self.tau >= 0 and math.isfinite(self.tau)):
            raise ValueError(f'Supply: tau = {self.tau!r} s must be finite and >= 0')

    def pressure(self, c: float, p_x: float) -> tuple[float, float]:
        """Quasi-static ``(P_S, Q)`` for a valve that passes ``Q = c sqrt(P_S - p_x)``
        (``c = K |z|`` [m^3/(s sqrt(Pa))], ``p_x`` the fed chamber's pressure [Pa])."""
        if c <= 0.0 or p_x >= self.p_set:
            return self.p_set, 0.0
        ratio = 0.0 if math.isinf(self.k_line) else (c / self.k_line) ** 2
        q = c * math.sqrt((self.p_set - p_x) / (1.0 + ratio))
        if q <= self.q_max:
            drop = 0.0 if math.isinf(self.k_line) else (q / self.k_line) ** 2
            return self.p_set - drop, q
        return p_x + (self.q_max / c) ** 2, self.q_max

    def step(self, p_s: float, c: float, p_x: float, dt: float) -> float:
        """``P_S`` after ``dt`` from ``p_s``, lagging the quasi-static value."""
        target, _ = self.pressure(c, p_x)
        if self.tau == 0.0:
            return target
        return target + (p_s - target) * math.exp(-dt / self.tau)


def valve_demand(params, state) -> tuple[float, float]:
    """``(c, p_x)`` of the valve's supply edge for a full-order state ``(nu, nu_dot, P_A,
    P_B, x, x_dot, ...)``: ``c = K |z(nu)|`` and the chamber the supply feeds (A for
    ``z > 0``, B otherwise)."""
    z = params.deadzone(state[0])
    return params.K * abs(z), (state[2] if z > 0.0 else state[3])


def fit_line_conductance(params, c_trace, px_trace, mean_p_s: float,
                         q_max: float = 40.0 * LPM) -> float:
    """The ``k_line`` whose quasi-static supply, along a run's valve demand ``(c, p_x)``,
    averages ``mean_p_s`` [Pa] (bisection on a log scale). Raises ``ValueError`` if even
    no line loss gives a lower mean (the flow limit alone sags more)."""
    def mean(k: float) -> float:
        s = Supply(params.P_S, q_max, k)
        return sum(s.pressure(c, px)[0] for c, px in zip(c_trace, px_trace)) / len(c_trace)

    if mean(math.inf) < mean_p_s:
        raise ValueError(f'fit_line_conductance: the flow limit alone gives a mean supply of '
                         f'{mean(math.inf) / 1e5:.1f} bar, below {mean_p_s / 1e5:.1f} bar')
    lo, hi = 1e-9, 1e-4          # m^3/(s sqrt(Pa)): far below / above any line on the rig
    if mean(lo) > mean_p_s:
        raise ValueError('fit_line_conductance: no conductance above 1e-9 sags that much')
    for _ in range(80):
        mid = math.sqrt(lo * hi)
        if mean(mid) < mean_p_s:
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi)
