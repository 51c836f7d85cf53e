# The tutorial's system as a graph file (format of pwa_bringup.graph; docs/tutorial.md):
# the pendulum model file run by the generic plant node, the generic state-feedback
# controller (no supervisor) and the recorder. Run from the repository root:
#   scenario --graph examples/pendulum/graph.yaml --params-file out/tutorial/gains.yaml \
#            --bag out/tutorial/bag   (docs/tutorial.md, section 7)
# model_file is taken from the working directory of `scenario` (the nodes inherit it);
# the gains, the reference, the torque limits and dt come from the --params-file that
# examples/pendulum/design.py --params writes (the graph does not run without it).
format: 1
name: pendulum
description: pendulum with friction and a saturated torque, held at an angle by PI state feedback
source: examples/pendulum (pendulum.py, the model; design.py, the gains)
stepper: plant
recorder: recorder
expect: [measurement, command]
nodes:
  - name: recorder
    package: pwa_bringup
    executable: recorder
    parameters: {topics: [measurement, command, run_status, run_info, /clock]}
  - name: controller
    package: pwa_controller
    executable: controller
    parameters: {law: state_feedback, with_setpoint: false, state_fields: [theta, omega],
                 output_field: theta}
  - name: plant
    package: pwa_plant
    executable: pwa_model_plant
    parameters: {model_file: out/tutorial/pendulum.yaml, x0: [0.0, 0.0]}
# where this host has fewer CPUs than the three processes (2 CPUs): the plant on one, the
# controller that answers it and the recorder on the other (pwa_bringup.placement)
placement:
  - [plant]
  - [controller, recorder]
