# Giusti Table III / Fig. 5: ID/PB (Giusti (18)) carrying a 4 kg payload at the
# flange that the controller does not know; Kalman estimates, 1 kHz.
description: "Giusti Fig. 5: Table III trajectory, ID/PB with an unknown 4 kg payload, 1 kHz"
robot: centauro_arm
payload: {mass: 4.0, body: arm_ee, offset: [0.0, 0.0, 0.0]}
trajectory: !ViaPointsFile {file: data/giusti_table3_payload.yaml}
controller: !IdPb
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
duration: 20.0
