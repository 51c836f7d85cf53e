"""The simulated tunnel-diode rig behind the ``diode_rig`` node (ROS-free).

:class:`DiodeRig` holds the circuit model (by default the smooth physical diode of
:mod:`diode_circuit.physical_diode`, the rig's truth; or the identified polynomial, both
with a stiff solver; or the PWA model exact per cell), the rig's input stage and its
measurement, as the plant of the lockstep protocol: ``measure()`` gives
``diode_circuit.topics.MEASUREMENT_FIELDS`` of the current step, ``step(u, dt)`` holds the
input for one period.

Input sources
-------------
``'command'``
    closed loop: the command of the controller node is applied, clipped to
    ``[u_min, u_max]`` (``u_min = 0`` is the rig's positive-only output of B.6.3); the
    reference pulse train ``r(t)`` of Table B.5 is published in the measurement for the
    controller's ``reference_field``.
``'pulse'``
    open loop: the bipolar pulse train of A.6 (:func:`diode_circuit.experiments.pulse_train`).
``'sine'``
    open loop: ``offset - amplitude cos(2 pi f t)``, the sweep of A.5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .circuit import CircuitPlant, load_circuit
from .closed_loop import reference_pulse
from .diode import DIODE_MODELS, diode_model
from .experiments import pulse_train

__all__ = ['RIG_SOURCES', 'DiodeRig', 'RigSettings']

RIG_SOURCES = ('command', 'pulse', 'sine')


@dataclass(frozen=True)
class RigSettings:
    """Settings of :class:`DiodeRig` (the node's parameters, same names)."""

    circuit: str = 'V.3'            # component set, data/components.yaml
    model: str = 'physical'         # diode.DIODE_MODELS: the smooth truth (default), identified
    #                                 (2.7), Table B.6, its continuous variant
    source: str = 'command'         # one of RIG_SOURCES
    reference: float = 0.2          # V, pulse amplitude of r (Table B.5: 0.025, 0.2, 0.5)
    reference_width: float = 0.5    # 1, Table B.5
    reference_period: float = 0.2   # s, not printed (closed_loop.REF_PERIOD)
    offset: float = 5.0             # V, open-loop sources (A.5, A.6)
    amplitude: float = 5.0          # V
    width: float = 0.32             # 1, pulse width (Table A.5)
    period: float = 0.1             # s, pulse period (not printed; experiments.PULSE_PERIOD)
    frequency: float = 10.0         # Hz, sine source (A.5)
    u_min: float = -1000.0          # V, input clip (0 = positive only, B.6.3)
    u_max: float = 1000.0           # V
    noise: tuple[float, float] = (0.0, 0.0)   # V, A: std of the x1, x2 measurement noise
    seed: int = 0

    def __post_init__(self) -> None:
        if self.source not in RIG_SOURCES:
            raise ValueError(f'RigSettings: source = {self.source!r}; one of {RIG_SOURCES}')
        if not self.u_min < self.u_max:
            raise ValueError(f'RigSettings: u_min = {self.u_min!r} V must be below '
                             f'u_max = {self.u_max!r} V')
        if len(self.noise) != 2 or any(not (math.isfinite(n) and n >= 0) for n in self.noise):
            raise ValueError(f'RigSettings: noise = {self.noise!r} must be two finite '
                             'standard deviations >= 0 (x1 [V], x2 [A])')
        if self.source == 'sine' and not self.frequency > 0:
            raise ValueError(f'RigSettings: frequency = {self.frequency!r} Hz must be > 0')


class DiodeRig:
    """The rig: circuit model + input stage + measurement (see the module docstring)."""

    def __init__(self, settings: RigSettings = RigSettings()) -> None:
        s = settings
        self.settings = s
        circuit = load_circuit(s.circuit)
        if s.model not in DIODE_MODELS:
            raise ValueError(f'DiodeRig: model = {s.model!r}; one of {DIODE_MODELS}')
        if s.model in ('physical', 'polynomial'):
            self.plant = CircuitPlant(circuit, diode_model(s.model))
        else:
            from .pwa_model import PWAPlant
            self.plant = PWAPlant(circuit, diode_model(s.model))
        self.circuit = circuit
        self._ref = reference_pulse(s.reference, s.reference_width, s.reference_period)
        if s.source == 'pulse':
            self._src, _ = pulse_train(s.offset, s.amplitude, s.width, s.period)
        elif s.source == 'sine':
            w = 2 * math.pi * s.frequency
            self._src = lambda t: s.offset - s.amplitude * math.cos(w * t)
        else:
            self._src = None
        self._rng = np.random.default_rng(s.seed)
        self.t = 0.0
        self.k = 0
        self.u_applied = 0.0

    @property
    def closed_loop(self) -> bool:
        return self._src is None

    def reference(self, t: float | None = None) -> float:
        """``r`` at ``t`` (default: now) [V]; 0 in open loop."""
        if not self.closed_loop:
            return 0.0
        return float(self._ref(self.t if t is None else t))

    def source(self, t: float | None = None) -> float:
        """Open-loop input at ``t`` (default: now) [V]; 0 in closed loop."""
        if self._src is None:
            return 0.0
        return float(self._src(self.t if t is None else t))

    def measure(self) -> np.ndarray:
        """``(x1, x2, r, u_src)`` of the current step (noise from the rig's own generator)."""
        x = self.plant.state
        n = self.settings.noise
        x1 = x[0] + (self._rng.normal(0.0, n[0]) if n[0] else 0.0)
        x2 = x[1] + (self._rng.normal(0.0, n[1]) if n[1] else 0.0)
        return np.array([x1, x2, self.reference(), self.source()])

    def step(self, u: float, dt: float) -> np.ndarray:
        """Hold the input for ``dt``: the command ``u`` (clipped) in closed loop, the
        source otherwise (``u`` ignored). Returns the new state ``(x1, x2)``."""
        if self.closed_loop:
            if not math.isfinite(u):
                raise ValueError(f'DiodeRig.step: command u = {u!r} V is not finite')
            v = min(max(float(u), self.settings.u_min), self.settings.u_max)
        else:
            v = self.source()
        self.u_applied = v
        x = self.plant.step(v, dt)
        self.k += 1
        self.t = self.k * dt
        return x
