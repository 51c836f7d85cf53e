"""Named diode scenarios for the launcher (``pwa_bringup``'s ``scenario`` command).

The launcher turns each into a ``ScenarioRun`` (``pwa_bringup.launcher.SCENARIO_RUNS``):
:func:`scenario_parameters` gives the per-node parameters, :func:`scenario_nodes` the
executables in start order (the stepper ``diode_rig`` last). Closed-loop scenarios run
``diode_rig`` + ``controller`` (``law: state_feedback``) + ``recorder``; open-loop ones
``diode_rig`` + ``recorder``. ``diode_circuit`` may not import ``pwa_bringup``, so the
recorder gets only the settings every scenario shares (``storage``, ``spin``).

=================  ==========================================================================
name               what (thesis)
=================  ==========================================================================
diode-0025         closed loop, r pulse 0.025 V, Table B.5 gains: converges (Fig. B.10)
diode-0200         closed loop, r pulse 0.2 V: limit cycle (Fig. B.11)
diode-0500         closed loop, r pulse 0.5 V: converges after overshoot (Fig. B.12)
diode-unstable     closed loop, r 0.2 V, k_i = -30000: diverges (Fig. B.20), 20 ms
diode-positive     closed loop, r 0.2 V, the rig's positive-only command (B.6.3)
diode-pulse        open loop, pulses 5 V / 5 V offset, 32 % width (Fig. A.12)
diode-sine         open loop, 10 Hz sine, 5 V / 5 V offset (Fig. A.10)
=================  ==========================================================================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .closed_loop import DT, REF_PERIOD, TABLE_B5, LoopGains
from .diode import DIODE_MODELS
from .experiments import PULSE_PERIOD

__all__ = ['DIODE_SCENARIOS', 'DiodeScenario', 'scenario_nodes', 'scenario_parameters']

U_LIMIT = 1000.0   # V: no clip unless the scenario asks for one


@dataclass(frozen=True)
class DiodeScenario:
    """One diode run through the graph."""

    name: str
    description: str
    source: str                     # 'command' (closed loop), 'pulse', 'sine'
    t_end: float                    # s
    reference: float = 0.2          # V
    gains: LoopGains = TABLE_B5
    u_min: float = -U_LIMIT         # V, rig clip
    width: float = 0.32             # pulse source
    frequency: float = 10.0         # sine source


DIODE_SCENARIOS: dict[str, DiodeScenario] = {s.name: s for s in (
    DiodeScenario('diode-0025', 'closed loop, r = 0.025 V: converges (Fig. B.10)', 'command',
                  2 * REF_PERIOD, 0.025),
    DiodeScenario('diode-0200', 'closed loop, r = 0.2 V: limit cycle (Fig. B.11)', 'command',
                  2 * REF_PERIOD, 0.2),
    DiodeScenario('diode-0500', 'closed loop, r = 0.5 V: overshoot, converges (Fig. B.12)',
                  'command', 2 * REF_PERIOD, 0.5),
    DiodeScenario('diode-unstable', 'closed loop, k_i = -30000: diverges (Fig. B.20)',
                  'command', 0.02, 0.2, LoopGains(ki=-30000.0)),
    DiodeScenario('diode-positive', 'closed loop, r = 0.2 V, command >= 0 (B.6.3)', 'command',
                  2 * REF_PERIOD, 0.2, u_min=0.0),
    DiodeScenario('diode-pulse', 'open loop, 5 V pulses on 5 V, 32 % (Fig. A.12)', 'pulse',
                  4 * PULSE_PERIOD),
    DiodeScenario('diode-sine', 'open loop, 10 Hz sine 5 V on 5 V (Fig. A.10)', 'sine', 0.2),
)}


def _get(name: str) -> DiodeScenario:
    if name not in DIODE_SCENARIOS:
        raise ValueError(f'diode scenario {name!r} unknown; have {sorted(DIODE_SCENARIOS)}')
    return DIODE_SCENARIOS[name]


def scenario_nodes(name: str) -> tuple[tuple[str, str, str], ...]:
    """``(package, executable, node name)`` in start order, the stepper last."""
    s = _get(name)
    nodes = [('pwa_bringup', 'recorder', 'recorder')]
    if s.source == 'command':
        nodes.append(('pwa_controller', 'controller', 'controller'))
    nodes.append(('diode_circuit', 'diode_rig', 'diode_rig'))
    return tuple(nodes)


def scenario_parameters(name: str, model: str = 'physical', seed: int | None = None,
                        t_end: float | None = None, real_time_factor: float = 0.0,
                        storage: str = 'mcap', spin: str = 'fast',
                        record_batch: int | None = None,
                        **_ignored: Any) -> dict[str, dict[str, Any]]:
    """Per-node parameters of a diode scenario (checked by the nodes' parameter tables).

    ``model``: a :data:`diode_circuit.diode.DIODE_MODELS` name: ``'physical'`` (the rig's
    smooth true diode, default), ``'polynomial'`` (identified) or ``'pwa'``; the hydraulic
    model names the launcher may pass (``full_order``, ``reduced``) mean the true diode.
    ``record_batch``: batched recording (default
    :data:`pwa_runtime.batching.GRAPH_RECORD_BATCH`; 0 = per message).
    """
    from pwa_runtime.batching import GRAPH_RECORD_BATCH

    s = _get(name)
    batch = GRAPH_RECORD_BATCH if record_batch is None else int(record_batch)
    diode = model if model in DIODE_MODELS else 'physical'
    closed = s.source == 'command'
    rig = {'circuit': 'V.3', 'model': diode, 'source': s.source, 'dt': DT, 'spin': spin,
           'record_batch': batch,
           't_end': float(s.t_end if t_end is None else t_end),
           'seed': int(0 if seed is None else seed),
           'real_time_factor': float(real_time_factor),
           'min_subscribers': 2 if closed else 1}
    if closed:
        rig.update({'reference': s.reference, 'reference_width': 0.5,
                    'reference_period': REF_PERIOD, 'u_min': s.u_min, 'u_max': U_LIMIT})
    else:
        rig.update({'offset': 5.0, 'amplitude': 5.0, 'width': s.width,
                    'period': PULSE_PERIOD, 'frequency': s.frequency})
    out: dict[str, dict[str, Any]] = {'diode_rig': rig,
                                      'recorder': {'storage': storage, 'spin': spin,
                                                   'record_batch': batch}}
    if closed:
        g = s.gains
        out['controller'] = {
            'law': 'state_feedback', 'state_fields': ['x1', 'x2'], 'output_field': 'x1',
            'reference_field': 'r', 'gains': [g.k1, g.k2], 'ki': g.ki, 'ff': 0.0,
            'u_min': -U_LIMIT, 'u_max': U_LIMIT, 'with_setpoint': False, 'dt': DT,
            'spin': spin, 'record_batch': batch}
    return out
