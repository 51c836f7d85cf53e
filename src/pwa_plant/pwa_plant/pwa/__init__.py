"""The PWA systems core: piecewise affine functions, cells, simulation, hybrid automata.

ROS-free (numpy and scipy only); every other package builds its PWA models on it.

- :mod:`.piecewise` — :class:`PiecewiseAffine1D` (tables of cells ``k v + d``);
- :mod:`.system` — :class:`Cell`, :class:`PWASystem` (1.16) with partition / continuity checks
  and the Lyapunov matrices of (1.22)-(1.26); :func:`slab_cells` (B.21)-(B.26),
  :func:`grid_system` (cells as combinations of 1-D cuts);
- :mod:`.linearise` — tangent (2.18)-(2.21) and secant (2.22) cells in one and two variables,
  automatic breakpoints, per-cell error reports;
- :mod:`.simulate` — exact per-cell ZOH simulation (:func:`simulate_pwa`, :class:`PWAStepper`)
  and the solve_ivp reference (:func:`simulate_pwa_ivp`); its parts: :mod:`.stepping`
  (the stepper), :mod:`.crossing` (first-crossing search), :mod:`.bulk` (in-cell bulk
  advance), :mod:`.faces` (faces, domain, next cell);
- :mod:`.cutting` — a Python nonlinear model (named 1-D characteristics) cut into a model
  file; :mod:`.cli` — the ``pwa`` command;
- :mod:`.modelfile` — model files (YAML, versioned): :func:`load_model`, :func:`save_model`,
  :class:`PWAModel` (names, units, domain, sources; cells or a grid of 1-D characteristics);
- :mod:`.automaton` — :class:`HybridAutomaton` (1.3) with Zeno detection;
- :mod:`.benchmark` — PWA against nonlinear simulation cost at equal error.

The thesis' examples, studies and plots are not here: they replay the thesis *with* this core
and live in :mod:`pwa_plant.thesis` (``test/test_workspace.py`` checks that nothing here
imports them, nor matplotlib or rclpy).
"""

import importlib
from typing import Any

#: public name -> the submodule that defines it; imported on first use (PEP 562), so that
#: ``from pwa_plant.pwa import PiecewiseAffine1D`` (a node's start-up) costs numpy only,
#: not scipy.signal / scipy.integrate (about 1-2 s per process on the project's VM)
_SOURCES = {
    'Edge': 'automaton',
    'HybridAutomaton': 'automaton',
    'HybridResult': 'automaton',
    'Mode': 'automaton',
    'AffinePiece': 'linearise',
    'CellError': 'linearise',
    'PiecewiseAffine2D': 'linearise',
    'error_report': 'linearise',
    'secant_breakpoints': 'linearise',
    'secant_linearise': 'linearise',
    'secant_linearise_2d': 'linearise',
    'tangent_linearise': 'linearise',
    'tangent_linearise_2d': 'linearise',
    'Characteristic': 'modelfile',
    'PWAModel': 'modelfile',
    'Variable': 'modelfile',
    'load_model': 'modelfile',
    'save_model': 'modelfile',
    'PiecewiseAffine1D': 'piecewise',
    'OUTCOMES': 'simulate',
    'PWAResult': 'simulate',
    'PWAStepper': 'simulate',
    'simulate_pwa': 'simulate',
    'simulate_pwa_ivp': 'simulate',
    'Cell': 'system',
    'ContinuityReport': 'system',
    'Equilibrium': 'system',
    'PartitionReport': 'system',
    'PWASystem': 'system',
    'equilibria': 'system',
    'grid_system': 'system',
    'shift_to_equilibrium': 'system',
    'slab_cells': 'system',
}

__all__ = list(_SOURCES)


def __getattr__(name: str) -> Any:
    module = _SOURCES.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(importlib.import_module(f'.{module}', __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_SOURCES))

