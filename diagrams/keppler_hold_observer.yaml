# Keppler controller holding the Fig. 5 posture with a momentum observer: the
# observer's estimate of tau_ext (De Luca's residual, tau_J from the measured
# deflection) and its filtered rate enter the controller's model-based link
# acceleration and jerk (Keppler footnote 6) instead of tau_ext = 0; sensor noise.
description: "Keppler hold with a momentum observer (K_O 100 1/s) feeding tau_ext, sensor noise"
robot: hand_arm
trajectory: !Hold {positions: [0.3, 0.2, 0.0, 1.3]}
initial_offset: [0.02, 0.02, -0.02, 0.02]
controller: !KepplerPb
  kp: [1000.0, 900.0, 750.0, 750.0]
  damping: modal
  xi_d: [0.5]
  xi_kd: [0.7]
  external_torque: observer
observer: {gain: [100.0], rate_gain: [1000.0], torque: model}
sensor_noise: {position_std: 1.0e-4, velocity_std: 2.0e-3, period: 0.001, seed: 0}
control_period: 0.001
duration: 1.0
check: {port: tracking_error_velocity}
