import numpy as np
from numpy.testing import assert_allclose

from pwa_plant.pwa.benchmark import (
    compare_at_equal_error,
    nonlinear_zoh,
    rk4_zoh,
    trajectory_error,
)
from pwa_plant.thesis.examples import MSDParams, msd_pwa, msd_rhs


def test_trajectory_error_is_normalised_per_state():
    ref = np.array([[0.0, 0.0], [1.0, 10.0], [2.0, -20.0]])
    x = ref + np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 4.0]])
    assert_allclose(trajectory_error(x, ref), 0.2)          # 4 / 20 beats 0.1 / 2
    assert_allclose(trajectory_error(x, ref, components=[0]), 0.05)


def test_zoh_integrators_agree_on_a_linear_system():
    # x_dot = -x + u: exact sample map e^{-h} x + (1 - e^{-h}) u
    def rhs(t, x, u):
        return -x + u

    u = np.array([[1.0], [0.0], [2.0]])
    h = 0.1
    exact = [0.0]
    for uk in u[:, 0]:
        exact.append(np.exp(-h) * exact[-1] + (1 - np.exp(-h)) * uk)
    assert_allclose(nonlinear_zoh(rhs, [0.0], u, h)[:, 0], exact, rtol=1e-9)
    assert_allclose(rk4_zoh(rhs, [0.0], u, h, substeps=4)[:, 0], exact, rtol=1e-7)


def test_compare_at_equal_error_reports_consistent_figures():
    p = MSDParams()
    dt = 5e-4
    t = dt * np.arange(400)
    u = (10 * np.sin(np.pi * t) + 30 * (t > 0.05))[:, None]
    r = compare_at_equal_error(msd_pwa(p), lambda tt, x, uk: msd_rhs(tt, x, uk[0], p),
                               [0.0, 0.0], u, dt, repeats=1)
    assert r['n_steps'] == 400 and r['pwa_switches'] >= 1
    # the nonlinear run chosen is at least as accurate as the PWA model, which is not exact
    assert r['nl_error'] <= r['pwa_error']
    assert 1e-4 < r['pwa_error'] < 0.5
    assert r['rk4_error'] < 1e-8
    assert_allclose(r['speedup'], r['nl_cost'] / r['pwa_cost'])
    assert r['ladder'][-1][0] == r['nl_rtol']
