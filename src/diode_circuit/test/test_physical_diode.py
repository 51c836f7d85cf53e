"""The smooth physical diode (the rig's truth): form, fit and the numbers it gives."""

from __future__ import annotations

import numpy as np
import pytest

from diode_circuit.circuit import load_circuit
from diode_circuit.diode import diode_model, load_datasheet, peak_valley
from diode_circuit.experiments import pulse_switching
from diode_circuit.physical_diode import (
    V_CLIP,
    TunnelDiode,
    fit_residuals,
    fit_tunnel_diode,
    load_physical_diode,
)
from diode_circuit.rig import DiodeRig, RigSettings
from diode_circuit.studies import static_thresholds


def test_passes_the_origin_and_slope_is_its_derivative_everywhere():
    h = load_physical_diode()
    assert h(0.0) == 0.0
    v = np.concatenate([np.linspace(-0.3, 0.6, 91), [V_CLIP - 1e-3, V_CLIP + 1e-3, 2.0]])
    eps = 1e-7
    num = (np.asarray(h(v + eps)) - np.asarray(h(v - eps))) / (2 * eps)
    np.testing.assert_allclose(h.slope(v), num, rtol=1e-5, atol=1e-9)
    # C1 at 0 (reverse-bias line) and continuous at V_CLIP (tangent continuation)
    assert h.slope(-1e-9) == pytest.approx(h.slope(1e-9), rel=1e-6)
    assert h(V_CLIP + 1e-9) == pytest.approx(h(V_CLIP - 1e-9), rel=1e-6)
    assert np.isfinite(h(50.0)) and h(-5.0) == pytest.approx(-5.0 * h.slope0)


def test_stored_values_are_the_fit():
    fitted, stored = fit_tunnel_diode(), load_physical_diode()
    for name in ('ip', 'vp', 'i_s'):
        assert getattr(fitted, name) == pytest.approx(getattr(stored, name), rel=1e-5)
    assert fitted.vv == stored.vv == load_datasheet().valley_v and stored.n == 1.0


def test_fit_meets_datasheet_and_table_b6_within_the_sources_disagreement():
    h = load_physical_diode()
    r = fit_residuals(h)
    # data sheet and Table B.6 differ by 0.2 mA near the valley: no residual beyond that
    assert np.max(np.abs(r)) < 0.21e-3
    ds = load_datasheet()
    pv = peak_valley(h)
    assert pv.peak_v == pytest.approx(ds.peak_v, abs=0.004)       # 68.2 mV against 65 mV
    assert pv.peak_i == pytest.approx(ds.peak_i, abs=0.02e-3)     # 4.70 mA
    assert pv.valley_v == pytest.approx(0.393, abs=0.002)
    assert pv.valley_i == pytest.approx(0.305e-3, abs=0.01e-3)
    assert h(ds.forward_v) == pytest.approx(ds.forward_i, abs=0.02e-3)
    # A.6's "offset 4.1 V ... middle of the hysteresis": data sheet 7.1 / 1.25 V
    up, down = static_thresholds(h)
    assert up == pytest.approx(7.12, abs=0.01) and down == pytest.approx(0.85, abs=0.01)
    assert 3.9 < 0.5 * (up + down) < 4.1


def test_table_a5_printed_settings_on_the_true_diode():
    """Figs. A.14/A.15: at amplitude 3.4 V, offset 4.1 V the circuit does not switch (both
    widths); at 5 V / 5 V and 32 % it does (A.12)."""
    p, h = load_circuit(), load_physical_diode()
    assert pulse_switching(p, h, 5.0, 5.0, 0.32).success
    for width in (0.32, 0.18):
        r = pulse_switching(p, h, 4.1, 3.4, width)
        assert not r.success and all(r.switched[0::2])   # the down pulse is what fails
    # the failure is the pulse's length, not the static threshold: at 50 % it switches
    assert pulse_switching(p, h, 4.1, 3.4, 0.5).success


def test_rig_default_truth_is_the_physical_diode():
    assert RigSettings().model == 'physical'
    rig = DiodeRig(RigSettings(source='sine'))
    assert isinstance(rig.plant.diode, TunnelDiode)
    assert isinstance(diode_model('physical'), TunnelDiode)


def test_bad_parameter_is_named():
    with pytest.raises(ValueError, match='vp'):
        TunnelDiode(ip=4.7e-3, vp=-0.065, iv=1e-6, a=10.0)


def test_the_float_fast_path_is_the_same_characteristic():
    """TunnelDiode.scalar (the rig's integrator calls it ~200 times a step) against the numpy
    forms on a grid through reverse bias, the peak, the valley and past V_CLIP."""
    import math

    from diode_circuit.physical_diode import V_CLIP, load_physical_diode

    d = load_physical_diode()
    h, dh = d.scalar()
    for v in np.concatenate([np.linspace(-0.5, 1.6, 4201), [0.0, -0.0, V_CLIP, 1e-9]]):
        ref, slope = float(d(v)), float(d.slope(v))
        assert math.isclose(h(float(v)), ref, rel_tol=1e-13, abs_tol=1e-18), v
        assert math.isclose(dh(float(v)), slope, rel_tol=1e-13, abs_tol=1e-18), v


def test_the_rig_steps_agree_with_and_without_the_fast_path():
    """CircuitPlant on the float path and on the numpy rhs()/jacobian() it unrolls: 100
    steps of a varying input, the same LSODA: the states agree to rounding (3e-12)."""
    from diode_circuit.circuit import CircuitPlant, load_circuit
    from diode_circuit.physical_diode import load_physical_diode

    p, d = load_circuit('V.3'), load_physical_diode()
    fast, ref = CircuitPlant(p, d), CircuitPlant(p, d)
    ref._scalar = None
    assert fast._scalar is not None
    for k in range(100):
        u = 0.3 + 0.25 * np.sin(k / 7.0)
        a, b = fast.step(u, 5e-4), ref.step(u, 5e-4)
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-15)   # 3e-12 seen
