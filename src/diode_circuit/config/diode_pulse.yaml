# Open-loop pulse train of A.6 / Table A.5 (amplitude 5 V, offset 5 V, width 32 %):
#   ros2 run diode_circuit diode_rig --ros-args --params-file diode_pulse.yaml
diode_rig:
  ros__parameters:
    circuit: V.3
    model: physical         # the smooth true diode (physical_diode); polynomial, pwa
    source: pulse
    offset: 5.0             # V, Table A.5
    amplitude: 5.0          # V, Table A.5 (3.4 V fails to switch)
    width: 0.32             # Table A.5 (18 %: still switches here, see table-a5)
    period: 0.1             # s (not printed)
    t_end: 0.4
    dt: 0.0005
    min_subscribers: 1      # recorder
