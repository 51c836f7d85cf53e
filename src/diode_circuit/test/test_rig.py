"""The rig behind the diode_rig node (ROS-free), against the in-process loop."""

from __future__ import annotations

import numpy as np
import pytest

from diode_circuit.circuit import load_circuit
from diode_circuit.closed_loop import make_controller, run_closed_loop
from diode_circuit.diode import load_kappa
from diode_circuit.experiments import pulse_switching
from diode_circuit.node import PARAMS, settings_from
from diode_circuit.rig import DiodeRig, RigSettings
from diode_circuit.topics import MEASUREMENT, MEASUREMENT_FIELDS


def test_rig_closed_loop_is_the_in_process_loop():
    rig = DiodeRig(RigSettings(reference=0.2))
    ctl = make_controller()
    x1 = []
    for _ in range(40):
        y = rig.measure()
        x1.append(y[0])
        rig.step(ctl.step(y[:2], y[0], y[2], 5e-4), 5e-4)
    ref = run_closed_loop(load_circuit(), load_kappa(), 0.2, t_end=0.02)
    np.testing.assert_allclose(x1, ref.x[:40, 0], atol=1e-12)


def test_rig_positive_only_clips_the_command():
    rig = DiodeRig(RigSettings(u_min=0.0))
    rig.step(-5.0, 5e-4)
    assert rig.u_applied == 0.0


def test_rig_pulse_source_switches_like_the_experiment():
    s = RigSettings(source='pulse', offset=5.0, amplitude=5.0, width=0.32, period=0.1)
    rig = DiodeRig(s)
    x0 = pulse_switching(load_circuit(), load_kappa(), 5.0, 5.0, 0.32).x[0]
    rig.plant.reset(x0)
    xs = []
    for _ in range(100):
        rig.step(np.nan, 5e-4)      # u ignored open loop
        xs.append(rig.measure()[0])
    assert max(xs) > 0.4            # switched high by the up pulse (t < 50 ms)
    assert rig.measure()[2] == 0.0  # no reference open loop
    assert rig.source(0.01) == 10.0


def test_bad_settings_refused():
    with pytest.raises(ValueError, match="source = 'ramp'"):
        RigSettings(source='ramp')
    with pytest.raises(ValueError, match='u_min'):
        RigSettings(u_min=1.0, u_max=0.0)
    with pytest.raises(ValueError, match="'noise' needs 2"):
        settings_from(dict(PARAMS.defaults(), noise=[0.0]))
    with pytest.raises(ValueError, match='0.6'):
        PARAMS.check({'reference': 0.6})
    with pytest.raises(ValueError, match='u = nan V'):
        DiodeRig(RigSettings()).step(float('nan'), 5e-4)


def test_topic_fields():
    assert MEASUREMENT.fields == ('k', 't', 'run') + MEASUREMENT_FIELDS
    assert MEASUREMENT.label == 'k,t,run,x1,x2,r,u_src'
    assert MEASUREMENT.range('u_src') == (-20.0, 20.0)
    assert MEASUREMENT.unit('x2') == 'A'
    # the parameter table and RigSettings agree on defaults
    d = PARAMS.defaults()
    assert settings_from(d) == RigSettings()
