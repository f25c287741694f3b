# Single elastic joint (tutorials, tests): a free choice (docs/models.md, single_joint).
# 1 kg point-mass-like pendulum, 0.5 m, horizontal axis; linear spring.
# Parameters and sources: models/README.md.
description: "Single elastic joint: 1 kg pendulum (0.5 m), linear spring K = 100 Nm/rad, B = 0.05 kg m^2"
model: single_joint.urdf
base_body: base
gravity: [0.0, 0.0, -9.81]
joints:
  joint: !Elastic
    spring: !Linear {stiffness: 100.0}
    motor_inertia: 0.05
    motor_viscous: 0.0
    motor_coulomb: 0.0
    link_damping: 0.0
default_positions:
  joint: 0.0
