# Single elastic joint with the FSJ-like progressive spring (docs/models.md, single_joint_fsj).
# Same link as single_joint (the model file is shared); parameters and sources:
# models/README.md.
description: "Single elastic joint: 1 kg pendulum (0.5 m), FSJ-like spring at sigma = 5 deg, B = 0.05 kg m^2"
model: ../single_joint/single_joint.urdf
base_body: base
gravity: [0.0, 0.0, -9.81]
joints:
  joint: !Elastic
    spring: !Fsj {sigma: 0.0872664626}
    motor_inertia: 0.05
    motor_viscous: 0.0
    motor_coulomb: 0.0
    link_damping: 0.0
default_positions:
  joint: 0.0
