# Identification runs of the diode characteristic (A.4 / B.4).
# Sine reference for the diode voltage, tracked by an integrator loop: u_dot = K_I (r - v_meas).
source: Table A.3 / B.3 (M.1-M.3 / EM.1-EM.3), A.4 (10 trials x 10 periods, FIR order 2^9,
  30 Hz cut-off for M.2, 1 mV bins over 0-0.5 V, shift to start at 0 V)
runs:
  EM.1: {amplitude: 0.25, offset: 0.25, frequency: 5.0, integrator: 100.0}     # V, V, Hz, 1/s
  EM.2: {amplitude: 0.25, offset: 0.25, frequency: 10.0, integrator: 100.0}
  EM.3: {amplitude: 0.25, offset: 0.25, frequency: 100.0, integrator: 5000.0}
trials: 10          # A.4
periods: 10         # A.4
fir_order: 512      # A.4: "filter order 2^9"
cutoff_per_frequency: 3.0   # A.4 prints 30 Hz for the 10 Hz run only; scaled as 3 f for the others
bin_width: 1.0e-3   # V, A.4
bin_range: [0.0, 0.5]
# The simulated rig (project's assumptions, not printed in the thesis):
rig:
  sample_rate: 2000.0       # Hz recorded; not printed (the MicroLabBox samples up to 1 MHz, A.3; 2 kHz as the Speedgoat, B.3)
  loop_rate: 20000.0        # Hz of the integrator loop; not printed (EM.3 needs K_I dt < 2)
  shunt: 1.0                # ohm, A.3 / B.3
  adc_range: 11.0           # V, +-11 V, 16 bit (A.3)
  adc_bits: 16
  dac_range: 10.0           # V, +-10 V, 16 bit (A.3)
  voltage_noise: 2.0e-4     # V rms on the diode-voltage channel ("only minor noise", B.4)
  current_noise: 1.0e-3     # V rms across the shunt (1 mA rms; "non-neglectable noise", A.4)
  voltage_bias: 4.0e-3      # V constant bias on the voltage channel (shunt drop / +-4 mV offset error, A.3)
  seed: 8
