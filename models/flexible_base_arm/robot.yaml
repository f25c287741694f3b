# Ott, Albu-Schaeffer, Hirzinger (IROS 2006) Sec. IV: planar 3-DoF rigid arm on a
# 1-DoF flexible base (docs/models.md, flexible_base_arm). Motion in the world x-z plane,
# all joint axes -y, gravity -z. Every value and its source: models/README.md.
description: "Ott's planar 3-DoF rigid arm on a 1-DoF flexible base (K_b = 10000 Nm/rad, D_b = 1400 Nms/rad)"
model: flexible_base_arm.urdf
base_body: ground
gravity: [0.0, 0.0, -9.81]
joints:
  base_joint: !PassiveElastic
    spring: !Linear {stiffness: 10000.0}
    damping: 1400.0
  joint1: !Rigid {motor_inertia: 0.0}
  joint2: !Rigid {motor_inertia: 0.0}
  joint3: !Rigid {motor_inertia: 0.0}
# Initial configuration (as in Ott Sec. IV: no gravity load on the base
# coordinate): link 1 at 120 deg, link 2 horizontal (+x), link 3 pointing down
# (absolute angles in the x-z plane). The arm's CoM is then exactly above the
# base axis (3.2 cos a1 + 1.6 cos a2 + 0.4 cos a3 = 0), so the gravity torque on
# base_joint is zero and the base deflection starts at zero. ee at (0.2, 0.646) m.
default_positions:
  base_joint: 0.0
  joint1: 2.0943951023931953
  joint2: -2.0943951023931953
  joint3: -1.5707963267948966
