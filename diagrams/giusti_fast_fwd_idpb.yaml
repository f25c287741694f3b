# Giusti Table IV / Fig. 4: fast trajectory under fwd-ID/PB (Giusti (19)) at 1 kHz,
# accelerations and jerks from the kinematic Kalman filter + 5 rad/s low-pass,
# noisy position/velocity sensors. Friction fed forward at the desired velocity.
description: "Giusti Fig. 4: fast Table IV trajectory, fwd-ID/PB with Kalman estimates, 1 kHz"
robot: centauro_arm
trajectory: !ViaPointsFile {file: data/giusti_table4_fast.yaml}
controller: !FwdIdPb
  # Paper gains (Giusti Sec. IV-D) with the printed K_CB1 and K_CB3 rows swapped:
  # as printed, cb_j has poles near -0.017 rad/s (no tracking at all); swapped,
  # joints 5-7 follow the K_G rule with K_G ~ 125 rad/s and joints 1-4 have poles
  # at about -39 and -5.7 +- 39j (-39, -5.5 +- 55j for joints 2-4).
  kcb1: [60000.0, 120000.0, 120000.0, 120000.0, 2000000.0, 2000000.0, 2000000.0]
  kcb2: [2000.0, 3500.0, 3500.0, 3500.0, 50000.0, 50000.0, 50000.0]
  kcb3: [50.0, 50.0, 50.0, 50.0, 375.0, 375.0, 375.0]
  lam: [70.0, 40.0, 40.0, 40.0, 20.0, 20.0, 20.0]
  derivatives: estimate
  # Rigid joints 5-7 (virtual elastic joints): their qdd, q3 rows from their own rows
  # of the model with the virtual spring torques the controller sets and the filter's
  # elastic rows (De Luca's block partition, [35]; controllers/giusti/).
  virtual_derivatives: block
  # Elastic joints: the filter reads the motor position and velocity (Giusti IV-C) and
  # the law feeds back the motor velocity theta_dot; e = q - q_d (link).
  measurement: motor
  friction: desired
estimator: {snap_intensity: 1.0e+7, position_std: 1.0e-4, velocity_std: 2.0e-3, lowpass_cutoff: 5.0, period: 0.001}
sensor_noise: {position_std: 1.0e-4, velocity_std: 2.0e-3, period: 0.001}
control_period: 0.001
duration: 11.0
