"""The hydraulic rig as a sampled plant: full-order, reduced and PWA models, three environments.

Models
------
``'full_order'`` (C.1)-(C.11), as used in Paper E (E.1)-(E.11): state
``(nu, nu_dot, P_A, P_B, x, x_dot)``. The valve is the second-order system (C.3) whose
``omega0`` follows the command amplitude (Table C.2, linear in between): a peak-hold envelope
of ``|u|`` (held ``valve_envelope_hold``, then decaying with ``valve_envelope_tau``), so that
a sinusoid sees one ``omega0`` as in the FRF measurements of C.6.1; the opening is
the dead-zone/saturation/creep map :class:`DeadZone`; orifice flows (C.5)-(C.6); continuity
with position-dependent chamber volumes (C.9); piston with Stribeck friction (C.11) and the
cylinder's own end stops at 0 and ``stroke``.

``'reduced'`` (C.12)-(C.15): state ``(x, x_dot, P_L)``, no valve dynamics (``nu = u``),
averaged area, nonlinear orifice and friction.

``'pwa'`` (C.16)-(C.28): the reduced model with the dead-zone of Table C.4, the friction of
Table C.5 and the flow gain ``C_q(P_L)`` of (C.20) as piecewise affine functions
(:mod:`pwa_plant.hydraulics.pwa_model`). Within a cell it is affine.

Conventions
-----------
(C.9) writes ``P_B_dot = E/V (Q_B + A_B x_dot ...)`` with ``Q_B`` the flow *into* B, while
(C.6) gives ``z K sqrt(P_B - P_T)`` for ``z > 0``, the flow *out of* B to tank. We use
(C.6) as the outflow, ``P_B_dot = E/V_B(x) (-Q_B + A_B x_dot + C_L (P_A - P_B))``.

The orifice square root is regularised: ``sqrt(dp) -> dp / (dp^2 + dp_reg^2)^(1/4)``, odd,
smooth and with finite slope ``dp_reg^(-1/2)`` at zero (so a reversed pressure drop gives a
back-flow instead of a complex number). The flow changes by
``1 - (1 + (dp_reg/dp)^2)^(-1/4)``: 0.25 % at 1 bar, 0.0025 % at 10 bar for dp_reg = 0.1 bar.

Numerics
--------
Every model is integrated with fixed steps, ``substeps`` per call of :meth:`step` (default 2
for the full-order and reduced models, 1 for the PWA model, :data:`DEFAULT_SUBSTEPS`), by the
second-order, L-stable Rosenbrock-W method ROS2 (Verwer et al., SIAM J. Sci. Comput. 20,
1999), which stays second-order for any approximate Jacobian. Our Jacobian keeps the stiff
couplings (orifice flows on their own pressure, oil spring, friction slope, contact spring,
valve) so the linear system has an arrow structure and is solved in closed form in scalar
Python (:mod:`kernels`, generated from one template per model family with the dead-zone and
the friction each defined once). The valve states are advanced exactly (linear, input
held). The PWA model is affine inside a cell, so one linearly-implicit trapezoidal stage per
substep is exact trapezoid (A-stable, second order) and much cheaper. Convergence: halving the step
changes the hard-stop force by < 0.2 % from 10 ms after contact on (full order, default
substeps; ``test_hydraulics_plant``).

Environments
------------
``'free'`` (F_L = 0), ``'hard_stop'`` (spring ``c_stop`` beyond ``x_s``, pushing only,
(D.14)), ``'antagonist'`` (E.4.2): the left cylinder rigidly coupled through the force
gauge; its cap chamber fed from the PRV through the fully open BDCV, its rod chamber to
tank; the PRV pressure is pulsed (``prv_period``, ``prv_width`` high at the end of each
period) and follows its set value with a first-order lag; when the left cylinder is fully
retracted (``x >= x_s``) its end cap acts as the hard stop.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from bisect import bisect_left
from collections.abc import Mapping, Sequence

import numpy as np

from .kernels import (
    checked_command,
    make_friction,
    make_full_order_antagonist_fast,
    make_full_order_fast,
    make_pwa,
    make_pwa_fast,
    make_pwa_friction,
    make_pwa_plant_step,
    make_reduced_antagonist_fast,
    make_reduced_fast,
)
from .params import HydraulicParams
from .pwa_model import PWAFlow
from .sensors import MEASUREMENT_FIELDS, SensorConfig

__all__ = ['HydraulicPlant', 'MODELS', 'ENVIRONMENTS', 'STATE_NAMES', 'RangeViolation',
           'DEFAULT_SUBSTEPS']

MODELS = ('full_order', 'reduced', 'pwa')
ENVIRONMENTS = ('free', 'hard_stop', 'antagonist')
STATE_NAMES = {
    'full_order': ('nu', 'nu_dot', 'p_a', 'p_b', 'x', 'x_dot'),
    'reduced': ('x', 'x_dot', 'p_l'),
    'pwa': ('x', 'x_dot', 'p_l'),
}
ANTAGONIST_STATES = ('p_c', 'p_d', 'p_prv')
DEFAULT_SUBSTEPS = {'full_order': 2, 'reduced': 2, 'pwa': 1}

def _fast_omega0(p: HydraulicParams):
    """:meth:`HydraulicParams.omega0` for an opening ``a >= 0`` as a closure: the segment by
    bisection, then the same interpolation expression (identical results)."""
    op, om = p.valve_openings, p.valve_omega0
    op0, om0, om_end, n = op[0], om[0], om[-1], len(op)
    segs = tuple((op[i - 1], op[i] - op[i - 1], om[i - 1], om[i] - om[i - 1])
                 for i in range(1, n))

    def omega0(a: float) -> float:
        if a <= op0:
            return om0
        i = bisect_left(op, a)          # first i with a <= op[i]
        if i == n or i == 0:            # beyond the last opening (or NaN)
            return om_end
        lo, den, o, dom = segs[i - 1]
        return o + (a - lo) / den * dom

    return omega0


class RangeViolation(RuntimeWarning):
    """A state left the physical range (reported, never clipped)."""


def _sroot(dp: float, reg2: float) -> float:
    """Regularised signed square root ``dp / (dp^2 + reg^2)^(1/4)``."""
    return dp / math.sqrt(math.sqrt(dp * dp + reg2))


class HydraulicPlant:
    """The sampled rig: hold a valve command for ``dt``, integrate, measure.

    Parameters
    ----------
    params : HydraulicParams
        From :func:`load_params`.
    model : {'full_order', 'reduced', 'pwa'}
    environment : {'free', 'hard_stop', 'antagonist'}
    sensors : SensorConfig or None
        None: :meth:`measure` returns the true values (no noise, no quantisation).
    seed : int
        Seed of the sensor noise generator; :meth:`reset` re-seeds it, so a run repeats
        exactly.
    x0 : mapping or sequence, optional
        Initial state, by name (see :attr:`state_names`) or as a full vector. Default: at
        rest at ``x = 0`` with ``P_A A_A = P_B A_B`` and ``P_A + P_B = P_S`` (full order),
        ``P_L = 0`` (reduced, PWA); antagonist chambers at the PRV low level and tank.
    substeps : int, optional
        Integration substeps per :meth:`step` (default :data:`DEFAULT_SUBSTEPS`).
    contact_substeps : int
        Substeps used instead while the rod moves faster than ``v_impact`` [m/s] within
        reach of a stop (hard stop, end stops): the contact spring rings at
        ``sqrt(c / m) ~ 8e3 rad/s``, which the default step would damp numerically.
    load_force : float
        A constant external force [N] against extension, added to the environment's (the
        counter-force of the Stribeck sweep, C.6.3); the force gauge reads it.
    prv_setpoint : callable, optional
        ``t -> Pa`` replacing the pulsed PRV set value of the antagonist.

    Notes
    -----
    :meth:`step` (and :meth:`measure` without sensors) are replaced per instance by
    closures that bind the configuration once and do the same computation
    (``test_bound_fast_step_equals_the_step_method``): the closed-loop studies call them
    10^5-10^6 times.
    """

    def __init__(self, params: HydraulicParams, model: str = 'full_order',
                 environment: str = 'free', sensors: SensorConfig | None = None,
                 seed: int = 0, x0: Mapping[str, float] | Sequence[float] | None = None,
                 substeps: int | None = None, on_violation: str = 'warn',
                 pwa_flow: PWAFlow | None = None, load_force: float = 0.0,
                 prv_setpoint=None, contact_substeps: int = 16, v_impact: float = 0.01):
        if not isinstance(params, HydraulicParams):
            raise ValueError(f'HydraulicPlant: params must be HydraulicParams, got '
                             f'{type(params).__name__}')
        if model not in MODELS:
            raise ValueError(f'HydraulicPlant: model must be one of {MODELS}, got {model!r}')
        if environment not in ENVIRONMENTS:
            raise ValueError(f'HydraulicPlant: environment must be one of {ENVIRONMENTS}, '
                             f'got {environment!r}')
        if sensors is not None and not isinstance(sensors, SensorConfig):
            raise ValueError('HydraulicPlant: sensors must be a SensorConfig or None')
        if on_violation not in ('warn', 'raise', 'record'):
            raise ValueError(f'HydraulicPlant: on_violation must be warn/raise/record, '
                             f'got {on_violation!r}')
        substeps = DEFAULT_SUBSTEPS[model] if substeps is None else substeps
        if not isinstance(substeps, int) or substeps < 1:
            raise ValueError(f'HydraulicPlant: substeps must be an int >= 1, got {substeps!r}')
        self.params = params
        self.model = model
        self.environment = environment
        self.sensors = sensors
        self.seed = seed
        self.substeps = substeps
        if not isinstance(contact_substeps, int) or contact_substeps < 1:
            raise ValueError(f'HydraulicPlant: contact_substeps must be an int >= 1, got '
                             f'{contact_substeps!r}')
        self.contact_substeps = contact_substeps
        self._v_impact = float(v_impact)
        self.on_violation = on_violation
        load_force = float(load_force)
        if not math.isfinite(load_force):
            raise ValueError(f'HydraulicPlant: load_force must be finite, got {load_force}')
        self.load_force = load_force
        if prv_setpoint is not None and not callable(prv_setpoint):
            raise ValueError('HydraulicPlant: prv_setpoint must be a callable t -> Pa or None')
        self._prv_override = prv_setpoint
        if model == 'pwa':
            self.pwa_flow = pwa_flow if pwa_flow is not None else PWAFlow.for_supply(params)
        else:
            self.pwa_flow = pwa_flow
        self._antagonist = environment == 'antagonist'
        self.state_names = STATE_NAMES[model] + (ANTAGONIST_STATES if self._antagonist else ())
        self._x0_arg = x0
        self._unpack_params()
        self.reset(x0)
        # same computation as the step method, with the configuration bound once
        self.step = self._build_fast_step()
        if sensors is None:
            self.measure_values, self.measure = self._build_ideal_measure()

    # ------------------------------------------------------------------ pickling
    _CLOSURES = ('_kernel', '_fric', 'step', 'measure', 'measure_values')

    def __getstate__(self) -> dict:
        """State without the closures (rebuilt on unpickling): plants can be pickled/copied."""
        return {k: v for k, v in self.__dict__.items() if k not in self._CLOSURES}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._unpack_params()
        self.step = self._build_fast_step()
        if self.sensors is None:
            self.measure_values, self.measure = self._build_ideal_measure()

    # ------------------------------------------------------------------ set-up
    def _unpack_params(self) -> None:
        p = self.params
        env = self.environment
        ant = self._antagonist
        fl = self.load_force
        if self.model == 'full_order':
            self._kernel = (make_full_order_antagonist_fast(p, fl) if ant
                            else make_full_order_fast(p, env, fl))
        elif self.model == 'reduced':
            self._kernel = (make_reduced_antagonist_fast(p, None, fl) if ant
                            else make_reduced_fast(p, env, fl))
        elif self.pwa_flow.include_cqp or not self.pwa_flow.signed:
            self._kernel = make_pwa(p, env, self.pwa_flow, fl)
        elif ant:
            self._kernel = make_reduced_antagonist_fast(p, self.pwa_flow, fl)
        else:
            self._kernel = make_pwa_fast(p, env, self.pwa_flow, fl)
        self._pwa_fast = (self.model == 'pwa' and not ant and not self.pwa_flow.include_cqp
                          and self.pwa_flow.signed)
        self._free = env == 'free'
        self._stroke = p.stroke
        self._ix = 4 if self.model == 'full_order' else 0
        self._x_s = p.x_s
        self._c_stop = p.c_stop
        # the model's friction: Table C.5 (PWA) or (C.11), from the kernels' one definition
        self._fric = make_pwa_friction(p) if self.model == 'pwa' else make_friction(p)

    def default_state(self) -> list[float]:
        """The default initial state (see the class docstring)."""
        p = self.params
        if self.model == 'full_order':
            p_a = p.P_S * p.A_B / (p.A_A + p.A_B)
            s = [0.0, 0.0, p_a, p.P_S - p_a, 0.0, 0.0]
        else:
            s = [0.0, 0.0, 0.0]
        if self._antagonist:
            # left cap chamber at the PRV low level, rod chamber at tank
            s += [p.prv_low, p.P_T, p.prv_low]
        return s

    def reset(self, x0: Mapping[str, float] | Sequence[float] | None = None) -> None:
        """Back to ``t = 0``, state ``x0`` (or the one given at construction), rng re-seeded."""
        if x0 is None:
            x0 = self._x0_arg
        s = self.default_state()
        if x0 is not None:
            if isinstance(x0, Mapping):
                for key, value in x0.items():
                    if key not in self.state_names:
                        raise ValueError(f'HydraulicPlant: unknown state {key!r} in x0; '
                                         f'states are {self.state_names}')
                    s[self.state_names.index(key)] = float(value)
            else:
                v = [float(w) for w in x0]
                if len(v) != len(s):
                    raise ValueError(f'HydraulicPlant: x0 has {len(v)} entries, the '
                                     f'{self.model} state has {len(s)} {self.state_names}')
                s = v
        for name, value in zip(self.state_names, s):
            if not math.isfinite(value):
                raise ValueError(f'HydraulicPlant: x0[{name!r}] is not finite ({value})')
        self._s = s
        self.t = 0.0
        self._u = 0.0
        self._env = 0.0          # valve opening envelope (Table C.2 omega0 follows it)
        self._decay_dt = -1.0
        self._t_peak = 0.0
        self._hold = self.params.valve_envelope_hold
        self._pl_max = self.params.P_S + 2.0 * self.params.p_min_report
        self._decay = 1.0
        self._f_l = self._force_output(s)
        self.rng = np.random.default_rng(self.seed)
        self.violations: list[tuple[float, str, float]] = []   # (t, quantity, value) per excursion
        self.violation_steps: dict[str, int] = {}                 # steps out of range per quantity
        self._out_now: set[str] = set()
        self._out_prev: set[str] = set()
        self._warned: set[str] = set()
        self.sensor_saturations = 0
        self._check_range(s)

    # ------------------------------------------------------------------ public API
    def set_supply_pressure(self, p_s: float) -> None:
        """Move the supply pressure ``P_S`` [Pa] (a sagging supply, :mod:`supply`): the
        parameters are replaced (and validated) and the step kernels rebuilt; the state is
        kept. About 0.2 ms, so callers quantise ``p_s`` rather than call it every step."""
        p_s = float(p_s)
        if p_s == self.params.P_S:
            return
        self.params = dataclasses.replace(self.params, P_S=p_s)
        self._unpack_params()
        self._pl_max = p_s + 2.0 * self.params.p_min_report
        self.step = self._build_fast_step()
        if self.sensors is None:
            self.measure_values, self.measure = self._build_ideal_measure()

    @property
    def state(self) -> np.ndarray:
        """A copy of the internal state vector (order :attr:`state_names`)."""
        return np.array(self._s, dtype=float)

    def step(self, u: float, dt: float) -> None:
        """Hold the valve command ``u`` (normalised, in [-1, 1]) for ``dt`` seconds."""
        u = checked_command(u, dt)
        self._u = u
        if self._antagonist:
            self._advance_prv(dt)
        s = self._s
        n = self.substeps
        if self.contact_substeps > n:
            # an impact on a stop within this step: resolve the contact oscillation
            # (sqrt(c / m) ~ 8e3 rad/s, beyond what DT/2 resolves)
            x = s[self._ix]
            v = s[self._ix + 1]
            reach = 2.0 * dt * (v if v >= 0.0 else -v)
            if (v > self._v_impact or v < -self._v_impact) and (
                    (not self._free and x + reach > self._x_s)
                    or x < reach or x > self._stroke - reach):
                n = self.contact_substeps
        h = dt / n if n > 1 else dt
        kernel = self._kernel
        if self.model == 'full_order':
            # peak-hold envelope of |u|: held for valve_envelope_hold, then decays to |u|
            au = u if u >= 0.0 else -u
            env = self._env
            if au >= env:
                env = au
                self._t_peak = self.t
            elif self.t - self._t_peak > self._hold:
                if dt != self._decay_dt:
                    self._decay_dt = dt
                    self._decay = math.exp(-dt / self.params.valve_envelope_tau)
                env = au + (env - au) * self._decay
            self._env = env
            w0 = self.params.omega0(env)
            for _ in range(n):
                s = kernel(s, u, h, w0)
        elif n == 1:
            s = kernel(s, u, h)
        else:
            for _ in range(n):
                s = kernel(s, u, h)
        self._s = s
        self.t += dt
        if self._free:
            self._f_l = self.load_force
        elif self._antagonist:
            self._f_l = self._force_output(s)
        else:
            pen = s[self._ix] - self._x_s
            self._f_l = (self._c_stop * pen if pen > 0.0 else 0.0) + self.load_force
        self._check_range(s)

    def _build_fast_step(self):
        """:meth:`step` as a closure with the configuration bound (the hot loop).

        One closure per model family (full order; reduced/PWA; antagonist), so the hot path
        carries no model or environment branches; the same arithmetic as :meth:`step`.
        """
        if self._antagonist:
            return self._build_antagonist_step()
        plant = self
        p = self.params
        kernel = self._kernel
        n0, nc = self.substeps, self.contact_substeps
        v_imp = self._v_impact
        free = self._free
        contact = nc > n0
        x_s, c_stop, stroke = p.x_s, p.c_stop, p.stroke
        load = self.load_force
        lo_p = -p.p_min_report
        pl_max = self._pl_max
        x_lo, x_hi = -p.x_tol_report, p.stroke + p.x_tol_report
        check_range = self._check_range

        if self.model == 'pwa' and self._pwa_fast:
            return make_pwa_plant_step(p, self.environment, self.pwa_flow, load, plant, kernel,
                                       n0, nc, v_imp, check_range)
        if self.model != 'full_order':
            def step(u: float, dt: float) -> None:
                u = checked_command(u, dt)
                plant._u = u
                s = plant._s
                n = n0
                if contact:
                    x = s[0]
                    v = s[1]
                    if v > v_imp or v < -v_imp:
                        reach = 2.0 * dt * (v if v >= 0.0 else -v)
                        if (not free and x + reach > x_s) or x < reach or x > stroke - reach:
                            n = nc
                if n == 1:
                    s = kernel(s, u, dt)
                else:
                    h = dt / n
                    for _ in range(n):
                        s = kernel(s, u, h)
                plant._s = s
                plant.t += dt
                x = s[0]
                if free:
                    plant._f_l = load
                else:
                    pen = x - x_s
                    plant._f_l = load if pen <= 0.0 else c_stop * pen + load
                if -pl_max <= s[2] <= pl_max and x_lo <= x <= x_hi and -1e3 < s[1] < 1e3:
                    if plant._out_now:
                        plant._out_now = set()
                else:
                    check_range(s)

            step.__doc__ = HydraulicPlant.step.__doc__
            return step

        hold, tau = p.valve_envelope_hold, p.valve_envelope_tau
        omega0 = _fast_omega0(p)
        exp = math.exp
        c_dt, c_decay, c_env, c_w0 = -1.0, 1.0, -1.0, 0.0

        def step(u: float, dt: float) -> None:
            nonlocal c_dt, c_decay, c_env, c_w0
            u = checked_command(u, dt)
            plant._u = u
            s = plant._s
            n = n0
            if contact:
                x = s[4]
                v = s[5]
                if v > v_imp or v < -v_imp:
                    reach = 2.0 * dt * (v if v >= 0.0 else -v)
                    if (not free and x + reach > x_s) or x < reach or x > stroke - reach:
                        n = nc
            h = dt / n if n > 1 else dt
            # peak-hold envelope of |u|: held for valve_envelope_hold, then decays to |u|
            au = u if u >= 0.0 else -u
            env = plant._env
            if au >= env:
                env = au
                plant._t_peak = plant.t
            elif plant.t - plant._t_peak > hold:
                if dt != c_dt:
                    c_dt = dt
                    c_decay = exp(-dt / tau)
                env = au + (env - au) * c_decay
            plant._env = env
            if env != c_env:
                c_env = env
                c_w0 = omega0(env)
            w0 = c_w0
            for _ in range(n):
                s = kernel(s, u, h, w0)
            plant._s = s
            plant.t += dt
            x = s[4]
            if free:
                plant._f_l = load
            else:
                pen = x - x_s
                plant._f_l = load if pen <= 0.0 else c_stop * pen + load
            if (s[2] >= lo_p and s[3] >= lo_p and x_lo <= x <= x_hi
                    and -1e3 < s[5] < 1e3):
                if plant._out_now:
                    plant._out_now = set()
            else:
                check_range(s)

        step.__doc__ = HydraulicPlant.step.__doc__
        return step

    def _build_force_output(self):
        """:meth:`_force_output` of the antagonist as a flat closure (same arithmetic)."""
        p = self.params
        full = self.model == 'full_order'
        ix = self._ix
        k = len(self.state_names) - 3
        x_s, c_stop, c_end, stroke = p.x_s, p.c_stop, p.c_end, p.stroke
        A_C, A_D, A_A, A_B, A_bar = p.A_C, p.A_D, p.A_A, p.A_B, p.A_bar
        load = self.load_force
        m_left = p.m_left
        mass = p.m
        mass += p.m_left
        fric = self._fric

        def force_output(s) -> float:
            x = s[ix]
            v = s[ix + 1]
            pen = x - x_s
            f_stop = c_stop * pen if pen > 0.0 else 0.0
            fr = fric(v)
            f_lc = s[k] * A_C - s[k + 1] * A_D
            f_left = f_lc + f_stop + fr + load
            f_hyd = s[2] * A_A - s[3] * A_B if full else s[2] * A_bar
            if x < 0.0:
                f_end = -c_end * x
            elif x > stroke:
                f_end = -c_end * (x - stroke)
            else:
                f_end = 0.0
            f = f_hyd - fr - f_stop + f_end - load
            f -= f_lc + fr
            return f_left + m_left * (f / mass)

        return force_output

    def _build_antagonist_step(self):
        """The step closure of the antagonist environment (PRV lag, gauge force)."""
        plant = self
        p = self.params
        i_prv = len(self.state_names) - 1
        prv_override = self._prv_override
        period, width, high, low = p.prv_period, p.prv_width, p.prv_high, p.prv_low
        prv_tau = p.prv_tau
        force_output = self._build_force_output()
        kernel = self._kernel
        n0, nc = self.substeps, self.contact_substeps
        contact = nc > n0
        v_imp = self._v_impact
        full = self.model == 'full_order'
        ix = self._ix
        x_s, stroke = p.x_s, p.stroke
        lo_p = -p.p_min_report
        pl_max = self._pl_max
        x_lo, x_hi = -p.x_tol_report, p.stroke + p.x_tol_report
        hold, tau = p.valve_envelope_hold, p.valve_envelope_tau
        omega0 = _fast_omega0(p)
        exp = math.exp
        check_range = self._check_range
        c_dt, c_decay, c_env, c_w0 = -1.0, 1.0, -1.0, 0.0
        c_prv_dt, c_prv = -1.0, 1.0

        def step(u: float, dt: float) -> None:
            nonlocal c_dt, c_decay, c_env, c_w0, c_prv_dt, c_prv
            u = checked_command(u, dt)
            plant._u = u
            s = plant._s
            t = plant.t
            if prv_override is not None:
                target = prv_override(t)
            else:       # prv_setpoint, inlined
                target = high if (t % period) / period >= 1.0 - width else low
            if dt != c_prv_dt:
                c_prv_dt = dt
                c_prv = exp(-dt / prv_tau)
            s[i_prv] = target + (s[i_prv] - target) * c_prv
            n = n0
            if contact:
                x = s[ix]
                v = s[ix + 1]
                if v > v_imp or v < -v_imp:
                    reach = 2.0 * dt * (v if v >= 0.0 else -v)
                    if x + reach > x_s or x < reach or x > stroke - reach:
                        n = nc
            h = dt / n if n > 1 else dt
            if full:
                au = u if u >= 0.0 else -u
                env = plant._env
                if au >= env:
                    env = au
                    plant._t_peak = t
                elif t - plant._t_peak > hold:
                    if dt != c_dt:
                        c_dt = dt
                        c_decay = exp(-dt / tau)
                    env = au + (env - au) * c_decay
                plant._env = env
                if env != c_env:
                    c_env = env
                    c_w0 = omega0(env)
                w0 = c_w0
                for _ in range(n):
                    s = kernel(s, u, h, w0)
            elif n == 1:
                s = kernel(s, u, h)
            else:
                for _ in range(n):
                    s = kernel(s, u, h)
            plant._s = s
            plant.t = t + dt
            x = s[ix]
            plant._f_l = force_output(s)
            inside = s[i_prv - 2] >= lo_p and s[i_prv - 1] >= lo_p
            if full:
                inside = inside and s[2] >= lo_p and s[3] >= lo_p
            else:
                inside = inside and -pl_max <= s[2] <= pl_max
            if inside and x_lo <= x <= x_hi and -1e3 < s[ix + 1] < 1e3:
                if plant._out_now:
                    plant._out_now = set()
            else:
                check_range(s)

        step.__doc__ = HydraulicPlant.step.__doc__
        return step

    def _build_ideal_measure(self):
        """:meth:`measure_values` and :meth:`measure` without sensors as closures (true
        values)."""
        plant = self
        array = np.array
        if self.model == 'full_order':
            def measure_values() -> list[float]:
                s = plant._s
                return [s[4], s[5], s[2], s[3], s[2] - s[3], plant._f_l, s[0]]
        else:
            half_ps = 0.5 * self.params.P_S

            def measure_values() -> list[float]:
                s = plant._s
                p_l = s[2]
                return [s[0], s[1], half_ps + 0.5 * p_l, half_ps - 0.5 * p_l, p_l,
                        plant._f_l, plant._u]

        def measure() -> np.ndarray:
            return array(measure_values())
        measure_values.__doc__ = HydraulicPlant.measure_values.__doc__
        measure.__doc__ = HydraulicPlant.measure.__doc__
        return measure_values, measure

    def _true_list(self) -> list[float]:
        s = self._s
        if self.model == 'full_order':
            p_a = s[2]
            p_b = s[3]
            return [s[4], s[5], p_a, p_b, p_a - p_b, self._f_l, s[0]]
        p_l = s[2]
        p_s = self.params.P_S
        return [s[0], s[1], 0.5 * (p_s + p_l), 0.5 * (p_s - p_l), p_l, self._f_l, self._u]

    def true_output(self) -> np.ndarray:
        """The measurement vector without noise or quantisation (MEASUREMENT_FIELDS order).

        Reduced and PWA models: ``P_A, P_B`` from (C.13), ``spool = u`` (no valve dynamics).
        """
        return np.array(self._true_list())

    def measure(self) -> np.ndarray:
        """The measurement vector through the sensor models (MEASUREMENT_FIELDS order)."""
        return np.array(self.measure_values())

    def measure_values(self) -> list[float]:
        """:meth:`measure` as a list of floats: the form the hot loops use (building a
        7-element array costs ~1 us, as much as a PWA step's bookkeeping)."""
        if self.sensors is None:
            return self._true_list()
        y, sat = self.sensors.sample_values(self._true_list(), self.rng)
        self.sensor_saturations += sat
        return y

    @property
    def fields(self) -> tuple[str, ...]:
        return MEASUREMENT_FIELDS

    # ------------------------------------------------------------------ environment
    def _env_force(self, x: float) -> tuple[float, float]:
        """Hard-stop spring force against extension and its stiffness."""
        pen = x - self.params.x_s
        if pen > 0.0 and self.environment != 'free':
            c = self.params.c_stop
            return c * pen, c
        return 0.0, 0.0

    def _end_force(self, x: float) -> tuple[float, float]:
        """The cylinder's end stops: force on the piston (positive = extending) and stiffness."""
        p = self.params
        if x < 0.0:
            return -p.c_end * x, p.c_end
        if x > p.stroke:
            return -p.c_end * (x - p.stroke), p.c_end
        return 0.0, 0.0

    def prv_setpoint(self, t: float) -> float:
        """PRV set pressure at time ``t``: high during the last ``prv_width`` of each period."""
        p = self.params
        phase = (t % p.prv_period) / p.prv_period
        return p.prv_high if phase >= 1.0 - p.prv_width else p.prv_low

    def _advance_prv(self, dt: float) -> None:
        p = self.params
        i = len(self.state_names) - 1
        target = (self._prv_override(self.t) if self._prv_override is not None
                  else self.prv_setpoint(self.t))
        self._s[i] = target + (self._s[i] - target) * math.exp(-dt / p.prv_tau)

    def _left_force(self, s: Sequence[float], x: float) -> float:
        """Hydraulic force of the left cylinder against extension [N]."""
        p = self.params
        k = len(self.state_names) - 3
        return s[k] * p.A_C - s[k + 1] * p.A_D

    def _force_output(self, s: Sequence[float]) -> float:
        """F_L as the force gauge reads it."""
        if self.environment == 'free':
            return self.load_force
        x, v = (s[4], s[5]) if self.model == 'full_order' else (s[0], s[1])
        f_stop, _ = self._env_force(x)
        if not self._antagonist:
            return f_stop + self.load_force
        p = self.params
        # rigid coupling: the gauge carries the left cylinder's forces and its inertia
        f_left = self._left_force(s, x) + f_stop + self._friction(v) + self.load_force
        acc = self._accel(s)
        return f_left + p.m_left * acc

    def _friction(self, v: float) -> float:
        return self._fric(v)

    def _accel(self, s: Sequence[float]) -> float:
        """Acceleration of the (coupled) rod for state ``s``."""
        p = self.params
        if self.model == 'full_order':
            x, v = s[4], s[5]
            f_hyd = s[2] * p.A_A - s[3] * p.A_B
        else:
            x, v = s[0], s[1]
            f_hyd = s[2] * p.A_bar
        f_fr = self._friction(v)
        f_stop, _ = self._env_force(x)
        f_end, _ = self._end_force(x)
        mass = p.m
        f = f_hyd - f_fr - f_stop + f_end - self.load_force
        if self._antagonist:
            mass += p.m_left
            f -= self._left_force(s, x) + self._friction(v)
        return f / mass

    # ------------------------------------------------------------------ range checks
    def _report(self, what: str, value: float) -> None:
        """Count an out-of-range step; record (and warn/raise) when an excursion begins."""
        self.violation_steps[what] = self.violation_steps.get(what, 0) + 1
        self._out_now.add(what)
        if what in self._out_prev:
            return
        self.violations.append((self.t, what, value))
        if self.on_violation == 'raise':
            raise RuntimeError(f'HydraulicPlant: {what} = {value:.6g} left the physical range '
                               f'at t = {self.t:.6g} s')
        if self.on_violation == 'warn' and what not in self._warned:
            self._warned.add(what)
            warnings.warn(f'HydraulicPlant: {what} = {value:.6g} left the physical range at '
                          f't = {self.t:.6g} s (every excursion is listed in .violations)',
                          RangeViolation, stacklevel=3)

    def _check_range(self, s: Sequence[float]) -> None:
        """Report states outside the physical range (fast path when all are inside)."""
        p = self.params
        lo_p = -p.p_min_report
        x_lo, x_hi = -p.x_tol_report, p.stroke + p.x_tol_report
        if self.model == 'full_order':
            x = s[4]
            inside = s[2] >= lo_p and s[3] >= lo_p
        else:
            x = s[0]
            inside = -self._pl_max <= s[2] <= self._pl_max
        inside = inside and x_lo <= x <= x_hi
        if self._antagonist:
            k = len(self.state_names) - 3
            inside = inside and s[k] >= lo_p and s[k + 1] >= lo_p
        if inside and abs(s[1 if self.model != 'full_order' else 5]) < 1e3:
            if self._out_now:
                self._out_now = set()
            return
        self._out_prev = self._out_now
        self._out_now = set()
        for name, value in zip(self.state_names, s):
            if not math.isfinite(value):
                raise FloatingPointError(f'HydraulicPlant: state {name} is {value} at '
                                         f't = {self.t:.6g} s')
        if self.model == 'full_order':
            if s[2] < lo_p:
                self._report('p_a', s[2])
            if s[3] < lo_p:
                self._report('p_b', s[3])
        elif not -self._pl_max <= s[2] <= self._pl_max:
            # (C.13): P_A, P_B >= 0 means |P_L| <= P_S
            self._report('p_l', s[2])
        if self._antagonist:
            if s[k] < lo_p:
                self._report('p_c', s[k])
            if s[k + 1] < lo_p:
                self._report('p_d', s[k + 1])
        if not x_lo <= x <= x_hi:
            self._report('x', x)
