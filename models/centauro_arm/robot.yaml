# 7-DoF CENTAURO-like arm of Giusti et al. (T-RO): joints 1-4 elastic (harmonic
# drive + 6000 Nm/rad torque sensor), joints 5-7 rigid (21000 Nm/rad, treated as
# rigid in the paper). Every value and its source: docs/models.md and
# models/README.md. Motor friction values are estimates.
description: "CENTAURO-like 7-DoF arm (Giusti et al.): elastic joints 1-4 (6000 Nm/rad), rigid 5-7"
model: centauro_arm.urdf
base_body: torso
gravity: [0.0, 0.0, -9.81]
coulomb_velocity_scale: 0.01
joints:
  j_arm1_1: !Elastic
    spring: !Linear {stiffness: 6000.0}
    motor_inertia: 1.181
    motor_viscous: 10.0
    motor_coulomb: 6.4
    link_damping: 0.0
    spring_damping: 0.05
    torque_limit: 147.0
    velocity_limit: 5.7
  j_arm1_2: !Elastic
    spring: !Linear {stiffness: 6000.0}
    motor_inertia: 1.181
    motor_viscous: 10.0
    motor_coulomb: 6.4
    link_damping: 0.0
    spring_damping: 0.05
    torque_limit: 147.0
    velocity_limit: 5.7
  j_arm1_3: !Elastic
    spring: !Linear {stiffness: 6000.0}
    motor_inertia: 0.846
    motor_viscous: 10.0
    motor_coulomb: 6.4
    link_damping: 0.0
    spring_damping: 0.05
    torque_limit: 147.0
    velocity_limit: 8.2
  j_arm1_4: !Elastic
    spring: !Linear {stiffness: 6000.0}
    motor_inertia: 0.846
    motor_viscous: 10.0
    motor_coulomb: 6.4
    link_damping: 0.0
    spring_damping: 0.05
    torque_limit: 147.0
    velocity_limit: 8.2
  j_arm1_5: !Rigid
    motor_inertia: 0.163
    motor_viscous: 1.5
    motor_coulomb: 2.0
    link_damping: 0.0
    torque_limit: 55.0
    velocity_limit: 11.6
  j_arm1_6: !Rigid
    motor_inertia: 0.163
    motor_viscous: 1.5
    motor_coulomb: 2.0
    link_damping: 0.0
    torque_limit: 55.0
    velocity_limit: 11.6
  j_arm1_7: !Rigid
    motor_inertia: 0.126
    motor_viscous: 1.5
    motor_coulomb: 2.0
    link_damping: 0.0
    torque_limit: 27.0
    velocity_limit: 20.3
# Hold posture (estimate): elbow bent 1.4 rad, hand in front of the body
# (arm_ee at about (0.33, -0.02, -0.25) m in the torso frame), wrist away from
# its singularity q6 = 0 (axes 5 and 7 coincide there); smallest singular value
# of the 6x7 arm_ee Jacobian 0.117 (0.017 at the hanging zero pose).
default_positions:
  j_arm1_1: 0.2
  j_arm1_2: -0.2
  j_arm1_3: 0.3
  j_arm1_4: -1.4
  j_arm1_5: 0.3
  j_arm1_6: -0.6
  j_arm1_7: 0.0
