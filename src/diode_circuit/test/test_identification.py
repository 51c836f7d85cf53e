"""Identification as in A.4 / B.4 on the simulated rig."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import signal

from diode_circuit.diode import load_kappa
from diode_circuit.identification import (
    bin_average,
    datasheet_error,
    identify,
    load_runs,
    lowpass,
    measure_run,
)
from diode_circuit.physical_diode import load_physical_diode


def test_fir_of_a4_passes_the_10hz_run_and_blocks_above():
    _, rig = load_runs()
    taps = signal.firwin(rig.fir_order + 1, 30.0, fs=rig.sample_rate)
    _, resp = signal.freqz(taps, worN=[10.0, 20.0, 60.0], fs=rig.sample_rate)
    np.testing.assert_allclose(np.abs(resp[:2]), 1.0, atol=0.005)
    assert np.abs(resp[2]) < 0.01
    # delay compensated: a 10 Hz sine comes out in phase
    t = np.arange(4000) / rig.sample_rate
    x = np.sin(2 * np.pi * 10 * t)
    y = lowpass(x, rig.sample_rate, 30.0, rig.fir_order)
    np.testing.assert_allclose(y, x[rig.fir_order // 2: rig.fir_order // 2 + y.size],
                               atol=0.005)
    with pytest.raises(ValueError, match='cutoff'):
        lowpass(x, rig.sample_rate, 1500.0)


def test_bin_average_1mv():
    v = np.array([0.0004, 0.0006, 0.0015, 0.0019, 0.2])
    i = np.array([1.0, 3.0, 5.0, 7.0, 9.0])
    vb, ib = bin_average(v, i, 1e-3, (0.0, 0.005))
    np.testing.assert_allclose(vb, [0.0005, 0.0017])
    np.testing.assert_allclose(ib, [2.0, 6.0])


def test_identification_recovers_the_generating_polynomial():
    runs, rig = load_runs()
    h = load_kappa()
    res = identify(h, runs['EM.1'], rig, trials=2)
    # two systematic errors of the method: the zero shift overshoots by the part of the range
    # the lagging sweep never reaches (~7 mV), and the 3 f cut-off removes the current's
    # harmonics above the third; with the thesis' settings < 0.75 mA in all
    assert res.max_error(h) < 0.75e-3
    assert res.shift == pytest.approx(rig.voltage_bias, abs=0.01)
    # without bias and noise, a sweep reaching 0 V and a cut-off above the fifth harmonic,
    # the same pipeline recovers the polynomial to within 0.05 mA
    clean = dataclasses.replace(rig, voltage_noise=0.0, current_noise=0.0, voltage_bias=0.0,
                                adc_bits=24, cutoff_per_frequency=6.0)
    run = dataclasses.replace(runs['EM.1'], integrator=2000.0)
    res_c = identify(h, run, clean, trials=1)
    assert res_c.max_error(h) < 0.05e-3
    np.testing.assert_allclose(res_c.polynomial.kappa, h.kappa, rtol=0.05)


def test_stored_kappa_is_what_the_pipeline_gives():
    # data/diode_kappa.yaml's provenance: EM.1 chosen by the data-sheet criterion
    runs, rig = load_runs()
    res = identify(load_physical_diode(), runs['EM.1'], rig)
    np.testing.assert_allclose(res.polynomial.kappa, load_kappa().kappa, rtol=1e-6)
    em3 = identify(load_physical_diode(), runs['EM.3'], rig, trials=1)
    assert datasheet_error(res.polynomial) < datasheet_error(em3.polynomial)


def test_unstable_integrator_refused():
    runs, rig = load_runs()
    slow = dataclasses.replace(rig, loop_rate=2000.0)
    with pytest.raises(ValueError, match='integrator 5000'):
        measure_run(load_physical_diode(), runs['EM.3'], slow, np.random.default_rng(0))
