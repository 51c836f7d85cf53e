"""The diode characteristic: Table B.6 (fixed) and the identified polynomial (2.7)."""

from __future__ import annotations

import numpy as np
import pytest

from diode_circuit.diode import (
    DiodePolynomial,
    diode_model,
    load_datasheet,
    load_kappa,
    load_pwa_diode,
    peak_valley,
)
from diode_circuit.physical_diode import load_physical_diode


def test_pwa_characteristic_is_continuous_with_the_misprint_fixed():
    h = load_pwa_diode()
    jump, _ = h.max_jump()
    assert jump < 1e-4            # cells meet at W1..W3 within 0.1 mA
    np.testing.assert_allclose(h.breaks, (0.0411, 0.3252, 0.4342))
    printed = load_pwa_diode(printed=True)
    jump_p, w = printed.max_jump()
    assert w == pytest.approx(0.0411)
    assert jump_p == pytest.approx(0.048 - 0.0048 + 2.8e-5, abs=1e-6)   # 43 mA: ten peaks


def test_pwa_peak_and_valley_near_the_datasheet():
    pv = peak_valley(load_pwa_diode())
    ds = load_datasheet()
    assert pv.peak_v == pytest.approx(0.0411, abs=1e-4)
    assert pv.peak_i == pytest.approx(4.245e-3, abs=1e-5)     # cell II side of W1
    assert pv.valley_v == pytest.approx(0.3252, abs=1e-4)
    assert pv.valley_i == pytest.approx(0.41e-3, abs=1e-5)
    assert abs(pv.peak_i - ds.peak_i) < 0.5e-3 and abs(pv.peak_v - ds.peak_v) < 0.025
    assert abs(pv.valley_i - ds.valley_i) < 0.2e-3 and abs(pv.valley_v - ds.valley_v) < 0.03


def test_identified_polynomial_is_a_tunnel_diode_near_the_datasheet():
    h = load_kappa()
    ds = load_datasheet()
    pv = peak_valley(h)
    assert h(0.0) == 0.0
    assert abs(pv.peak_v - ds.peak_v) < 0.02 and abs(pv.peak_i - ds.peak_i) < 1.0e-3
    assert abs(pv.valley_v - ds.valley_v) < 0.07 and abs(pv.valley_i - ds.valley_i) < 0.3e-3
    # against the smooth characteristic that generated it: the quintic rounds the peak off
    # (3.9 mA at 75 mV against 4.70 mA at 68 mV) and sits within 1 mA everywhere
    truth = load_physical_diode()
    pt = peak_valley(truth)
    assert abs(pv.peak_v - pt.peak_v) < 0.01 and 0.5e-3 < pt.peak_i - pv.peak_i < 1.0e-3
    assert abs(pv.valley_v - pt.valley_v) < 0.02 and abs(pv.valley_i - pt.valley_i) < 0.2e-3
    # negative differential resistance in cell II's range, steeper than the loop needs (B.6)
    assert h.slope(0.2) < -11.0 / 1505.0
    # at the end of the 0-0.5 V fit range the quintic falls short (4.06 against 4.69 mA)
    assert h(ds.forward_v) == pytest.approx(ds.forward_i, abs=0.7e-3)
    v = np.linspace(0, 0.5, 501)
    assert np.max(np.abs(h(v) - truth(v))) < 1.0e-3


def test_polynomial_slope_is_its_derivative():
    h = load_kappa()
    v = np.linspace(0.0, 0.5, 11)
    eps = 1e-6
    np.testing.assert_allclose(h.slope(v), (h(v + eps) - h(v - eps)) / (2 * eps), rtol=1e-6,
                               atol=1e-9)


def test_polynomial_not_through_origin_refused():
    with pytest.raises(ValueError, match=r'kappa_0 = 0\.001'):
        DiodePolynomial((0.001, 0.1, -1.0, 5.0, -10.0, 8.0))
    assert DiodePolynomial((0.0, 0.1, -1.0, 5.0, -10.0, 8.0)).kappa[0] == 0.1
    with pytest.raises(ValueError, match='5 values'):
        DiodePolynomial((0.1, -1.0))
    with pytest.raises(ValueError, match='kind'):
        diode_model('spline')


def test_continuous_variant_meets_exactly_near_the_printed_breaks():
    h = load_pwa_diode(continuous=True)
    assert h.max_jump()[0] < 1e-15
    np.testing.assert_allclose(h.breaks, (0.0411, 0.3252, 0.4342), atol=1.1e-3)
    v = np.linspace(0.0, 0.5, 1001)
    assert np.max(np.abs(h(v) - load_pwa_diode()(v))) < 0.1e-3
    with pytest.raises(ValueError, match='printed'):
        load_pwa_diode(printed=True, continuous=True)
