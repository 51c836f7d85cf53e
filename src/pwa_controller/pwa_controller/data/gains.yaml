# Gain presets of the hybrid position/force controller (E.22)/(D.6).
# Gain order on the extended state x_e = (x, x_dot, P_L, F_L, e): k = (K1, K2, K3, K4), Ki.
# Units: K1 [1/m], K2 [s/m], K3 [1/Pa], K4 [1/N]; Ki [1/(m s)] in position, [1/(N s)] in force
# (the controller output u_c is a normalised valve opening).
# feed_forward: true -> FF = K1 in position and FF = K4 in force mode (Paper E, E.3.1);
#               false -> FF = 0 (Paper D, (D.6)).
paper_e:
  source: "Table E.2 (Paper E, E.3.5, pole placement); FF = K1 / K4 per (E.22)"
  feed_forward: true
  position: {K1: 190.0, K2: 9.019e-4, K3: 30.539e-9, K4: 0.0, Ki: 5000.0}
  force: {K1: 0.0, K2: 2.5e-4, K3: 5.9e-8, K4: 5.0e-5, Ki: 1.2e-3}
paper_d:
  source: "Table D.1 (Paper D, D.3.5, least-squares optimisation); no FF per (D.6)"
  feed_forward: false
  position: {K1: 73.3, K2: 9.0e-4, K3: 1.65e-8, K4: 0.0, Ki: 5.0e3}
  force: {K1: 0.0, K2: 3.1e-4, K3: 5.0e-8, K4: 2.5e-9, Ki: 0.0014}
