# Hydraulic rig parameters, set 'paper_e'. Every value: unit and source.
name: paper_e
description: "Paper E: E.3.5 parameters (m, K, A_bar) on the Paper C rig; hard stop (D.14) and antagonist (E.4.2)"
parameters:
  m: {value: 1.7026, unit: "kg", source: "E.3.5"}
  A_A: {value: 0.0013, unit: "m^2", source: "Table C.3"}
  A_B: {value: 0.00076, unit: "m^2", source: "Table C.3"}
  A_bar: {value: 0.001, unit: "m^2", source: "E.3.5 (rounded from 0.5 (A_A + A_B) = 1.03e-3)"}
  K: {value: 2.5e-07, unit: "m^3/(s sqrt(Pa))", source: "E.3.5"}
  E: {value: 1000000000.0, unit: "Pa", source: "Table C.3"}
  V_A: {value: 0.0007, unit: "m^3", source: "Table C.3"}
  V_B: {value: 0.0007, unit: "m^3", source: "Table C.3"}
  C_L: {value: 0.0, unit: "m^3/(s Pa)", source: "Table C.3 (0); E.2.2 assumes C_L = 0"}
  P_S: {value: 10000000.0, unit: "Pa", source: "100 bar set value, C.7, F.1.1"}
  P_T: {value: 0.0, unit: "Pa", source: "Table C.3"}
  stroke: {value: 0.2, unit: "m", source: "Table C.3 (l)"}
  valve_openings: {value: [0.1, 0.25, 0.9], unit: "1", source: "Table C.2"}
  valve_omega0: {value: [816.8, 628.3, 220.0], unit: "rad/s", source: "Table C.2"}
  valve_zeta: {value: 0.7, unit: "1", source: "Table C.2"}
  valve_envelope_hold: {value: 0.3, unit: "s", source: "chosen: omega0 follows a peak-hold envelope of |u| (C.1: omega0 depends on the input amplitude |u|); the peak is held this long, the half period of the slowest FRF frequency (2 Hz, C.6.1); not printed"}
  valve_envelope_tau: {value: 0.2, unit: "s", source: "chosen: after the hold the envelope decays towards |u| with this time constant; not printed"}
  deadzone_beta: {value: 0.1, unit: "1", source: "Table C.4, (C.2): 10 % overlap"}
  deadzone_alpha: {value: 1.0, unit: "1", source: "Table C.4, (C.2)"}
  deadzone_k_creep: {value: 0.04, unit: "1", source: "Table C.4 cell III (creep, C.6.2); breaks at the meeting points +-0.1042, +-1.1 (fix of the Table C.4 jump, see DeadZone)"}
  stribeck_f_c: {value: 40.922715, unit: "N", source: "fitted: pwa_plant.hydraulics.fit_stribeck (least squares of (C.11) to 91 points regenerated from Table C.5 with cell IV slope 1.833e4), not printed in the thesis"}
  stribeck_f_s: {value: 147.187411, unit: "N", source: "fitted: pwa_plant.hydraulics.fit_stribeck (least squares of (C.11) to 91 points regenerated from Table C.5 with cell IV slope 1.833e4), not printed in the thesis"}
  stribeck_sigma: {value: 1014.191779, unit: "N s/m", source: "fitted: pwa_plant.hydraulics.fit_stribeck (least squares of (C.11) to 91 points regenerated from Table C.5 with cell IV slope 1.833e4), not printed in the thesis"}
  stribeck_chi: {value: 0.017715, unit: "m/s", source: "fitted: pwa_plant.hydraulics.fit_stribeck (least squares of (C.11) to 91 points regenerated from Table C.5 with cell IV slope 1.833e4), not printed in the thesis"}
  stribeck_delta: {value: 1.462332, unit: "1", source: "fitted: pwa_plant.hydraulics.fit_stribeck (least squares of (C.11) to 91 points regenerated from Table C.5 with cell IV slope 1.833e4), not printed in the thesis"}
  stribeck_gamma: {value: 147.488679, unit: "s/m", source: "fitted: pwa_plant.hydraulics.fit_stribeck (least squares of (C.11) to 91 points regenerated from Table C.5 with cell IV slope 1.833e4), not printed in the thesis"}
  stribeck_k_w: {value: [1105.0, -0.254, -3867.0, 18330.0, -3867.0, -0.819, 1105.0], unit: "N s/m", source: "Table C.5; cell IV printed 1.833E3, read as 1.833E4 (misprint: 1.833E3 gives cells III and V negative width, PARAMETERS.md)"}
  stribeck_d_w: {value: [-30.7, -90.8, -147.0, 0.0, 147.0, 90.7, 30.7], unit: "N", source: "Table C.5"}
  dp_reg: {value: 10000.0, unit: "Pa", source: "chosen: sqrt(dp) -> dp/(dp^2+dp_reg^2)^(1/4); flow changed by < 0.25 % for |dp| > 1 bar"}
  x_s: {value: 0.11, unit: "m", source: "D.4: hard stop reached at x_s = 0.11 m"}
  c_stop: {value: 120000000.0, unit: "N/m", source: "(D.14): E_s A_s / L0 = 210e9 * 5e-4 / 0.88 (printed 1.2E8)"}
  c_end: {value: 120000000.0, unit: "N/m", source: "chosen: the cylinder end caps as stiff as the hard stop (D.14)"}
  m_left: {value: 1.7026, unit: "kg", source: "assumed: as the right cylinder (E.3.5)"}
  A_C: {value: 0.0013, unit: "m^2", source: "assumed: left cylinder of the same type as the right (Table F.2 lists one CD25 type)"}
  A_D: {value: 0.00076, unit: "m^2", source: "assumed: as A_B"}
  V_C: {value: 0.0007, unit: "m^3", source: "assumed: as V_A"}
  V_D: {value: 0.0007, unit: "m^3", source: "assumed: as V_B"}
  K_bdcv: {value: 1.0e-06, unit: "m^3/(s sqrt(Pa))", source: "assumed: BDCV (WRL 43) fully open, not printed; chosen so that the left rod chamber, drawing oil from tank, stays above -1 bar at 0.1 m/s"}
  bdcv_opening: {value: 0.14, unit: "1", source: "chosen (E.4.2 drives the BDCV open loop at a feed-forward opening, not printed): the smallest opening with which the antagonist yields fast enough at 10 s for the release, and the rod stays off both stroke ends in the force phase; reasoning in mode_switch.scenarios (e42)"}
  prv_low: {value: 50000.0, unit: "Pa", source: "chosen (not printed): low PRV level 0.5 bar, 65 N on A_C; with the left cylinder's friction (~90 N) the load force after the pulse is ~0.2 kN, 0.3 kN below the relay release (F_L < 500 N, (E.24)). At 2 bar (260 N) the release at 10 s failed in 1 of 20 E.4.2 seeds (seed 7: the rod ran into the 110 mm stop in force control, F_L 6.3 kN); at 0.5 bar 40 of 40 seeds switch back at 10.01-10.06 s; reasoning in mode_switch.scenarios (e42)"}
  prv_high: {value: 2780000.0, unit: "Pa", source: "chosen (not printed): 27.8 bar * A_C = 3.6 kN, above the 3.5 kN switching level and between the E.4.2 force references (the rod retracts at 3375 / 3150 N, extends at 4500 N); reasoning in mode_switch.scenarios (e42)"}
  prv_period: {value: 10.0, unit: "s", source: "E.4.2: pulsed with 10 s period"}
  prv_width: {value: 0.6, unit: "1", source: "E.4.2: 60 % pulse width (high from 4 s to 10 s of each period)"}
  prv_tau: {value: 0.01, unit: "s", source: "assumed (not printed): first-order lag of the PRV pressure; direct-operated proportional pressure-reducing valves of size 6 settle in some 30-50 ms (3 tau). E.4.2 needs the antagonist to collapse faster than the force loop reacts at 10 s (the load force then drops below the release threshold): with 20-50 ms the true force stays at 1.4-2.0 kN and the release is left to the noise (scenario e42, mode_switch.scenarios)"}
  omega_position: {value: 2230.0, unit: "sqrt(Pa)", source: "E.3.5"}
  k_s_position: {value: 1015.1, unit: "N s/m", source: "E.3.5"}
  d_s_position: {value: 30.755, unit: "N", source: "E.3.5"}
  omega_force: {value: 2012.5, unit: "sqrt(Pa)", source: "E.3.5"}
  k_s_force: {value: 6249.9, unit: "N s/m", source: "E.3.5"}
  d_s_force: {value: 0.0, unit: "N", source: "E.3.5"}
  p_min_report: {value: 100000.0, unit: "Pa", source: "chosen: a chamber pressure below -1 bar (10 x dp_reg) is reported as leaving the physical range"}
  x_tol_report: {value: 0.0002, unit: "m", source: "chosen: 0.2 mm beyond the stroke (24 kN on the end-stop spring; full supply on A_A gives 13 kN, 0.11 mm) is reported"}
