# Data-sheet points of the GE 1N3716 tunnel diode (V, A).
source: Table A.2 / B.2 ([9] / [27])
peak: {v: 0.065, i: 4.7e-3}      # V_P, I_P
valley: {v: 0.350, i: 0.6e-3}    # V_V, I_V
forward: {v: 0.500, i: 4.7e-3}   # V_FP at I_FP (Table B.2)
