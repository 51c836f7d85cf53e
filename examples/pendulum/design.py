"""Design a saturated PI-state-feedback loop for the pendulum and write it as a model file.

    python examples/pendulum/design.py MODEL.yaml -o LOOP.yaml [--poles P P P] [--r R]
        [--params GAINS.yaml [--dt DT] [--t-end T] [--predict RUN.csv]]

Reads the cut pendulum (``pwa cut``), keeps the cells that meet the operating box
``|theta| <= 1 rad``, ``|omega| <= 4 rad/s``, linearises hanging down where the Coulomb
friction is flat (the model's cell at theta = 0+, omega = 1 rad/s), places the poles of
the loop with integral action (``pwa_controller.design.placement.place_integral``:
``e_dot = theta - r``, ``tau = -K x - Ki e``), closes it through the torque saturation of the motor
(``close_saturated_loop``: each plant cell split into low / linear / high) and writes the
closed loop, states ``theta, omega, e``, as a model file for ``pwa check`` and ``pwa verify``.

With ``--params`` it also writes the same law as a ROS parameter file for the graph
(``scenario --graph examples/pendulum/graph.yaml --params-file GAINS.yaml``): the
``controller`` node's ``gains``, ``ki``, ``reference``, ``u_min``/``u_max`` = -+T_max and
``dt``, the ``plant``'s ``dt`` and ``t_end``; and with ``--predict`` the run that graph will
record, computed here: the sampled loop (the controller's law, zero-order hold over ``dt``)
on the PWA model, exact per cell (``simulate_pwa`` with a feedback input).
"""

import argparse
import sys

import numpy as np

from pwa_controller.design.placement import close_saturated_loop, place_integral
from pwa_plant.pwa import PWASystem
from pwa_plant.pwa.modelfile import PWAModel, Variable, load_model, save_model

BOX = {'theta': (-1.0, 1.0), 'omega': (-4.0, 4.0)}   # rad, rad/s: the operating box
E_RANGE = (-2.0, 2.0)                                # rad s: range of the integral state
T_MAX = 2.0                                          # N m: the motor's saturation (pendulum.py)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('model')
    ap.add_argument('-o', '--output', required=True)
    ap.add_argument('--poles', type=float, nargs=3, default=[-4.0, -5.0, -6.0],
                    help='closed-loop poles [rad/s] (default -4 -5 -6)')
    ap.add_argument('--r', type=float, default=0.0, help='reference angle [rad] (0)')
    ap.add_argument('--params', default=None,
                    help='also write the law as a ROS parameter file for the graph')
    ap.add_argument('--dt', type=float, default=0.005, help='sampling period of the graph [s]')
    ap.add_argument('--t-end', type=float, default=5.0, help='run length of the graph [s]')
    ap.add_argument('--predict', default=None,
                    help='with --params: write the predicted run (t, theta, omega, tau) here')
    args = ap.parse_args(argv)
    m = load_model(args.model)
    s = m.system
    lo, hi = s.boxes()
    box = np.array([BOX[v.name] for v in m.states])
    keep = [c for c, a, b in zip(s.cells, lo, hi)
            if np.all(np.minimum(b[:2], box[:, 1]) - np.maximum(a[:2], box[:, 0]) > 1e-12)]
    plant = PWASystem(keep, s.n_x, s.n_u, domain=np.vstack([box, s.domain[2:]]))
    # linearise where the Coulomb friction is flat (omega = 1 rad/s, theta = 0+): the steep
    # cell at omega = 0 (the tanh's core, 0.004 rad/s wide) would promise damping that the
    # pendulum does not have once it moves
    cell = s.cells[s.find_cell([1e-6, 1.0], [0.0])]
    d = place_integral(cell.A, cell.B, [[1.0, 0.0]], args.poles,
                       state_names=['theta', 'omega'], output_names=['theta'])
    loop = close_saturated_loop(plant, d.gain()[0], T_MAX, r=[args.r], C=[[1.0, 0.0]],
                                e_domain=[E_RANGE])
    gains = ', '.join(f'{g:.6g}' for g in d.gain()[0])
    out = PWAModel(f'{m.name} loop', m.states + (Variable('e', 'rad s'),), (),
                   m.outputs, loop,
                   description=f'{m.name} under tau = sat(-[K, Ki] [theta, omega, e]), '
                               f'[K, Ki] = [{gains}], r = {args.r} rad',
                   sources={'gains': f'place_integral at cell {cell.name!r}, poles '
                                     f'{args.poles} rad/s', **m.sources})
    save_model(out, args.output)
    print(f'linearised in cell {cell.name!r}; [K, Ki] = [{gains}]; achieved poles '
          + ', '.join(f'{complex(p):.4g}' for p in d.poles))
    print(f'closed loop: {len(loop.cells)} cells; wrote {args.output}')
    if args.params:
        write_params(args, d, m)
    return 0


def write_params(args, d, m) -> None:
    """The ROS parameter file of the graph and, with ``--predict``, its predicted run."""
    from pathlib import Path

    import yaml

    from pwa_controller.controller import IntegralStateFeedback
    from pwa_plant.pwa import simulate_pwa

    K, ki = [float(v) for v in d.K[0]], float(d.Ki[0, 0])
    doc = {'/**/controller': {'ros__parameters': {
               'gains': K, 'ki': ki, 'reference': args.r, 'u_min': -T_MAX, 'u_max': T_MAX,
               'dt': args.dt}},
           '/**/plant': {'ros__parameters': {'dt': args.dt, 't_end': args.t_end}}}
    Path(args.params).write_text(f'# written by examples/pendulum/design.py from {args.model}\n'
                                 + yaml.safe_dump(doc, default_flow_style=None, sort_keys=False))
    print(f'wrote {args.params} (controller: gains, ki, reference, u_min/u_max, dt; plant: '
          'dt, t_end)')
    if not args.predict:
        return
    law = IntegralStateFeedback(K, ki)     # the controller node's law, same arithmetic

    def feedback(_t, x):
        return np.clip(law.step(x, x[0], args.r, args.dt), -T_MAX, T_MAX).reshape(1)

    res = simulate_pwa(m.system, [0.0, 0.0], feedback, dt=args.dt, t_end=args.t_end)
    n = len(res.u)
    np.savetxt(args.predict, np.column_stack([res.t[:n], res.x[:n], res.u]), delimiter=',',
               header='t,theta,omega,tau', comments='', fmt='%.17g')
    th = res.x[:, 0]
    print(f'predicted run ({res.outcome}, {n} steps of {args.dt:g} s): final theta - r = '
          f'{th[-1] - args.r:.2g} rad, overshoot {100 * (th.max() - args.r) / args.r:.3g} %, '
          f'largest |tau| {np.abs(res.u).max():.3g} N m; wrote {args.predict}')


if __name__ == '__main__':
    sys.exit(main())
