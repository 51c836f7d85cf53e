"""Gain design and stability analysis (issue 6; thesis Ch. 3.5 and 4, Papers B, D, E).

ROS-free (numpy, scipy, python-control, cvxpy + Clarabel). Modules:

Generic (any linear model or ``PWASystem``; they never import the hydraulic modules,
``test/test_workspace.py`` checks it):

- :mod:`.models` — :class:`~.models.AffineModel` (``x_dot = A x + B w + f`` with the
  extended form (1.22)/(E.26));
- :mod:`.placement` — pole placement for any ``(A, B)``, integral action for any
  ``(A, B, C)``, closing a loop through a saturation into a ``PWASystem``;
- :mod:`.lmi` — piecewise-quadratic Lyapunov SDPs (1.27)-(1.29) on any ``PWASystem``
  (optionally over an operating box);
- :mod:`.analysis` — poles seen from ``r`` to ``y``, zeros, DC gain, -3 dB bandwidth, the
  pole-zero and Bode plots (Figs. 4.1, E.3, E.4).

The thesis' hydraulic designs, thin users of the generic ones:

- :mod:`.hydraulic_models` — the Paper E closed loops (E.19)-(E.35) built from
  ``pwa_plant.hydraulics.load_params`` and an :class:`~.hydraulic_models.OperatingPoint`
  (printed E.3.5 or derived). (The tunnel-diode loop (B.13)-(B.18) is
  ``diode_circuit.pwa_model``.)
- :mod:`.hydraulic_placement` — pole placement per mode with reachability, linear and
  nonlinear saturation checks (3.5.2);
- :mod:`.hydraulic_lmi` — the SDP cases with known answers (linear, (1.14), Paper E loops);
- :mod:`.paper_d` — Paper D's loop (D.7)-(D.11) linearised at its steady state.
- :mod:`.optimise` — the least-squares optimisation of Paper D on closed-loop runs (3.5.1,
  (D.15), (D.16), Figs. D.3/D.4).
- :mod:`.lyapunov` — multiple Lyapunov functions (E.36) at periodic switching (4.2, Fig. E.5).
- :mod:`.paper_e` — the Table E.2 report; :mod:`.studies` — the reproduce entries;
  :mod:`.cli` — the ``design`` command.

Submodules are imported on use (``from pwa_controller.design import lmi``) so that
``import pwa_controller`` stays light.
"""

__all__ = ['analysis', 'cli', 'hydraulic_lmi', 'hydraulic_models', 'hydraulic_placement', 'lmi',
           'lyapunov', 'models', 'optimise', 'paper_d', 'paper_e', 'placement', 'studies']
