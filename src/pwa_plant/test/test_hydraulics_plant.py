"""The rig models: physics facts, hard stop, convergence, range reports, sensors."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from pwa_plant.hydraulics import (
    DT,
    MEASUREMENT_FIELDS,
    HydraulicPlant,
    RangeViolation,
    SensorConfig,
    load_params,
)
from pwa_plant.hydraulics.plant import _sroot

P = load_params('paper_e')
IX = {f: i for i, f in enumerate(MEASUREMENT_FIELDS)}


def run(plant, u, n):
    out = np.empty((n, len(MEASUREMENT_FIELDS)))
    for k in range(n):
        plant.step(u(k * DT) if callable(u) else u, DT)
        out[k] = plant.true_output()
    return out


def test_contract_names():
    assert MEASUREMENT_FIELDS == ('x', 'x_dot', 'p_a', 'p_b', 'p_l', 'f_l', 'spool')
    plant = HydraulicPlant(P, model='full_order', environment='hard_stop', sensors=None,
                           seed=0, x0=None)
    plant.step(0.0, DT)
    assert plant.t == pytest.approx(DT)
    assert plant.measure().shape == (7,) and plant.state.shape == (6,)
    plant.reset()
    assert plant.t == 0.0


@pytest.mark.parametrize('model', ['full_order', 'reduced', 'pwa'])
def test_hard_stop_holds_stall_force(model):
    # u > 0 into the stop: the chamber A reaches P_S, B drains: F = P_S A_A (full order)
    # or P_S A_bar (reduced, PWA: P_L -> P_S)
    plant = HydraulicPlant(P, model=model, environment='hard_stop', x0={'x': 0.105})
    y = run(plant, 0.4, 1200)
    area = P.A_A if model == 'full_order' else P.A_bar
    assert y[-1, IX['f_l']] == pytest.approx(P.P_S * area, rel=2e-3)
    assert y[-1, IX['x']] == pytest.approx(P.x_s + P.P_S * area / P.c_stop, rel=1e-3)
    assert not plant.violations


@pytest.mark.parametrize('model', ['full_order', 'reduced', 'pwa'])
def test_hard_stop_force_converges(model):
    """Halving the integration step changes the contact force by < 0.5 % (from 10 ms on)."""
    forces = {}
    for n in (2, 4) if model != 'pwa' else (1, 2):
        plant = HydraulicPlant(P, model=model, environment='hard_stop', x0={'x': 0.105},
                               substeps=n)
        forces[n] = run(plant, 0.2, 600)[:, IX['f_l']]
    a, b = forces.values()
    k0 = int(np.argmax(b > 0))
    assert 0.08 < k0 * DT < 0.1           # ~0.05 m/s over 5 mm
    idx = k0 + np.array([20, 40, 100, 200, 400])
    rel = np.abs(a[idx] - b[idx]) / b[idx]
    assert rel.max() < 5e-3, rel


def test_free_motion_velocity_matches_orifice_flow():
    # steady extension at u = 0.5: z = 0.4; Q_A = z K sqrt(P_S - P_A) = A_A v and
    # Q_B = z K sqrt(P_B) = A_B v, with P_A A_A - P_B A_B = f(v)
    plant = HydraulicPlant(P, model='full_order', environment='free', x0={'x': 0.01})
    y = run(plant, 0.5, 500)
    v, p_a, p_b = y[-1, IX['x_dot']], y[-1, IX['p_a']], y[-1, IX['p_b']]
    z = 0.4
    assert z * P.K * math.sqrt(P.P_S - p_a) == pytest.approx(P.A_A * v, rel=2e-3)
    assert z * P.K * math.sqrt(p_b) == pytest.approx(P.A_B * v, rel=2e-3)
    # the force balance solved for v by hand: ~0.2 m/s
    assert 0.15 < v < 0.3


def test_reduced_model_velocity_from_load_flow():
    plant = HydraulicPlant(P, model='reduced', environment='free')
    y = run(plant, 0.5, 300)
    v, p_l = y[-1, IX['x_dot']], y[-1, IX['p_l']]
    assert 0.4 * P.K * math.sqrt(0.5 * (P.P_S - p_l)) == pytest.approx(P.A_bar * v, rel=2e-3)


def test_creep_inside_dead_band():
    # u = 0.05: z = k_creep * 0.05 = 0.002; the rod creeps, 200 times slower than at u = 0.5
    plant = HydraulicPlant(P, model='reduced', environment='free', x0={'x': 0.05})
    y = run(plant, 0.05, 2000)
    v, p_l = y[-1, IX['x_dot']], y[-1, IX['p_l']]
    assert v == pytest.approx(0.002 * P.K * math.sqrt(0.5 * (P.P_S - p_l)) / P.A_bar, rel=1e-3)
    assert 5e-4 < v < 2e-3


def test_regularisation_changes_flow_little():
    reg2 = P.dp_reg ** 2
    for dp, bound in ((1e5, 2.5e-3), (1e6, 2.5e-5)):
        assert abs(_sroot(dp, reg2) / math.sqrt(dp) - 1) < bound
    assert _sroot(-1e5, reg2) == -_sroot(1e5, reg2)
    assert math.isfinite(_sroot(0.0, reg2))


def test_position_outside_stroke_is_reported():
    x0 = {'x': -3e-4}
    plant = HydraulicPlant(P, model='reduced', environment='free', x0=x0,
                           on_violation='record')
    assert [v[1] for v in plant.violations] == ['x']      # the initial state is checked
    for _ in range(200):
        plant.step(0.0, DT)      # pushed back inside by the end stop
    assert plant.state[0] > -P.x_tol_report
    with pytest.raises(RuntimeError, match='x = '):
        HydraulicPlant(P, model='reduced', x0=x0, on_violation='raise')
    with pytest.warns(RangeViolation, match='x = '):
        HydraulicPlant(P, model='reduced', x0=x0)


def test_negative_pressure_is_reported():
    # retract fast from a state with B nearly empty: P_B is pulled below zero
    plant = HydraulicPlant(P, model='full_order', x0={'x': 0.15, 'x_dot': 2.0, 'p_b': 0.0,
                                                       'p_a': 0.0}, on_violation='record')
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        for _ in range(20):
            plant.step(0.0, DT)
    names = {v[1] for v in plant.violations}
    assert 'p_a' in names


def test_bad_input():
    with pytest.raises(ValueError, match='model'):
        HydraulicPlant(P, model='fourth_order')
    with pytest.raises(ValueError, match='environment'):
        HydraulicPlant(P, environment='wall')
    with pytest.raises(ValueError, match="unknown state 'y'"):
        HydraulicPlant(P, x0={'y': 1.0})
    plant = HydraulicPlant(P)
    with pytest.raises(ValueError, match='u must be'):
        plant.step(1.5, DT)
    with pytest.raises(ValueError, match='u must be'):
        plant.step(float('nan'), DT)
    with pytest.raises(ValueError, match='dt must be'):
        plant.step(0.1, 0.0)


def test_seed_repeats_noise_exactly_and_default_is_quantised():
    def trace(seed):
        plant = HydraulicPlant(P, environment='hard_stop', sensors=SensorConfig.rig(),
                               seed=seed, x0={'x': 0.105})
        out = []
        for _ in range(300):
            plant.step(0.3, DT)
            out.append(plant.measure())
        return np.array(out)

    a, b, c = trace(1), trace(1), trace(2)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c)[:, IX['f_l']].max() > 100
    noise = a[:, IX['f_l']] - trace_true()
    assert 300 < noise.std() < 700 and np.abs(noise).max() < 2500
    plant = HydraulicPlant(P, sensors=SensorConfig(), x0={'x': 0.1})
    plant.step(0.0, DT)
    q = 0.25 / 2 ** 16
    assert plant.measure()[0] == pytest.approx(round(0.1 / q) * q, abs=1e-15)
    assert abs(plant.measure()[0] - plant.true_output()[0]) <= q / 2


def trace_true():
    plant = HydraulicPlant(P, environment='hard_stop', x0={'x': 0.105})
    out = []
    for _ in range(300):
        plant.step(0.3, DT)
        out.append(plant.true_output()[IX['f_l']])
    return np.array(out)


def test_antagonist_prv_pulse_loads_the_rod():
    # rod held by the valve near mid-stroke; the PRV goes high at 4 s of each 10 s period
    plant = HydraulicPlant(P, model='reduced', environment='antagonist',
                           x0={'x': 0.05})
    assert plant.prv_setpoint(3.9) == P.prv_low and plant.prv_setpoint(4.1) == P.prv_high
    assert plant.prv_setpoint(9.99) == P.prv_high and plant.prv_setpoint(10.01) == P.prv_low
    plant.t = 3.8
    y = run(plant, 0.0, 1000)            # 3.8 s -> 4.3 s
    f_low, f_high = y[300, IX['f_l']], y[-1, IX['f_l']]
    assert f_low == pytest.approx(P.prv_low * P.A_C, abs=300)
    assert f_high > 3500                  # above the switching threshold of (E.24)


def test_sensor_ranges_saturate_and_are_counted():
    cfg = SensorConfig()
    rng = np.random.default_rng(0)
    y, sat = cfg.sample([0.3, 0.0, 1e7, 2e6, 8e6, 25e3, 0.5], rng)
    assert sat == 2                                   # x beyond 0.25 m, f_l beyond 20 kN
    assert y[0] == 0.25 and y[5] == 20e3
    assert y[4] == y[2] - y[3]                         # p_l from the two pressure sensors
    q = 250e5 / 2 ** 16
    assert abs(y[2] - 1e7) <= q / 2 and (y[2] / q) == pytest.approx(round(y[2] / q))
    with pytest.raises(ValueError, match='range of p_a'):
        SensorConfig(ranges=((0, 1), (0, 1), (1, 0), (0, 1), (0, 1), (0, 1), (0, 1)))
    with pytest.raises(ValueError, match='unknown channel'):
        SensorConfig.rig(pressure=1.0)


def _reference_full_order(p, u, w0):
    """(C.1)-(C.11) written out again, independently of the kernels, for solve_ivp."""
    from pwa_plant.hydraulics import stribeck
    reg2 = p.dp_reg ** 2

    def sroot(d):
        return d / (d * d + reg2) ** 0.25

    def f(t, s):
        nu, nud, p_a, p_b, x, v = s
        z = p.deadzone(nu)
        if z > 0:
            q_a, q_b = z * p.K * sroot(p.P_S - p_a), z * p.K * sroot(p_b - p.P_T)
        else:
            q_a, q_b = z * p.K * sroot(p_a - p.P_T), z * p.K * sroot(p.P_S - p_b)
        dp_a = p.E / (p.V_A + p.A_A * x) * (q_a - p.A_A * v)
        dp_b = p.E / (p.V_B + p.A_B * (p.stroke - x)) * (-q_b + p.A_B * v)
        f_l = p.c_stop * max(x - p.x_s, 0.0)
        acc = (p_a * p.A_A - p_b * p.A_B - float(stribeck(v, p.stribeck)) - f_l) / p.m
        return [nud, w0 ** 2 * (u - nu) - 2 * p.valve_zeta * w0 * nud, dp_a, dp_b, v, acc]

    return f


def test_full_order_matches_a_radau_reference_through_contact():
    from scipy.integrate import solve_ivp
    u = 0.2
    plant = HydraulicPlant(P, model='full_order', environment='hard_stop', x0={'x': 0.105})
    s = plant.state
    f = _reference_full_order(P, u, P.omega0(u))
    n = 200
    ref = np.empty((n, 6))
    ours = np.empty((n, 6))
    for k in range(n):
        plant.step(u, DT)
        ours[k] = plant.state
        sol = solve_ivp(f, (0.0, DT), s, method='Radau', rtol=1e-9,
                        atol=[1e-9, 1e-6, 1.0, 1.0, 1e-11, 1e-8])
        s = sol.y[:, -1]
        ref[k] = s
    f_ours = P.c_stop * np.maximum(ours[:, 4] - P.x_s, 0)
    f_ref = P.c_stop * np.maximum(ref[:, 4] - P.x_s, 0)
    k0 = int(np.argmax(f_ref > 0))
    assert f_ref[-1] > 1000                            # well into contact
    # the rod bounces off the undamped stop (D.14) in both: a zero-force sample after impact
    assert f_ours[k0] > 300 and f_ours[k0 + 1] == 0.0 and f_ref[k0 + 1] == 0.0
    # a 2 um lag from the start-up shifts the impact by ~30 us, so the sampled impact forces
    # differ by up to c v 30 us ~ 200 N; from 3 ms after the impact on they agree to 1 %
    late = slice(k0 + 6, None)
    assert np.max(np.abs(f_ours[late] - f_ref[late])) < 0.01 * f_ref[-1]
    dp = np.abs(ours[:, 2:4] - ref[:, 2:4]).max(axis=1)
    print(dp[:30].round(), dp[30:].max(), np.abs(ours[:, 4] - ref[:, 4]).max())
    np.testing.assert_allclose(ours[:, 2:4], ref[:, 2:4], atol=2e4)   # 0.2 bar
    np.testing.assert_allclose(ours[:, 4], ref[:, 4], atol=1e-5)      # 10 um (start-up)


@pytest.mark.parametrize('model', ['full_order', 'reduced', 'pwa'])
@pytest.mark.parametrize('env', ['free', 'hard_stop', 'antagonist'])
def test_bound_fast_step_equals_the_step_method(model, env):
    a = HydraulicPlant(P, model=model, environment=env, x0={'x': 0.1}, load_force=200.0)
    b = HydraulicPlant(P, model=model, environment=env, x0={'x': 0.1}, load_force=200.0)
    assert a.step is not HydraulicPlant.step
    a.t = b.t = 3.9           # through a PRV edge (4 s) in the antagonist
    for k in range(600):
        u = 0.6 * math.sin(2 * math.pi * 3 * k * DT)
        a.step(u, DT)
        HydraulicPlant.step(b, u, DT)
    np.testing.assert_array_equal(a.state, b.state)
    np.testing.assert_array_equal(a.true_output(), b.true_output())
    np.testing.assert_allclose(a.measure(), HydraulicPlant.measure(b), rtol=1e-15)
    np.testing.assert_allclose(a.measure_values(), HydraulicPlant.measure_values(b), rtol=1e-15)
    assert type(a.measure_values()) is list and a.measure().tolist() == a.measure_values()
    assert a.t == pytest.approx(b.t)


def test_plant_pickles_and_copies_mid_run():
    import copy
    import pickle
    a = HydraulicPlant(P, model='full_order', environment='hard_stop', x0={'x': 0.105},
                       sensors=SensorConfig.rig(), seed=4)
    for _ in range(100):
        a.step(0.3, DT)
    b = pickle.loads(pickle.dumps(a))
    c = copy.deepcopy(a)
    for plant in (a, b, c):
        for _ in range(100):
            plant.step(0.3, DT)
    np.testing.assert_array_equal(a.state, b.state)
    np.testing.assert_array_equal(a.measure(), b.measure())
    np.testing.assert_array_equal(a.state, c.state)
