import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.linalg import expm

from pwa_plant.pwa import (
    Cell,
    PWAStepper,
    PWASystem,
    simulate_pwa,
    simulate_pwa_ivp,
    slab_cells,
)
from pwa_plant.thesis.examples import A1_SWITCHED, msd_pwa, switched_system


def line_system(cells_spec):
    """1-D systems x_dot = c on slabs: [(name, lo, hi, c)], lo/hi None for unbounded."""
    cells = []
    for name, lo, hi, c in cells_spec:
        rows = []
        if lo is not None:
            rows.append([1.0, -lo])
        if hi is not None:
            rows.append([-1.0, hi])
        cells.append(Cell(name, np.array(rows), [[0.0]], None, [c]))
    return PWASystem(cells, 1, 0)


def test_single_cell_step_is_the_matrix_exponential():
    s = switched_system(mode=1)
    x0 = np.array([0.3, -0.2])       # quadrant IV: A1
    r = simulate_pwa(s, x0, dt=1e-3, n_steps=20)
    assert r.switches == [] and r.outcome == 'ok'
    for k in (1, 7, 20):
        assert_allclose(r.x[k], expm(A1_SWITCHED * k * 1e-3) @ x0, rtol=1e-12, atol=1e-14)


def test_affine_term_and_input_are_exact():
    # x_dot = -2 x + 3 u + 1 with u held: x(h) = e^{-2h} x0 + (1 - e^{-2h}) (3u + 1) / 2
    s = PWASystem([Cell('all', np.zeros((0, 3)), [[-2.0]], [[3.0]], [1.0])], 1, 1)
    r = simulate_pwa(s, [1.0], u=np.array([[0.5], [-1.0]]), dt=0.4, n_steps=2)
    e = np.exp(-0.8)
    x1 = e * 1.0 + (1 - e) * 2.5 / 2
    x2 = e * x1 + (1 - e) * (-2.0) / 2
    assert_allclose(r.x[:, 0], [1.0, x1, x2], rtol=1e-13)


def test_switched_system_switch_times_and_growth_are_exact():
    # on an axis every quarter turn: t_q = pi / (2 sqrt(1000)), radius x sqrt(10) e^{-t_q}
    tq = np.pi / (2 * np.sqrt(1000.0))
    r = simulate_pwa(switched_system(), [1.0, 0.0], dt=1e-3, t_end=0.3)
    times = np.array([t for t, _, _ in r.switches])
    assert_allclose(times, tq * np.arange(1, len(times) + 1), rtol=1e-9)
    assert len(times) == int(0.3 / tq)
    assert [(a, b) for _, a, b in r.switches[:4]] == [('Q4', 'Q3'), ('Q3', 'Q2'),
                                                      ('Q2', 'Q1'), ('Q1', 'Q4')]
    t_last = times[-1]
    st = PWAStepper(switched_system(), [1.0, 0.0])
    st.step(None, t_last * (1 + 1e-12))
    growth = np.sqrt(10.0) * np.exp(-tq)
    assert_allclose(np.linalg.norm(st.x), growth ** len(times), rtol=1e-7)


@pytest.mark.parametrize('reverse', [False, True])
def test_exact_stepping_matches_solve_ivp_reference(reverse):
    s = switched_system(reverse)
    a = simulate_pwa(s, [0.4, 0.1], dt=2e-3, t_end=0.4)
    b = simulate_pwa_ivp(s, [0.4, 0.1], dt=2e-3, t_end=0.4)
    assert a.outcome == b.outcome == 'ok'
    scale = np.abs(a.x).max(axis=1, keepdims=True)
    assert np.max(np.abs(a.x - b.x) / scale) < 1e-7
    assert [n for _, *n in a.switches] == [n for _, *n in b.switches]
    assert_allclose([t for t, *_ in a.switches], [t for t, *_ in b.switches], atol=1e-9)


def test_msd_pwa_exact_matches_reference_under_zoh_input():
    s = msd_pwa()
    rng = np.random.default_rng(3)
    t = 5e-3 * np.arange(400)
    u = (25 * np.sin(2 * np.pi * 0.8 * t) + rng.uniform(-5, 5, 400))[:, None]
    a = simulate_pwa(s, [0.0, 0.0], u, dt=5e-3, n_steps=400)
    b = simulate_pwa_ivp(s, [0.0, 0.0], u, dt=5e-3, n_steps=400)
    assert len(a.switches) >= 4
    assert_allclose(a.x, b.x, atol=1e-8)
    assert_allclose(a.cell, b.cell)


