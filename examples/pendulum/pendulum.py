"""A pendulum with viscous and Coulomb-like friction and a saturated torque (the tutorial).

    theta_dot = omega
    omega_dot = -(g/l) sin(theta) - (b/J) omega - (T_c/J) tanh(omega/w_c) + sat(tau)/J

with J = m l^2. The affine part is ``theta_dot = omega``, ``omega_dot = -(b/J) omega``; the
three nonlinear characteristics are named, each a function of one variable:
``gravity`` sin(theta), ``coulomb`` tanh(omega/w_c), ``saturation`` clip(tau, -T_max, T_max).
`pwa cut` replaces each by secant cells (see docs/tutorial.md).

The numbers are the tutorial's own choice (a 1 kg mass on a 0.5 m light rod, a small motor),
not taken from a data sheet; each is listed in SOURCES.
"""

import numpy as np

from pwa_plant.pwa.cutting import Nonlinearity, NonlinearModel

M = 1.0          # kg, point mass
L = 0.5          # m, rod length
G = 9.81         # m/s^2, standard gravity
B_VISC = 0.05    # N m s/rad, viscous friction
T_C = 0.2        # N m, Coulomb friction torque
W_C = 0.05       # rad/s, width of the tanh that smooths the Coulomb friction
T_MAX = 2.0      # N m, torque saturation of the motor
J = M * L ** 2   # kg m^2

MODEL = NonlinearModel(
    name='pendulum',
    description='pendulum with viscous and Coulomb-like friction and a saturated torque',
    states=[('theta', 'rad'), ('omega', 'rad/s')],
    inputs=[('tau', 'N m')],
    A=[[0.0, 1.0], [0.0, -B_VISC / J]],
    B=[[0.0], [0.0]],
    f=[0.0, 0.0],
    affine_source='theta_dot = omega; viscous friction -b/J omega',
    nonlinearities=[
        Nonlinearity('gravity', 'theta', np.sin, {'omega': -G / L}, max_error=0.01,
                     through=[0.0], source='sin(theta), -g/l'),
        Nonlinearity('coulomb', 'omega', lambda w: np.tanh(w / W_C), {'omega': -T_C / J},
                     max_error=0.05, through=[0.0], source='tanh(omega/w_c), -T_c/J'),
        Nonlinearity('saturation', 'tau', lambda u: np.clip(u, -T_MAX, T_MAX),
                     {'omega': 1.0 / J}, points=[-4.0, -T_MAX, T_MAX, 4.0],
                     source='clip(tau, -T_max, T_max), 1/J; exact with its corners'),
    ],
    domain={'theta': (-np.pi, np.pi), 'omega': (-10.0, 10.0), 'tau': (-4.0, 4.0)},
    sources={'m': f'{M} kg (tutorial choice)', 'l': f'{L} m (tutorial choice)',
             'g': f'{G} m/s^2 (standard gravity)', 'b': f'{B_VISC} N m s/rad (tutorial choice)',
             'T_c': f'{T_C} N m (tutorial choice)', 'w_c': f'{W_C} rad/s (tutorial choice)',
             'T_max': f'{T_MAX} N m (tutorial choice)'},
)
