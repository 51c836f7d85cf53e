# Smooth tunnel-diode characteristic of the simulated rig (the "true" 1N3716).
# Regenerate: python -m diode_circuit.physical_diode > diode_circuit/data/diode_physical.yaml
source: 'python -m diode_circuit.physical_diode (fit_tunnel_diode): scipy.optimize.least_squares of the
  Sze/Roy three-current form to the Table A.2 data-sheet points (data/datasheet_1n3716.yaml, zero slope
  at peak and valley) and the Table B.6 vertices W1-W3 (data/diode_pwa_table_b6.yaml, d_II = 0.0048 A).
  Fixed: vv (data-sheet valley), n = 1, vt = kT/q at 300 K. Units A, V, 1/V.'
fitted:
  ip: 0.0047039688
  vp: 0.068163759
  iv: 1.0e-09
  a: 1.0
  vv: 0.35
  i_s: 1.8453192e-11
  n: 1.0
  vt: 0.025852
residuals_ma:
  datasheet peak i: -0.001257
  datasheet valley i: -0.1994
  datasheet forward i: -0.007546
  B.6 W1 i: 0.001903
  B.6 W2 i: 0.1124
  B.6 W3 i: 0.1028
  datasheet peak slope x 10 mV: 0.03355
  datasheet valley slope x 10 mV: -0.04026
peak:
  v: 0.06816
  i: 0.004704
valley:
  v: 0.3926
  i: 0.0003048