def test_thin_cell_is_never_stepped_over():
    # x_dot = 1, except 1e-4 wide cell T where x_dot = 0.01: it takes 0.01 s to cross
    s = line_system([('L', None, 0.5, 1.0), ('T', 0.5, 0.5001, 0.01), ('R', 0.5001, None, 1.0)])
    r = simulate_pwa(s, [0.0], dt=0.3, n_steps=3)
    assert [(a, b) for _, a, b in r.switches] == [('L', 'T'), ('T', 'R')]
    assert_allclose([t for t, *_ in r.switches], [0.5, 0.51], rtol=1e-12)
    assert_allclose(r.x[-1, 0], 0.5001 + (0.9 - 0.51), rtol=1e-12)


def test_excursion_out_and_back_within_one_step_is_caught():
    # rotation x = (cos t, sin t) in cell A (x2 <= 0.95); cell B (x2 >= 0.95) freezes the
    # state. With one 2 s step the end point sin(2) = 0.909 is back in A, but the path
    # entered B at t = asin(0.95).
    rot = Cell('A', [[0.0, -1.0, 0.95]], [[0.0, -1.0], [1.0, 0.0]], None, [0.0, 0.0])
    freeze = Cell('B', [[0.0, 1.0, -0.95]], np.zeros((2, 2)), None, [0.0, 0.0])
    s = PWASystem([rot, freeze], 2, 0)
    st = PWAStepper(s, [1.0, 0.0])
    st.step(None, 2.0)
    assert [(a, b) for _, a, b in st.switches] == [('A', 'B')]
    assert_allclose(st.switches[0][0], np.arcsin(0.95), rtol=1e-10)
    assert_allclose(st.x, [np.cos(np.arcsin(0.95)), 0.95], rtol=1e-10)


def test_sliding_ends_with_a_clear_outcome():
    # x_dot = -1 right of 0, +1 left of 0: both point into the face x = 0
    s = line_system([('R', 0.0, None, -1.0), ('L', None, 0.0, 1.0)])
    r = simulate_pwa(s, [1.0], dt=0.3, n_steps=10)
    assert r.outcome == 'sliding'
    assert_allclose(r.t_stop, 1.0, rtol=1e-12)
    assert abs(r.x_stop[0]) < 1e-12
    assert "cell 'R'" in r.message
    assert len(r.t) == 4        # the samples up to 0.9 s
    ref = simulate_pwa_ivp(s, [1.0], dt=0.3, n_steps=10)
    assert ref.outcome == 'sliding'
    assert_allclose(ref.t_stop, 1.0, rtol=1e-9)
    st = PWAStepper(s, [1.0])
    st.step(None, 2.0)
    with pytest.raises(RuntimeError, match="outcome 'sliding'"):
        st.step(None, 0.1)


def test_leaving_every_cell_and_bad_initial_state():
    s = line_system([('only', None, 1.0, 1.0)])
    r = simulate_pwa(s, [0.0], dt=0.25, n_steps=8)
    assert r.outcome == 'left_domain'
    assert_allclose(r.t_stop, 1.0, rtol=1e-12)
    with pytest.raises(ValueError, match=r'initial state x0 = \[2\].*lies in no cell'):
        simulate_pwa(s, [2.0], dt=0.1, n_steps=1)
    with pytest.raises(ValueError, match='n_u = 1'):
        simulate_pwa(msd_pwa(), [0.0, 0.0], dt=0.1, n_steps=1)
    with pytest.raises(ValueError, match='exactly one of n_steps and t_end'):
        simulate_pwa(s, [0.0], dt=0.1)


def test_discretisation_is_cached_per_cell_and_step():
    s = msd_pwa()
    st = PWAStepper(s, [0.0, 0.0])
    for k in range(2000):
        st.step([10 * np.sin(2 * np.pi * k * 5e-4)], 5e-4)
    cached = {key for key in st._cache if key[1] == 5e-4}
    assert len(cached) <= 3                 # one per visited cell
    assert len(st._cache) < 50              # partial steps after switches are not cached


