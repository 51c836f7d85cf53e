"""Thesis replay on top of the generic PWA core :mod:`pwa_plant.pwa`.

The core takes any model; this package holds what replays the thesis with it:

- :mod:`.examples` — the thesis' small examples (1.14), (2.4)-(2.26), Figs. 1.1 and 1.6 as
  ready-made systems (tests, studies and benchmarks use them);
- :mod:`.studies` — the ``reproduce`` entries ``fig-1.5``, ``fig-2.9``, ``fig-1.6`` (with
  their plots);
- :mod:`.benchmark` — the mass-spring-damper cost comparison (``reproduce bench-pwa``).

Nothing under :mod:`pwa_plant.pwa` imports this package (``test/test_workspace.py``).
"""
