"""Any PWA model file as a lockstep plant (no ROS): the core of the ``pwa_model_plant`` node.

:class:`ModelPlant` holds a :class:`pwa_plant.pwa.PWAModel` and steps it exactly per cell
(:class:`pwa_plant.pwa.PWAStepper`: one zero-order-hold step of ``dt`` holding the input);
it has the ``step(u, dt)`` / ``measure()`` interface of :class:`pwa_runtime.lockstep.Stepper`.

* **Measurement**: the model's outputs (``y = C_q x + g_q`` of the active cell, names and
  units from the model file; a model without ``outputs`` measures its states), plus
  optional Gaussian noise per output. A measurement is taken before the command of its step
  is known, so an output with feedthrough (``D != 0`` in some cell) is refused.
* **Input**: the command's one value ``u`` drives one model input (``input``; the model's
  only input by default). A model with several inputs holds the others at constant values
  (``held``, one per input in model order; the entry of the driven input is ignored).
* **Domain**: a step that leaves the model's declared domain, or a command outside the
  driven input's domain, ends the run: :class:`PlantStopped` carries the stepper's typed
  outcome (``left_domain``, ``sliding``, ``chattering``) and message (for a command: the
  input's name, the value and the domain), and every later step raises it again. The plant
  never runs on outside its model.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .pwa import PWAModel, PWAStepper

__all__ = ['ModelPlant', 'PlantStopped']


class PlantStopped(RuntimeError):
    """The PWA run ended (``outcome`` one of ``left_domain``, ``sliding``, ``chattering``)."""

    def __init__(self, outcome: str, message: str) -> None:
        super().__init__(f'{outcome}: {message}')
        self.outcome = outcome


def _fmt(v) -> str:
    return '[' + ', '.join(f'{float(a):.6g}' for a in np.ravel(v)) + ']'


class ModelPlant:
    """A :class:`PWAModel` stepped exactly, with named outputs (see the module docstring).

    Parameters
    ----------
    model : PWAModel
    x0 : sequence of float or mapping name -> float, optional
        Initial state (default: zeros); a mapping may leave states out (0). Must lie in the
        model's domain.
    input : str, optional
        The model input the command drives ('' or None: the only input).
    held : sequence of float, optional
        Values of every model input, in model order, for the inputs the command does not
        drive (default: zeros; also the driven input's value before the first command).
    noise : sequence of float, optional
        Standard deviation of the noise added to each output (default: none).
    seed : int
        Seed of the noise generator.
    """

    def __init__(self, model: PWAModel, x0=None, input: str | None = None,
                 held: Sequence[float] | None = None, noise: Sequence[float] | None = None,
                 seed: int = 0) -> None:
        sys_ = model.system
        self.model = model
        where = f'model {model.name!r}'
        if sys_.n_u < 1:
            raise ValueError(f'{where} has no input: a lockstep plant needs one the command '
                             'can drive')
        names = [v.name for v in model.inputs]
        if not input:
            if len(names) != 1:
                raise ValueError(f'{where} has {len(names)} inputs {names}: name the one the '
                                 "command drives (parameter 'input')")
            input = names[0]
        if input not in names:
            raise ValueError(f"{where}: no input named {input!r} (parameter 'input'); "
                             f'inputs are {names}')
        self.input = input
        self.j = names.index(input)
        held = np.zeros(sys_.n_u) if held is None or len(held) == 0 else np.asarray(held, float)
        if held.shape != (sys_.n_u,):
            raise ValueError(f"{where}: 'held' needs {sys_.n_u} values (one per input "
                             f'{names}), got {held.size}')
        self.u = held.copy()
        self._x0 = self._initial_state(x0)
        for c in sys_.cells:
            if np.any(c.D != 0.0):
                row = int(np.argwhere(c.D != 0.0)[0, 0])
                raise ValueError(f'{where}: output {self.output_names[row]!r} has feedthrough '
                                 f'D != 0 in cell {c.name!r}; a lockstep measurement is taken '
                                 'before the command of its step, so it cannot depend on it')
        n_y = sys_.cells[0].C.shape[0]
        if len(self.output_names) != n_y:
            raise ValueError(f'{where}: {len(self.output_names)} output names for {n_y} '
                             'outputs')
        self.noise = np.zeros(n_y) if noise is None or len(noise) == 0 \
            else np.asarray(noise, float)
        if self.noise.shape != (n_y,) or np.any(self.noise < 0) \
                or not np.all(np.isfinite(self.noise)):
            raise ValueError(f"{where}: 'noise' needs {n_y} standard deviations >= 0 (one "
                             f'per output {list(self.output_names)}), got {_fmt(self.noise)}')
        self.rng = np.random.default_rng(int(seed))
        self.stepper = PWAStepper(sys_, self._x0)
        self.stepper.q = self.stepper._initial_cell(self.u)

    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of the measured outputs (the model's outputs, else its states)."""
        outs = self.model.outputs or self.model.states
        return tuple(v.name for v in outs)

    @property
    def output_units(self) -> tuple[str, ...]:
        """Units of the measured outputs."""
        outs = self.model.outputs or self.model.states
        return tuple(v.unit or '1' for v in outs)

    def _initial_state(self, x0) -> np.ndarray:
        m = self.model
        sys_ = m.system
        names = [v.name for v in m.states]
        where = f'model {m.name!r}'
        if x0 is None or (not isinstance(x0, Mapping) and len(x0) == 0):
            x = np.zeros(sys_.n_x)
        elif isinstance(x0, Mapping):
            unknown = sorted(set(x0) - set(names))
            if unknown:
                raise ValueError(f'{where}: x0 names unknown states {unknown}; states are '
                                 f'{names}')
            x = np.array([float(x0.get(n, 0.0)) for n in names])
        else:
            x = np.asarray(x0, float).reshape(-1)
            if x.shape != (sys_.n_x,):
                raise ValueError(f'{where}: x0 needs {sys_.n_x} values (states {names}), got '
                                 f'{x.size}')
        if not np.all(np.isfinite(x)):
            raise ValueError(f'{where}: x0 = {_fmt(x)} is not finite')
        if sys_.domain is not None:
            for i, n in enumerate(names):
                lo, hi = sys_.domain[i]
                if not lo <= x[i] <= hi:
                    raise ValueError(f'{where}: x0 {n} = {x[i]:g} lies outside the domain '
                                     f'[{lo:g}, {hi:g}]')
        return x

    @property
    def x(self) -> np.ndarray:
        """The current state."""
        return self.stepper.x

    def step(self, u: float, dt: float) -> None:
        """Hold the command ``u`` on the driven input for ``dt`` s (exact per cell).

        Raises :class:`PlantStopped` when the run leaves the domain (or slides, chatters),
        and on every step after that.
        """
        st = self.stepper
        if st.outcome != 'ok':
            raise PlantStopped(st.outcome, st.message)
        u = float(u)
        if not np.isfinite(u):
            raise ValueError(f'{self.input} = {u} is not finite')
        if st._u_lo is not None and not st._u_lo[self.j] <= u <= st._u_hi[self.j]:
            # the stepper would stop here too (naming u[j]); say it with the model's names
            var = self.model.inputs[self.j]
            lo, hi = self.model.system.domain[self.model.system.n_x + self.j]
            st.outcome = 'left_domain'
            st.message = (f'left_domain at t = {st.t:.6g} s: the command {var.name} = {u:.6g}'
                          f'{" " + var.unit if var.unit else ""} lies outside the domain of '
                          f'input {var.name!r} [{lo:.6g}, {hi:.6g}] (the model holds no '
                          'dynamics there)')
            raise PlantStopped(st.outcome, st.message)
        self.u[self.j] = u
        st.step(self.u, dt)
        if st.outcome != 'ok':
            raise PlantStopped(st.outcome, st.message)

    def measure(self) -> np.ndarray:
        """The outputs of the current state (``C_q x + g_q``), with noise if configured."""
        c = self.model.system.cells[self.stepper.q]
        y = c.C @ self.stepper.x + c.g
        if self.noise.any():
            y = y + self.noise * self.rng.standard_normal(y.size)
        return y