def test_bulk_path_equals_step_by_step():
    s = msd_pwa()
    rng = np.random.default_rng(7)
    t = 5e-4 * np.arange(6000)
    u = (20 * np.sin(2 * np.pi * 0.7 * t) + rng.normal(0, 3, t.size))[:, None]
    a = simulate_pwa(s, [0.0, 0.0], u, dt=5e-4, n_steps=t.size, bulk=True)
    b = simulate_pwa(s, [0.0, 0.0], u, dt=5e-4, n_steps=t.size, bulk=False)
    assert len(a.switches) >= 6
    assert_allclose(a.x, b.x, rtol=0, atol=1e-10)
    assert np.array_equal(a.cell, b.cell)
    assert_allclose([t for t, *_ in a.switches], [t for t, *_ in b.switches], atol=1e-12)


def test_bulk_path_falls_back_for_a_jordan_block():
    # double integrator: Phi = [[1, h], [0, 1]] is not diagonalisable
    s = PWASystem([Cell('all', np.zeros((0, 4)), [[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0],
                        [0.0, 0.0])], 2, 1)
    r = simulate_pwa(s, [1.0, 0.5], [2.0], dt=0.01, n_steps=100)
    assert_allclose(r.x[-1], [1.0 + 0.5 * 1.0 + 2.0 / 2, 0.5 + 2.0], rtol=1e-12)


def test_too_many_switches_in_one_step_ends_as_chattering():
    # 12 slabs of width 0.01 crossed in one 1 s step, max_switches = 5
    edges = np.linspace(0.0, 0.12, 13)
    spec = [('left', None, 0.0, 1.0)]
    spec += [(f's{i}', a, b, 1.0) for i, (a, b) in enumerate(zip(edges[:-1], edges[1:]))]
    spec += [('right', 0.12, None, 1.0)]
    s = line_system(spec)
    r = simulate_pwa(s, [-0.5], dt=1.0, n_steps=1, max_switches=5)
    assert r.outcome == 'chattering'
    assert 'more than 5 switches within one step' in r.message
    assert len(r.switches) == 6
    r = simulate_pwa(s, [-0.5], dt=1.0, n_steps=1, max_switches=50)
    assert r.outcome == 'ok' and len(r.switches) == 13
    assert_allclose(r.x[-1], [0.5], rtol=1e-12)


def test_non_finite_input_is_refused():
    s = msd_pwa()
    with pytest.raises(ValueError, match=r'u at step 2 is not finite'):
        simulate_pwa(s, [0.0, 0.0], np.array([[0.0], [1.0], [np.nan]]), dt=0.1, n_steps=3)
    st = PWAStepper(s, [0.0, 0.0])
    with pytest.raises(ValueError, match='is not finite'):
        st.step([np.inf], 0.1)
    with pytest.raises(ValueError, match='dt must be > 0'):
        st.step([0.0], 0.0)


def test_expm_small_agrees_with_scipy():
    from pwa_plant.pwa.simulate import expm_small

    rng = np.random.default_rng(0)
    for scale in (1e-3, 0.3, 3.0, 20.0):
        M = rng.normal(size=(4, 4)) * scale
        E = expm(M)
        assert_allclose(expm_small(M), E, rtol=0, atol=1e-12 * np.abs(E).max())
    # an augmented matrix of a stiff cell (tunnel-diode loop, circuit V.3) over one sample
    C, L, R = 47e-6, 1e-3, 1.5e3
    M = np.zeros((4, 4))
    M[:3, :3] = [[-0.1026 / C, 1 / C, 0], [-11 / L, -(R + 5) / L, -3e4 / L], [1, 0, 0]]
    M[:3, 3] = [0.0, 0.0, -0.2]
    E = expm(M * 5e-4)
    assert_allclose(expm_small(M * 5e-4), E, rtol=0, atol=1e-10 * np.abs(E).max())


def test_trace_of_active_cells_with_times():
    s = line_system([('L', None, 0.5, 1.0), ('T', 0.5, 0.5001, 0.01), ('R', 0.5001, None, 1.0)])
    r = simulate_pwa(s, [0.0], dt=0.3, n_steps=3)
    tr = r.trace(s)
    assert [n for *_, n in tr] == ['L', 'T', 'R']
    assert_allclose([(a, b) for a, b, _ in tr], [(0.0, 0.5), (0.5, 0.51), (0.51, 0.9)],
                    rtol=1e-12)
    st = PWAStepper(s, [0.0])
    assert st.cell is None
    st.step(None, 0.6)
    assert st.cell == 'R'


def test_stiff_excursion_within_one_step_is_caught():
    # face value g = y1 - y2 + 0.1 = e^{-1000 t} - e^{-10 t} + 0.1: positive at both ends of
    # a 1 s step, negative in between (||A|| h = 1000: no cubic shortcut, sub-grid walk)
    from scipy.optimize import brentq

    a = Cell('A', [[1.0, -1.0, 0.1]], np.diag([-1000.0, -10.0]), None, [0.0, 0.0])
    b = Cell('B', [[-1.0, 1.0, -0.1]], np.zeros((2, 2)), None, [0.0, 0.0])
    st = PWAStepper(PWASystem([a, b], 2, 0), [1.0, 1.0])
    st.step(None, 1.0)
    t_cross = brentq(lambda t: np.exp(-1000 * t) - np.exp(-10 * t) + 0.1, 0.0, 0.01)
    assert [(p, q) for _, p, q in st.switches] == [('A', 'B')]
    assert_allclose(st.switches[0][0], t_cross, rtol=1e-9)
    assert_allclose(st.x, [np.exp(-1000 * t_cross), np.exp(-10 * t_cross)], rtol=1e-8)


def test_badly_scaled_states_give_the_same_trajectory():
    # the MSD with its velocity in units 1e7 times smaller (as pressures in Pa sit next to
    # positions in m): same trajectory, same switches; ||A||_1 grows 1e7-fold, the balanced
    # norm used for the sub-steps does not
    from pwa_plant.pwa.simulate import expm_small

    base = msd_pwa()
    T = np.diag([1.0, 1e7])
    Ti = np.linalg.inv(T)
    cells = []
    for c in base.cells:
        G = c.G.copy()
        G[:, :2] = G[:, :2] @ Ti
        cells.append(Cell(c.name, G, T @ c.A @ Ti, T @ c.B, T @ c.f))
    scaled = PWASystem(cells, 2, 1)
    t = 5e-4 * np.arange(4000)
    u = (25 * np.sin(2 * np.pi * 0.8 * t))[:, None]
    for bulk in (True, False):
        a = simulate_pwa(base, [0.0, 0.0], u, dt=5e-4, n_steps=len(u), bulk=bulk)
        b = simulate_pwa(scaled, [0.0, 0.0], u, dt=5e-4, n_steps=len(u), bulk=bulk)
        assert len(a.switches) >= 4
        assert_allclose(b.x @ Ti.T, a.x, rtol=0, atol=1e-10)
        assert_allclose([s for s, *_ in b.switches], [s for s, *_ in a.switches], atol=1e-11)
    M = np.zeros((4, 4))
    M[:2, :2] = cells[2].A
    M[:2, 2] = cells[2].B[:, 0]
    M[:2, 3] = cells[2].f
    E, E_ref = expm_small(M * 5e-4), expm(M * 5e-4)
    row = np.abs(E_ref).max(axis=1)
    assert np.all(np.abs(E - E_ref).max(axis=1) <= 1e-13 * row)


def test_faces_in_m_per_s_next_to_a_state_in_pascal():
    # x1 ~ 1e7 (a pressure) decays, x2 (a velocity) ramps at 1 m/s through slabs at the
    # Table C.5 breaks: the switch times must be exact, not blurred by the large x1
    breaks = [-0.0146, -0.0066, 0.0066, 0.0146]
    cells = [Cell(str(i), G, [[-1.0, 0.0], [0.0, 0.0]], None, [0.0, 1.0])
             for i, G in enumerate(slab_cells(breaks, 1, 2))]
    s = PWASystem(cells, 2, 0)
    for bulk in (True, False):
        r = simulate_pwa(s, [1e7, -0.02], dt=1e-3, n_steps=40, bulk=bulk)
        assert [(a, b) for _, a, b in r.switches] == [('0', '1'), ('1', '2'), ('2', '3'),
                                                      ('3', '4')]
        assert_allclose([t for t, *_ in r.switches], np.array(breaks) + 0.02, atol=1e-12)


def diode_closed_loop(r=0.2):
    """Tunnel-diode closed loop (B.13)-(B.18) at reference ``r``: circuit V.3 (R = 1500 Ohm,
    C = 47 uF, L = 1 mH), Table B.5 gains (k1 = 10, k2 = 5, ki = 3e4), the four diode cells of
    Table B.6 (values of ``diode_circuit.diode.load_pwa_diode``). Stiff (a -1.5e6 1/s mode),
    real and complex modes, a limit cycle crossing the cell II/III faces."""
    R, C, L, k1, k2, ki = 1500.0, 4.7e-5, 1e-3, 10.0, 5.0, 3e4
    breaks = (0.0411, 0.3252, 0.4342)
    slopes = (0.1026, -0.0135, 0.0, 0.0563)
    offsets = (0.0, 0.0048, 0.0004, -0.0241)
    cells = []
    for name, G, k, d in zip(('I', 'II', 'III', 'IV'), slab_cells(breaks, 0, 3), slopes,
                             offsets):
        A = [[-k / C, 1.0 / C, 0.0], [-(1.0 + k1) / L, -(R + k2) / L, -ki / L],
             [1.0, 0.0, 0.0]]
        cells.append(Cell(name, G, A, None, [-d / C, 0.0, -r]))
    return PWASystem(cells, 3, 0)


def test_stiff_diode_loop_crossings_match_solve_ivp_step_by_step_and_in_bulk():
    # cross-check of the closed-form crossing search against the solve_ivp event reference
    s = diode_closed_loop()
    dt, n = 5e-4, 40
    ref = simulate_pwa_ivp(s, np.zeros(3), dt=dt, n_steps=n)
    bulk = simulate_pwa(s, np.zeros(3), dt=dt, n_steps=n)
    st = PWAStepper(s, np.zeros(3))
    X = np.array([st.step(None, dt).copy() for _ in range(n)])
    assert ref.outcome == bulk.outcome == st.outcome == 'ok'
    assert len(ref.switches) >= 6
    t_ref = np.array([t for t, _, _ in ref.switches])
    for sw in (bulk.switches, st.switches):
        assert [(a, b) for _, a, b in sw] == [(a, b) for _, a, b in ref.switches]
        assert_allclose([t for t, _, _ in sw], t_ref, rtol=0, atol=1e-11)
    scale = np.max(np.abs(ref.x), axis=0)
    assert np.all(np.abs(bulk.x - ref.x) <= 1e-8 * scale)
    assert np.all(np.abs(X - ref.x[1:]) <= 1e-8 * scale)


def test_closed_form_search_agrees_with_the_sub_grid_walk():
    # the modal (closed-form) first-exit search against the Taylor-polynomial walk, from
    # states on the limit cycle, for steps that cross and steps that stay
    s = diode_closed_loop()
    r = simulate_pwa(s, np.zeros(3), dt=5e-4, n_steps=40)
    st = PWAStepper(s, np.zeros(3))
    n_hit = 0
    near = np.flatnonzero(r.cell[1:] != r.cell[:-1])     # steps that cross, and the next
    for k in sorted(set(near) | set(near + 1)):
        q = int(r.cell[k])
        st.x = r.x[k].copy()
        for h in (5e-4, 1.7e-4):
            a = st._first_exit(q, np.zeros(0), h)
            b = st._first_exit_walk(q, np.zeros(0), h)
            assert (a is None) == (b is None)
            if a is not None:
                n_hit += 1
                assert a[0] == pytest.approx(b[0], abs=1e-12)
                assert_allclose(a[1], b[1], rtol=1e-9, atol=1e-12)
    assert n_hit >= 6


def test_shallow_dip_between_grid_points_is_found_by_bisection():
    # face e^{-1000 t} - e^{-10 t} + 0.944: positive at every grid point of the 1 s step
    # (t = 4 ms: +1.5e-3, 8 ms: +2.1e-2) but dips to -1e-3 near 4.65 ms for ~0.2 ms
    from scipy.optimize import brentq

    a = Cell('A', [[1.0, -1.0, 0.944]], np.diag([-1000.0, -10.0]), None, [0.0, 0.0])
    b = Cell('B', [[-1.0, 1.0, -0.944]], np.zeros((2, 2)), None, [0.0, 0.0])
    st = PWAStepper(PWASystem([a, b], 2, 0), [1.0, 1.0])
    st.step(None, 1.0)
    t_cross = brentq(lambda t: np.exp(-1000 * t) - np.exp(-10 * t) + 0.944, 0.0, 4.65e-3)
    assert [(p, q) for _, p, q in st.switches] == [('A', 'B')]
    assert_allclose(st.switches[0][0], t_cross, rtol=1e-10)
    assert_allclose(st.x, [np.exp(-1000 * t_cross), np.exp(-10 * t_cross)], rtol=1e-9)


def test_jordan_block_cell_crossing_uses_the_sub_grid_walk():
    # double integrator with acceleration 2 (not diagonalisable: no modal form) from
    # x = (0, 0.5) reaches the face x1 = 1 at t^2 + 0.5 t = 1
    left = Cell('L', [[-1.0, 0.0, 1.0]], [[0.0, 1.0], [0.0, 0.0]], None, [0.0, 2.0])
    right = Cell('R', [[1.0, 0.0, -1.0]], [[0.0, 1.0], [0.0, 0.0]], None, [0.0, 0.0])
    st = PWAStepper(PWASystem([left, right], 2, 0), [0.0, 0.5])
    assert st._cell_modal(0) is None
    st.step(None, 1.0)
    tc = (-0.5 + np.sqrt(0.25 + 4.0)) / 2.0
    assert [(p, q) for _, p, q in st.switches] == [('L', 'R')]
    assert_allclose(st.switches[0][0], tc, rtol=1e-12)
    v = 0.5 + 2.0 * tc
    assert_allclose(st.x, [1.0 + v * (1.0 - tc), v], rtol=1e-12)


def test_closed_form_first_exit_on_random_cells_matches_a_dense_expm_reference():
    # random 3-state cells (real and complex modes, some unstable) with two random faces:
    # the first crossing against a 2000-point walk of scipy's expm plus brentq on expm
    from scipy.optimize import brentq

    rng = np.random.default_rng(7)
    n_hit = n_miss = 0
    for _ in range(25):
        A = rng.normal(size=(3, 3)) * 2.0
        f = rng.normal(size=3)
        x0 = rng.normal(size=3)
        G = rng.normal(size=(2, 3))
        g0 = rng.uniform(0.05, 1.0, size=2) - G @ x0          # faces at x0 in (0.05, 1)
        cell = Cell('C', np.hstack([G, g0[:, None]]), A, None, f)
        rest = Cell('R', np.zeros((0, 4)), np.zeros((3, 3)), None, np.zeros(3))
        st = PWAStepper(PWASystem([cell, rest], 3, 0), x0)
        assert st._cell_modal(0) is not None
        om = np.max(np.abs(np.linalg.eigvals(A).imag))
        h = min(1.0, 0.9 / om) if om > 0 else 1.0
        M = np.zeros((4, 4))
        M[:3, :3], M[:3, 3] = A, f
        z0 = np.r_[x0, 1.0]

        def face(t, i, G=G, M=M, z0=z0, g0=g0):
            return G[i] @ (expm(M * t) @ z0)[:3] + g0[i]

        ts = np.linspace(0.0, h, 2001)
        E1 = expm(M * (ts[1] - ts[0]))
        Z = [z0]
        for _ in ts[1:]:
            Z.append(E1 @ Z[-1])
        vals = np.array(Z)[:, :3] @ G.T + g0
        below = np.flatnonzero(np.any(vals < 0, axis=1))
        got = st._first_exit(0, np.zeros(0), h)
        if not below.size:
            assert got is None
            n_miss += 1
            continue
        k = below[0]
        t_ref = min(brentq(face, ts[k - 1], ts[k], args=(i,), xtol=1e-14)
                    for i in range(2) if vals[k, i] < 0)
        assert got is not None
        assert got[0] == pytest.approx(t_ref, abs=1e-10)
        assert_allclose(got[1], (expm(M * t_ref) @ z0)[:3], rtol=1e-8, atol=1e-10)
        n_hit += 1
    assert n_hit >= 8 and n_miss >= 3
