"""Design a saturated PI-state-feedback loop for the pendulum and write it as a model file.

    python examples/pendulum/design.py MODEL.yaml -o LOOP.yaml [--poles P P P] [--r R]

Reads the cut pendulum (``pwa cut``), keeps the cells that meet the operating box
``|theta| <= 1 rad``, ``|omega| <= 4 rad/s``, linearises hanging down where the Coulomb
friction is flat (the model's cell at theta = 0+, omega = 1 rad/s), places the poles of
the loop with integral action (``pwa_controller.design.placement.place_integral``:
``e_dot = theta - r``, ``tau = -K x - Ki e``), closes it through the torque saturation of the motor
(``close_saturated_loop``: each plant cell split into low / linear / high) and writes the
closed loop, states ``theta, omega, e``, as a model file for ``pwa check`` and ``pwa verify``.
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
    return 0


if __name__ == '__main__':
    sys.exit(main())
