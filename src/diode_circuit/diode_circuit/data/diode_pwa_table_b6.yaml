# Four-cell PWA diode characteristic h(x1) = k_n x1 + d_n (A, V), Table B.6 of Paper B.
# Cell boundaries W1..W3 in V; slopes k in A/V; offsets d in A.
source: Table B.6 (Paper B, B.7)
breaks: [0.0411, 0.3252, 0.4342]          # W1, W2, W3 [V]
slopes: [0.1026, -0.0135, 0.0, 0.0563]   # k_I..k_IV [A/V]
offsets: [0.0, 0.0048, 0.0004, -0.0241]  # d_I..d_IV [A]
names: [I, II, III, IV]
printed_offsets: [0.0, 0.048, 0.0004, -0.0241]
fix: >-
  Cell II offset printed as 0.048 A makes the characteristic jump by a factor of ten at W1
  (4.2 mA -> 47.4 mA). With d_II = 0.0048 A the cells meet at W1, W2 and W3 to within 0.1 mA
  and the peak (4.2 mA at 41 mV) and valley (0.4 mA at 325 mV) sit near the data sheet's
  (docs: /work/shared/PARAMETERS.md, "What is wrong in the printed tables").
