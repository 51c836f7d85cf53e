"""The lockstep runtime of the workspace, generic over the plant (no hydraulic or thesis code).

Modules: :mod:`~pwa_runtime.topics` (topic specs, CDR, the protocol's description),
:mod:`~pwa_runtime.lockstep` (step gates, stepper, step join; no ROS),
:mod:`~pwa_runtime.params` (parameter tables), :mod:`~pwa_runtime.node` (node creation, spin
loop, main wrapper), :mod:`~pwa_runtime.stepper` (the generic stepper node),
:mod:`~pwa_runtime.testing` and :mod:`~pwa_runtime.graph_testing` (test helpers).
"""
