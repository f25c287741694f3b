# Ott, Albu-Schaeffer, Hirzinger (IROS 2006) Sec. IV, Figs. 8-9 (stiffness test):
# starting from the final configuration of the 0.5 m move, an end-effector torque
# filtered by 1/(s^2 + 2 s + 1) to 5 Nm acts on the arm, under
# the flexible-base compliance controller, 3 iterations of Ott (9).
# Expected: e_r -> 5 / 50 = 0.1 rad, e_t -> 0.
# The 5 Nm torque is the scenario key external_torque: !EndEffectorTorque
# {magnitude: 5.0, frame: ee, axis: [0.0, -1.0, 0.0]}, which the reproduction
# (ej_drake/papers/ott/experiment.py) adds with the move's final posture as
# initial_offset; run alone (ej-drake run) this file holds the pose without it.
description: "Ott Figs. 8-9: filtered 5 Nm end-effector torque (added by the experiment), 3 iterations"
robot: flexible_base_arm
# No motion of the set point: zero task-space displacement.
trajectory: !Hold {positions: [0.0, 0.0, 0.0]}
# Initial joints: the final configuration of ott_move_3iter (rounded; the
# experiment replaces it with the simulated final configuration of the matching
# move run).
initial_offset: [0.6929071, -0.4565324, -1.8032010]
controller: !OttCompliance
  frame: ee
  stiffness: [100.0, 100.0, 50.0]
  damping: [20.0, 20.0, 10.0]
  # The final set point of the move: initial ee pose + (0.5, 0, 0).
  set_point: [0.7, 0.6464101615137755, -1.5707963267948966]
  iterations: 3
  reference: false
# Continuous control (the paper's simulation has no sampling).
control_period: 0.0
# Logging period (s): 10 ms is enough for the figures and lets the integrator take long steps.
log_period: 0.01
duration: 25.0
