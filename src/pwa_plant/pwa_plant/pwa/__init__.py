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

from .automaton import Edge, HybridAutomaton, HybridResult, Mode
from .linearise import (
    AffinePiece,
    CellError,
    PiecewiseAffine2D,
    error_report,
    secant_breakpoints,
    secant_linearise,
    secant_linearise_2d,
    tangent_linearise,
    tangent_linearise_2d,
)
from .modelfile import Characteristic, PWAModel, Variable, load_model, save_model
from .piecewise import PiecewiseAffine1D
from .simulate import OUTCOMES, PWAResult, PWAStepper, simulate_pwa, simulate_pwa_ivp
from .system import (
    Cell,
    ContinuityReport,
    Equilibrium,
    PartitionReport,
    PWASystem,
    equilibria,
    grid_system,
    shift_to_equilibrium,
    slab_cells,
)

__all__ = [
    'PiecewiseAffine1D',
    'Cell', 'PWASystem', 'PartitionReport', 'ContinuityReport', 'slab_cells', 'grid_system',
    'tangent_linearise', 'secant_linearise', 'secant_breakpoints', 'error_report', 'CellError',
    'AffinePiece', 'PiecewiseAffine2D', 'tangent_linearise_2d', 'secant_linearise_2d',
    'PWAStepper', 'PWAResult', 'simulate_pwa', 'simulate_pwa_ivp', 'OUTCOMES',
    'Mode', 'Edge', 'HybridAutomaton', 'HybridResult',
    'Equilibrium', 'equilibria', 'shift_to_equilibrium',
    'PWAModel', 'Variable', 'Characteristic', 'load_model', 'save_model',
]
