# Keppler controller holding the impact posture of Fig. 5 (no impact in this file;
# the 3 kg rope pendulum is in keppler_impact.yaml).
description: "Keppler hold posture (Fig. 5 set-up without the pendulum), modal damping"
robot: hand_arm
trajectory: !Hold {positions: [0.3, 0.2, 0.0, 1.3]}
initial_offset: [0.02, 0.02, -0.02, 0.02]
controller: !KepplerPb
  kp: [1000.0, 900.0, 750.0, 750.0]
  damping: modal
  xi_d: [0.5]
  xi_kd: [0.7]
control_period: 0.001
duration: 1.0
# ej-drake check: Keppler's passivity port (31), tau_ext -> q~dot = v - qd_d (at the
# final hold the same linearization as link_velocity; the storage S = (27) + (28)).
check: {port: tracking_error_velocity}
