"""The hydraulic PWA model (C.16)-(C.28) at a held command as a PWASystem: checks, and the
same trajectory as the plant's own PWA kernel."""

import pytest
from numpy.testing import assert_allclose

from pwa_plant.hydraulics import HydraulicPlant, load_params
from pwa_plant.hydraulics.pwa_system import pwa_model_at
from pwa_plant.pwa import equilibria, simulate_pwa
from pwa_plant.pwa.cli import main
from pwa_plant.pwa.modelfile import load_model, save_model


@pytest.fixture(scope='module')
def params():
    return load_params('paper_e')


def test_check_runs_on_the_hydraulic_model(params, tmp_path, capsys):
    m = pwa_model_at(params, 0.3)
    s = m.system
    assert len(s.cells) == 7 * 5 * 4 and s.grid is not None
    assert s.check_partition().ok
    # Tables C.5 and C.6 are continuous secant/tangent chains: the largest jump (Pa/s) is
    # rounding of the 1e9-sized terms of dP_L/dt
    assert s.continuity().max_jump < 1e-6
    p = save_model(m, tmp_path / 'hyd.yaml')
    assert main(['check', str(p), '--max-jump', '1e-6']) == 0
    assert 'partition: ok' in capsys.readouterr().out
    assert load_model(p).system.names == s.names


def test_the_equilibrium_is_the_hard_stop_contact_at_stall_pressure(params):
    eq, = equilibria(pwa_model_at(params, 0.3).system)
    # C_q = 0 at P_S (stall), no friction at rest in the stiction cell (d = 0), so
    # c_stop (x - x_s) = A_bar P_S
    assert eq.cell == 'IV|V|contact' and eq.stable
    assert_allclose(eq.x[2], params.P_S, rtol=1e-9)
    assert_allclose(eq.x[0], params.x_s + params.A_bar * params.P_S / params.c_stop,
                    rtol=1e-9)
    eq, = equilibria(pwa_model_at(params, -0.3).system)
    assert eq.x[0] < 0 and eq.x[2] == pytest.approx(-params.P_S, rel=1e-9)   # end stop at 0


@pytest.mark.parametrize('u', [0.3, -0.3, 0.02])
def test_same_trajectory_as_the_pwa_kernel(params, u):
    s = pwa_model_at(params, u).system
    plant = HydraulicPlant(params, model='pwa', environment='hard_stop', x0=[0.05, 0.0, 0.0])
    r = simulate_pwa(s, plant.state, dt=5e-4, n_steps=400)
    for _ in range(400):
        plant.step(u, 5e-4)
    assert r.outcome == 'ok'
    # the kernel integrates with the second-order ROS2 / trapezoid, the PWASystem exactly
    assert_allclose(r.x[-1, 0], plant.state[0], atol=2e-6)
    assert_allclose(r.x[-1, 1], plant.state[1], atol=1e-5)
    assert_allclose(r.x[-1, 2], plant.state[2], rtol=1e-4, atol=1e3)
