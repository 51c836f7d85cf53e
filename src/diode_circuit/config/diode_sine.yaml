# Open-loop 10 Hz sweep of A.5 (Fig. A.10): u = 5 - 5 cos(2 pi 10 t) V:
#   ros2 run diode_circuit diode_rig --ros-args --params-file diode_sine.yaml
diode_rig:
  ros__parameters:
    circuit: V.3
    model: physical         # the smooth true diode (physical_diode); polynomial, pwa
    source: sine
    offset: 5.0             # V, A.5
    amplitude: 5.0          # V, A.5
    frequency: 10.0         # Hz, A.5
    t_end: 0.2
    dt: 0.0005
    min_subscribers: 1      # recorder
