# Fitted diode polynomial (2.7), h(x1) = kappa1 x1 + ... + kappa5 x1^5 [A, V].
# Regenerate: python -m diode_circuit.identification > diode_circuit/data/diode_kappa.yaml
identified:
  kappa:
  - 0.1309953
  - -1.4764322
  - 6.6386042
  - -13.570769
  - 10.432587
  units: A/V, A/V^2, A/V^3, A/V^4, A/V^5
  run: EM.1
  provenance: 'python -m diode_circuit.identification: the A.4 pipeline (identify) on the simulated rig
    of data/identification_runs.yaml, runs EM.1-EM.3, 10 trials x 10 periods each, seed 8; generating
    characteristic: the smooth physical diode of data/diode_physical.yaml (diode_circuit.physical_diode);
    the run closest to the data-sheet points (Table A.2) is kept. kappa are not printed in the thesis.'
  max_error_a: 0.0009067
  datasheet_rms_a:
    EM.1: 0.0006124
    EM.2: 0.008391
    EM.3: 0.001292
  zero_shift_v: 0.0107

