"""Topics of the ``hydraulic_plant`` node (scheme and protocol: :mod:`pwa_runtime.topics`).

``measurement`` (output) [std_msgs/msg/Float64MultiArray] — ``k`` [1], ``t`` [s], ``run``
[1], then ``pwa_plant.hydraulics.MEASUREMENT_FIELDS`` with their SI units: ``x`` [m],
``x_dot`` [m/s], ``p_a`` [Pa], ``p_b`` [Pa], ``p_l`` [Pa], ``f_l`` [N], ``spool`` [1]
(through the sensor models: quantisation, noise).

``/clock`` (output) [rosgraph_msgs/msg/Clock] — simulated time of step k.

``run_status`` (output) — :data:`pwa_runtime.topics.RUN_STATUS`, the end-of-run signal.

``command`` (input) — :data:`COMMAND`, the declared lockstep command layout
(:func:`pwa_runtime.topics.command_topic`, the same labels the controller publishes) with
``u`` in [-1, 1], the range the valve can apply; anything else is rejected and counted.

Ranges (every field a receiver accepts; a value outside is rejected like a NaN). The
bounds cover every parameter set (``paper_c``/``paper_d``/``paper_e``: stroke 0.2 m, supply
P_S = 100 bar, pwa_plant/data) and ideal sensors (``sensors: false``, no A/D clipping):
"""

from __future__ import annotations

from pwa_runtime.topics import CLOCK_TOPIC, RUN_STATUS, command_topic, lockstep_topic

from .hydraulics.sensors import MEASUREMENT_FIELDS, MEASUREMENT_UNITS

__all__ = ['CLOCK_TOPIC', 'COMMAND', 'MEASUREMENT', 'MEASUREMENT_RANGES', 'RUN_STATUS',
           'TOPICS']

_STROKE = 0.2     # m, cylinder stroke of every parameter set (HydraulicParams.stroke)
_P_S = 100e5      # Pa, supply pressure of every parameter set (HydraulicParams.P_S)

MEASUREMENT_RANGES = (
    # x: the stroke 0..0.2 m, +-25 % margin (end stops are springs; the potentiometer
    # reads 0..0.25 m, Table F.2/F.3)
    (-0.25 * _STROKE, 1.25 * _STROKE),
    # x_dot: 10x the rig's virtual +-1 m/s channel (sensors.DEFAULT_RANGES)
    (-10.0, 10.0),
    # p_a, p_b: 0..supply; margin -P_S/2 below (ideal model transients, sensor noise) and up
    # to 2.5 P_S = the transducers' 250 bar range (sensors.DEFAULT_RANGES)
    (-0.5 * _P_S, 2.5 * _P_S),
    (-0.5 * _P_S, 2.5 * _P_S),
    # p_l = p_a - p_b
    (-3.0 * _P_S, 3.0 * _P_S),
    # f_l: the HBM S9M/20 kN gauge (Table F.2), x2 margin (impacts on the hard stop with
    # ideal sensors; P_S A_A = 13 kN is the largest static cylinder force)
    (-40e3, 40e3),
    # spool: normalised opening +-1 (the monitor's -100..100 %, Table F.3); with ideal
    # sensors the full-order valve overshoots to +-1.09 on a full +-1 step: 50 % margin
    (-1.5, 1.5),
)

MEASUREMENT = lockstep_topic(
    'measurement', MEASUREMENT_FIELDS, MEASUREMENT_UNITS,
    'Rig measurement of step k through the sensor models (SI units; p_l = p_a - p_b).',
    ranges=MEASUREMENT_RANGES)

#: the command the plant reads: u is the normalised valve opening, |u| <= 1
#: (HydraulicPlant.step, the servo valve's input range)
COMMAND = command_topic((-1.0, 1.0), '1', 'Valve command of step k (normalised opening).')

TOPICS = (MEASUREMENT, RUN_STATUS)
