"""A user's model file through the lockstep graph: pwa_model_plant + the generic controller
(``law: state_feedback``, no supervisor) + the recorder, in one process. Every recorded step
equals the in-process PWA simulation of the same sampled closed loop (simulate_pwa with the
same law as a feedback callable) to 1e-9, and the bag is complete."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pwa_runtime.graph_testing import ros_context, run

# the cart of src/pwa_plant/test/data/cart.yaml: viscous and piecewise-linear Coulomb
# friction (3 cells along v), force F in [-3, 3] N
CART = (Path(__file__).resolve().parents[1] / 'src/pwa_plant/test/data/cart.yaml').read_text()

DT = 0.01
N = 400
R = 0.5          # m, reference of x
U_MAX = 3.0      # N, the model's input domain


def _p(**kw):
    out = ['--ros-args']
    for k, v in kw.items():
        out += ['-p', f'{k}:={v}']
    return out


def test_model_file_closed_loop_through_the_graph_equals_simulate_pwa(tmp_path):
    from pwa_bringup.analyze import analyze_bag
    from pwa_bringup.bagio import read_arrays
    from pwa_bringup.recorder import RecorderNode
    from pwa_controller.controller import IntegralStateFeedback
    from pwa_controller.design.placement import place_integral
    from pwa_controller.node import ControllerNode
    from pwa_plant.model_node import ModelPlantNode
    from pwa_plant.pwa import load_model, simulate_pwa

    model_file = tmp_path / 'cart.yaml'
    model_file.write_text(CART)
    model = load_model(model_file)
    lin = model.system.cells[1]          # the cell at v = 0 (friction slope 5)
    design = place_integral(lin.A, lin.B, [[1.0, 0.0]], [-2.0, -3.0, -4.0])
    K, ki = design.K.ravel(), float(design.Ki[0, 0])

    law = IntegralStateFeedback(K, ki)

    def feedback(_t, x):
        return np.clip(law.step(x, x[0], R, DT), -U_MAX, U_MAX).reshape(1)

    ref = simulate_pwa(model.system, [0.0, 0.0], feedback, dt=DT, n_steps=N)
    assert ref.outcome == 'ok' and len(ref.switches) >= 2    # crosses the friction cells
    assert abs(ref.x[-1, 0] - R)< 1e-2                        # the integrator got there

    bag = tmp_path / 'bag'
    with ros_context() as ctx:
        rec = RecorderNode(ctx, _p(bag=str(bag), topics='[measurement,command,run_status,'
                                   'run_info,/clock]', expect='[measurement,command]',
                                   flush_period=0.05))
        ctl = ControllerNode(ctx, _p(law='state_feedback', with_setpoint='false',
                                     state_fields='[x,v]', output_field='x', reference=R,
                                     gains='[' + ','.join(repr(float(g)) for g in K) + ']',
                                     ki=ki, u_min=-U_MAX, u_max=U_MAX, dt=DT))
        plant = ModelPlantNode(ctx, _p(model_file=str(model_file), t_end=N * DT, dt=DT,
                                       min_subscribers=2, start_timeout=30.0))
        parts = [rec, ctl, plant]
        run(ctx, parts, timeout=120.0)
        rec.close()
        codes = [p.exit_code for p in parts]
        for p in parts:
            p.node.destroy_node()
    assert codes == [0, 0, 0]
    arr = read_arrays(bag)
    meas, cmd = arr['/measurement'], arr['/command']
    np.testing.assert_array_equal(meas['k'], np.arange(N))
    np.testing.assert_array_equal(cmd['k'], np.arange(N))
    np.testing.assert_allclose(meas['x'], ref.x[:N, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(meas['v'], ref.x[:N, 1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(cmd['u'], ref.u[:, 0], rtol=0, atol=1e-9)
    res = analyze_bag(bag)
    assert res['complete'] is True, res.get('reason')
    assert res['steps'] == N
