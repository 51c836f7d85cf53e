# R, C, L component sets of the tunnel-diode circuit (SI units: ohm, farad, henry).
# source: Table A.1 / B.1 (reference values of Khalil [8] and the first experimental set),
#         Table A.4 / B.4 (V.1-V.3; V.3 chosen for all further experiments, A.5 / B.5).
reference:
  R: 1500.0      # ohm   Table A.1, reference values [8]
  C: 2.0e-12     # F     Table A.1
  L: 5.0e-6      # H     Table A.1
  source: Table A.1 (reference values [8])
experimental:
  R: 1500.0
  C: 12.0e-12
  L: 4.7e-6
  source: Table A.1 / B.1 (experimental values; identical to V.1)
V.1:
  R: 1500.0
  C: 12.0e-12
  L: 4.7e-6
  source: Table A.4 / B.4
V.2:
  R: 1500.0
  C: 22.0e-6
  L: 1.0e-3
  source: Table A.4 / B.4
V.3:
  R: 1500.0
  C: 47.0e-6
  L: 1.0e-3
  source: Table A.4 / B.4; Table B.5 (closed loop)
