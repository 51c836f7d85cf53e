# A cart with viscous friction and a piecewise-linear Coulomb friction (3 cells along v),
# written as a user would write it (the grid form of pwa_plant.pwa.modelfile); shared by
# src/pwa_plant/test/test_model_plant.py and the root tests of pwa_model_plant.
pwa_model: 1
name: cart
description: a cart with piecewise-linear friction
states: [{name: x, unit: m}, {name: v, unit: m/s}]
inputs: [{name: F, unit: N}]
domain: {x: [-1.0, 1.0], v: [-2.0, 2.0], F: [-3.0, 3.0]}
sources: {m: '1 kg, test choice'}
grid:
  affine: {A: [[0.0, 1.0], [0.0, -0.5]], B: [[0.0], [1.0]], f: [0.0, 0.0],
           source: 'x_dot = v; viscous friction 0.5 N s/m'}
  characteristics:
    - {name: friction, of: v, enters: {v: -1.0}, breaks: [-0.1, 0.1],
       slopes: [0.0, 5.0, 0.0], offsets: [-0.5, 0.0, 0.5],
       source: 'Coulomb 0.5 N, linear within 0.1 m/s'}
