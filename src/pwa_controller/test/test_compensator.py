"""Dead-zone compensator: it inverts the dead-zone it is built from."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from pwa_controller.compensator import DeadZoneCompensator
from pwa_plant.pwa import PiecewiseAffine1D

# A synthetic, continuous dead-zone used only to test the inversion itself (not thesis data):
# saturation at +-1, dead band +-0.2 with creep slope 0.05.
SYNTH = PiecewiseAffine1D(breaks=(-1.2, -0.2, 0.2, 1.2), slopes=(0.0, 1.0, 0.05, 1.0, 0.0),
                          offsets=(-1.0, 0.19, 0.0, -0.19, 1.0))


def test_synthetic_compensator_is_exact_inverse():
    comp = DeadZoneCompensator(SYNTH)
    u_c = np.linspace(-0.9, 0.9, 3601)
    assert_allclose(SYNTH(comp.apply(u_c)), u_c, atol=1e-12)
    assert_allclose([SYNTH(comp(float(v))) for v in u_c[::37]], u_c[::37], atol=1e-12)
    # three cells, the middle one the steep inverse of the creep slope
    assert_allclose(comp.map.slopes, (1.0, 20.0, 1.0))
    assert_allclose(comp.breaks, (-0.01, 0.01), atol=1e-12)


def test_accepts_object_with_linearised():
    class DZ:
        linearised = SYNTH
    assert_allclose(DeadZoneCompensator(DZ())(0.5), 0.69)


def test_uninvertible_cell_refused():
    flat = PiecewiseAffine1D(breaks=(-0.1, 0.1), slopes=(1.0, 0.0, 1.0),
                             offsets=(0.1, 0.0, -0.1))
    with pytest.raises(ValueError, match='slope 0.0'):
        DeadZoneCompensator(flat)
    with pytest.raises(ValueError, match='cell on each side'):
        DeadZoneCompensator(PiecewiseAffine1D((), (1.0,), (0.0,)))
    with pytest.raises(ValueError, match='PiecewiseAffine1D'):
        DeadZoneCompensator(3.0)
