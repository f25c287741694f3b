# Ott's compliance controller with the 6-D task (position + rotation vector of
# "ee") on a spatial 6-DoF arm on a 2-DoF flexible base (models/flexible_base_arm_3d,
# estimates). As in Ott's 0.5 m move, the trajectory's first 6 entries are a
# task-space displacement (m, rad) added to the set point (here the default pose
# with the base at rest), filtered by 1/(s^2 + 2 s + 1): 5 cm along x, -3 cm along
# z and 0.1 rad about z. The arm starts at its default posture (initial_offset; the
# displacement starts at 0); its weight bends the base, which the controller
# estimates from the arm joints with 5 iterations of Ott (9).
description: "Ott 6-D task: spatial 6-DoF arm on a 2-DoF flexible base, filtered 6-D move (5 iterations)"
robot: flexible_base_arm_3d
trajectory: !FilteredStep {start: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0], goal: [0.05, 0.0, -0.03, 0.0, 0.0, 0.1], t0: 0.0}
initial_offset: [0.3, -0.5, 1.2, 0.2, 0.7, 0.1]
controller: !OttCompliance
  frame: ee
  task: spatial
  stiffness: [400.0, 400.0, 400.0, 40.0, 40.0, 40.0]
  damping: [60.0, 60.0, 60.0, 2.0, 2.0, 2.0]
  set_point: []
  iterations: 5
control_period: 0.0
log_period: 0.01
duration: 10.0
