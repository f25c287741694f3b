# 4 FSJ joints of a DLR Hand-Arm-System-like arm (Keppler et al., CDC 2016;
# docs/models.md, hand_arm). Left arm on a stand, shoulder 1.0 m above the floor.
# Parameters and sources: models/README.md.
description: "Hand-Arm-System-like 4-DoF arm, FSJ-like springs at sigma = 5 deg, B = 0.4 kg m^2, 65 Nm motors"
model: hand_arm.urdf
base_body: stand
gravity: [0.0, 0.0, -9.81]
coulomb_velocity_scale: 0.01
joints:
  shoulder_flexion: !Elastic
    spring: !Fsj {sigma: 0.0872664626}
    motor_inertia: 0.4
    motor_viscous: 0.3
    motor_coulomb: 0.5
    link_damping: 0.0
    torque_limit: 65.0
  shoulder_abduction: !Elastic
    spring: !Fsj {sigma: 0.0872664626}
    motor_inertia: 0.4
    motor_viscous: 0.3
    motor_coulomb: 0.5
    link_damping: 0.0
    torque_limit: 65.0
  upper_arm_rotation: !Elastic
    spring: !Fsj {sigma: 0.0872664626}
    motor_inertia: 0.4
    motor_viscous: 0.3
    motor_coulomb: 0.5
    link_damping: 0.0
    torque_limit: 65.0
  elbow_flexion: !Elastic
    spring: !Fsj {sigma: 0.0872664626}
    motor_inertia: 0.4
    motor_viscous: 0.3
    motor_coulomb: 0.5
    link_damping: 0.0
    torque_limit: 65.0
# Hold posture for the impact experiment: upper arm raised 0.3 rad forward and
# 0.2 rad sideways, elbow bent 1.3 rad (forearm about horizontal, pointing
# forward), away from the shoulder gimbal singularity (abduction = +-pi/2).
default_positions:
  shoulder_flexion: 0.3
  shoulder_abduction: 0.2
  upper_arm_rotation: 0.0
  elbow_flexion: 1.3
