# Ott, Albu-Schaeffer, Hirzinger (IROS 2006) Sec. IV, Figs. 4-7: the virtual
# equilibrium moves 0.5 m along x through 1/(s^2 + 2 s + 1), under
# the flexible-base compliance controller, 3 iterations of Ott (9).
# K_d = diag(100, 100, 50), D_d = diag(20, 20, 10) (task coordinates x, z, angle
# of the "ee" frame). Run by ej_drake.papers.ott (`ej-drake reproduce --paper ott`).
description: "Ott Figs. 4-7: 0.5 m filtered move along x, flexible-base compliance, 3 iterations"
robot: flexible_base_arm
# The Ott controller reads the trajectory as a task-space displacement of its
# set point (x, z, angle; m, rad): 0 -> (0.5, 0, 0) at t0 = 0.
trajectory: !FilteredStep {start: [0.0, 0.0, 0.0], goal: [0.5, 0.0, 0.0], t0: 0.0}
# q_d(0) = 0 here (a task displacement), so the initial joint configuration is
# given as the offset: Ott Fig. 3 (dashed), the arm's CoM above the base axis,
# no gravity load on the base (robot.yaml default_positions).
initial_offset: [2.0943951023931953, -2.0943951023931953, -1.5707963267948966]
controller: !OttCompliance
  frame: ee
  stiffness: [100.0, 100.0, 50.0]
  damping: [20.0, 20.0, 10.0]
  # The ee pose (x, z, angle) at the initial configuration with the base at rest.
  set_point: [0.2, 0.6464101615137755, -1.5707963267948966]
  iterations: 3
  reference: false
# Continuous control (the paper's simulation has no sampling).
control_period: 0.0
# Logging period (s): 10 ms is enough for the figures and lets the integrator take long steps.
log_period: 0.01
duration: 25.0
