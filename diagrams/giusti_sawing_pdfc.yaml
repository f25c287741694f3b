# Giusti Table II / Fig. 6: sawing motion under PDFC with Lambda reduced online to
# 50 % at t = 7 s and to 25 % at t = 14 s (our phase boundaries: 0-7, 7-14, 14-20 s).
description: "Giusti Fig. 6: sawing (Table II), PDFC with Lambda 100/50/25 % (0-7/7-14/14-20 s)"
robot: centauro_arm
trajectory: !ViaPointsFile {file: data/giusti_table2_sawing.yaml}
controller: !Pdfc
  # Paper gains (Giusti Sec. IV-D) with the printed K_CB1 and K_CB3 rows swapped:
  # as printed, cb_j has poles near -0.017 rad/s (no tracking at all); swapped,
  # joints 5-7 follow the K_G rule with K_G ~ 125 rad/s and joints 1-4 have poles
  # at about -39 and -5.7 +- 39j (-39, -5.5 +- 55j for joints 2-4).
  kcb1: [60000.0, 120000.0, 120000.0, 120000.0, 2000000.0, 2000000.0, 2000000.0]
  kcb2: [2000.0, 3500.0, 3500.0, 3500.0, 50000.0, 50000.0, 50000.0]
  kcb3: [50.0, 50.0, 50.0, 50.0, 375.0, 375.0, 375.0]
  lam: [70.0, 40.0, 40.0, 40.0, 20.0, 20.0, 20.0]
  lam_times: [7.0, 14.0]
  lam_scales: [0.5, 0.25]
  friction: desired
  # Elastic joints: the PD reads the motor velocity theta_dot (and the comparison
  # run's filter the motor readings, Giusti IV-C); e = q - q_d (link).
  measurement: motor
# Kalman filter of the fwd-ID/PB comparison run (PDFC reads no estimates; Giusti
# Sec. IV-C uses the filter in every experiment).
estimator: {snap_intensity: 1.0e+7, position_std: 1.0e-4, velocity_std: 2.0e-3, lowpass_cutoff: 5.0, period: 0.001}
sensor_noise: {position_std: 1.0e-4, velocity_std: 2.0e-3, period: 0.001}
control_period: 0.001
duration: 20.0
