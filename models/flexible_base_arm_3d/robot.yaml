# A spatial 6-DoF rigid arm on a 2-DoF flexible base (roll and pitch): the 3-D
# counterpart of flexible_base_arm, for Ott's 6-D Cartesian task. Illustrative
# estimates (models/README.md section 5); the base springs and dampers are the
# planar model's (Ott Sec. IV: K_b = 10000 Nm/rad, D_b = 1400 Nms/rad) on each axis.
description: "Spatial 6-DoF arm on a 2-DoF flexible base (estimates; K_b = 10000 Nm/rad, D_b = 1400 Nms/rad per axis)"
model: flexible_base_arm_3d.urdf
base_body: ground
gravity: [0.0, 0.0, -9.81]
joints:
  base_roll: !PassiveElastic
    spring: !Linear {stiffness: 10000.0}
    damping: 1400.0
  base_pitch: !PassiveElastic
    spring: !Linear {stiffness: 10000.0}
    damping: 1400.0
  j1: !Rigid {motor_inertia: 0.0}
  j2: !Rigid {motor_inertia: 0.0}
  j3: !Rigid {motor_inertia: 0.0}
  j4: !Rigid {motor_inertia: 0.0}
  j5: !Rigid {motor_inertia: 0.0}
  j6: !Rigid {motor_inertia: 0.0}
# Hold posture (estimate): upper arm 0.5 rad up, elbow bent 1.2 rad down, wrist
# pitch 0.7 rad (off the wrist singularity j5 = 0, where j4 and j6 align), a small
# yaw so no axis is parallel to a base axis.
default_positions:
  base_roll: 0.0
  base_pitch: 0.0
  j1: 0.3
  j2: -0.5
  j3: 1.2
  j4: 0.2
  j5: 0.7
  j6: 0.1
