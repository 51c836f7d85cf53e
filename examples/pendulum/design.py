"""Pole placement with integral action for the tutorial pendulum, from its model file.

    python examples/pendulum/design.py MODEL.yaml -o GAINS.yaml [--reference 0.3]
        [--poles -4 -5 -6] [--dt 0.005] [--t-end 5]

1. Takes the affine dynamics ``(A, B)`` of the model's cell at the design point: the
   reference angle, moving at ``omega = 1 rad/s`` (outside the steep Coulomb cells at
   ``omega = 0``, whose large secant slope is friction, not damping the loop may count on)
   and the torque in the linear part of the saturation. The Coulomb torque and the rest of
   the gravity curve are left to the integrator.
2. Places the closed-loop poles of ``[x; e]``, ``e_dot = theta - r``, with
   :func:`pwa_controller.design.placement.place_integral` (the project's generic design:
   ``u = -K x - Ki e``, the law of the ``controller`` node's ``state_feedback``).
3. Predicts the sampled loop exactly on the PWA model (:func:`pwa_plant.pwa.simulate_pwa`
   with the controller's law as feedback, ``dt`` zero-order hold) and prints the final error,
   the overshoot and the largest torque.
4. Writes a ROS parameter file for ``scenario --graph examples/pendulum/graph.yaml
   --params-file GAINS.yaml``: the gains, the reference and ``dt`` of the ``controller`` and
   ``dt``/``t_end`` of the ``plant``.

No ROS here: numpy, python-control (through place_integral) and the PWA core.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import yaml

from pwa_controller.controller import IntegralStateFeedback
from pwa_controller.design.placement import place_integral
from pwa_plant.pwa import load_model, simulate_pwa

U_LIMITS = (-4.0, 4.0)   # N m: the controller clips to the model's input domain of tau; the
#                          motor's own saturation at +-2 N m is in the model


def design(model_file, reference: float, poles, dt: float, t_end: float):
    """``(K, Ki, result of simulate_pwa, cell name)`` of the design at ``reference``."""
    model = load_model(model_file)
    sys_ = model.system
    x_op, u_op = [reference, 1.0], [1.0]
    q = sys_.containing(x_op, u_op)
    if not q:
        raise SystemExit(f'design: no cell of {model_file} holds theta = {reference}, '
                         'omega = 1 (outside the domain?)')
    cell = sys_.cells[q[0]]
    d = place_integral(cell.A, cell.B, [[1.0, 0.0]], poles,
                       state_names=[v.name for v in model.states], output_names=['theta'])
    K, ki = d.K.ravel(), float(d.Ki[0, 0])
    law = IntegralStateFeedback(K, ki)

    def feedback(_t, x):
        return np.clip(law.step(x, x[0], reference, dt), *U_LIMITS).reshape(1)

    res = simulate_pwa(sys_, [0.0, 0.0], feedback, dt=dt, t_end=t_end)
    return K, ki, res, cell.name, d.poles


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='design.py', description=__doc__.split('\n\n')[0])
    ap.add_argument('model', type=Path, help='the model file (pwa cut writes it)')
    ap.add_argument('-o', '--output', type=Path, required=True,
                    help='ROS parameter file to write (for scenario --params-file)')
    ap.add_argument('--reference', type=float, default=0.3, help='angle to hold [rad]')
    ap.add_argument('--poles', type=float, nargs='+', default=[-4.0, -5.0, -6.0],
                    help='closed-loop poles of [theta, omega, e] [1/s]')
    ap.add_argument('--dt', type=float, default=0.005, help='sampling period [s]')
    ap.add_argument('--t-end', type=float, default=5.0, help='run length [s]')
    a = ap.parse_args(argv)
    K, ki, res, cell, poles = design(a.model, a.reference, a.poles, a.dt, a.t_end)
    th = res.x[:, 0]
    print(f'design cell {cell!r}: K = [{K[0]:.6g}, {K[1]:.6g}], Ki = {ki:.6g}, poles '
          + ', '.join(f'{p.real:.4g}' for p in poles))
    print(f'predicted on the PWA model ({res.outcome}): final error theta - r = '
          f'{th[-1] - a.reference:.3g} rad, overshoot '
          f'{100 * (th.max() - a.reference) / a.reference:.3g} %, '
          f'largest torque {np.abs(res.u).max():.3g} N m')
    if res.outcome != 'ok':
        print(f'the predicted run does not stay in the model: {res.message}', file=sys.stderr)
        return 1
    doc = {
        '/**/controller': {'ros__parameters': {
            'gains': [float(v) for v in K], 'ki': ki, 'reference': float(a.reference),
            'dt': float(a.dt)}},
        '/**/plant': {'ros__parameters': {'dt': float(a.dt), 't_end': float(a.t_end)}},
    }
    a.output.parent.mkdir(parents=True, exist_ok=True)
    a.output.write_text(f'# written by examples/pendulum/design.py from {a.model}\n'
                        + yaml.safe_dump(doc, default_flow_style=None, sort_keys=False))
    print(f'wrote {a.output}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
