import numpy as np
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from pwa_plant.pwa import secant_breakpoints, simulate_pwa
from pwa_plant.thesis.examples import (
    A1_SWITCHED,
    A2_SWITCHED,
    MSDParams,
    msd_damper,
    msd_pwa,
    msd_rhs,
    switched_system,
)


def growth(system, x0=(1.0, 0.0), t_end=0.5):
    r = simulate_pwa(system, x0, dt=1e-3, t_end=t_end)
    assert r.outcome == 'ok'
    return np.linalg.norm(r.x[-1]) / np.linalg.norm(x0)


def test_switched_system_1_14_subsystems_stable_switching_unstable():
    for A in (A1_SWITCHED, A2_SWITCHED):
        ev = np.linalg.eigvals(A)
        assert_allclose(sorted(ev.imag), [-31.62, 31.62], atol=5e-3)   # -1 ± 31.62j
        assert_allclose(ev.real, [-1.0, -1.0])
    g1 = growth(switched_system(mode=1))
    g2 = growth(switched_system(mode=2))
    assert g1 < 1 and g2 < 1                      # Figs. 1.5a, b: both decay
    # switched (Fig. 1.5c): sqrt(10) e^{-t_q} per quarter turn, 10 quarters in 0.5 s
    gs = growth(switched_system())
    tq = np.pi / (2 * np.sqrt(1000.0))
    assert gs > 1e4
    assert 0.5 * (np.sqrt(10) * np.exp(-tq)) ** 10 < gs < 2 * (np.sqrt(10) * np.exp(-tq)) ** 11
    # the time-reversed one (two unstable foci) converges
    assert growth(switched_system(reverse=True)) < 1e-4


def nonlinear_zoh(u, dt, p=None):
    p = p or MSDParams()
    x = np.zeros(2)
    out = [x]
    for k, uk in enumerate(u):
        x = solve_ivp(msd_rhs, (k * dt, (k + 1) * dt), x, args=(uk, p), rtol=1e-10,
                      atol=1e-12).y[:, -1]
        out.append(x)
    return np.array(out)


def test_msd_three_cell_pwa_2_24_2_26_follows_the_nonlinear_model():
    dt = 1e-2
    t = dt * np.arange(300)
    u = 10 * np.sin(np.pi * t)
    ref = nonlinear_zoh(u, dt)
    pwa = simulate_pwa(msd_pwa(), [0.0, 0.0], u[:, None], dt=dt, n_steps=len(u))
    amp = np.abs(ref).max(axis=0)
    err3 = np.abs(pwa.x - ref).max(axis=0) / amp
    assert amp[1] > 1.0                          # the velocity visits all three cells
    assert {n for _, _, n in pwa.switches} == {'1', '2', '3'}
    assert np.all(err3 < 0.25)                   # three tangents: ~11 % / 14 % off
    assert err3[0] > 0.02                        # ... and visibly so
    # more cells (automatic secant points over the visited range): much closer
    damper = secant_breakpoints(msd_damper, -2.0, 2.0, n_cells=12)
    pwa12 = simulate_pwa(msd_pwa(damper=damper), [0.0, 0.0], u[:, None], dt=dt,
                         n_steps=len(u))
    err12 = np.abs(pwa12.x - ref).max(axis=0) / amp
    assert np.all(err12 < err3 / 5)
