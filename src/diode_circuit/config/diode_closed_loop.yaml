# Closed loop of B.6 through the node graph: diode_rig (stepper) + controller (state feedback)
# + recorder. Table B.5: k1 = 10, k2 = 5, k_i = 30000 on circuit V.3; reference pulses of
# 50 % width (0.2 V here: the limit cycle). Usage:
#   ros2 run diode_circuit diode_rig --ros-args --params-file diode_closed_loop.yaml
#   ros2 run pwa_controller controller --ros-args --params-file diode_closed_loop.yaml
diode_rig:
  ros__parameters:
    circuit: V.3            # Table A.4
    model: physical         # the smooth true diode; polynomial (identified 2.7), pwa (B.6)
    source: command
    reference: 0.2          # V, Table B.5 (0.025, 0.2, 0.5)
    reference_width: 0.5    # Table B.5
    reference_period: 0.2   # s (not printed)
    u_min: -1000.0          # V; 0.0 for the rig's positive-only output (B.6.3)
    u_max: 1000.0
    t_end: 0.4
    dt: 0.0005              # 2 kHz (B.3)
    min_subscribers: 2      # controller + recorder
controller:
  ros__parameters:
    law: state_feedback
    state_fields: [x1, x2]
    output_field: x1
    reference_field: r
    gains: [10.0, 5.0]      # k1, k2 (Table B.5)
    ki: 30000.0             # Table B.5; -30000.0 for the unstable case of B.8
    ff: 0.0                 # (B.9): no feed-forward
    u_min: -1000.0
    u_max: 1000.0
    with_setpoint: false
    dt: 0.0005
