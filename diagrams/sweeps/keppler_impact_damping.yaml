# Keppler et al. (CDC 2016) Fig. 5: the rope pendulum hits the hand of the holding
# arm. How long until every link error is back within 1 deg, over the pendulum's
# mass and the modal link-side damping factor xi_D of Keppler's controller (xi_KD
# 0.7 as in the paper), beside the baseline motor PD (kp 300, kd 20, as in
# hand_arm_hold.yaml), which has no damping factor. The 0.3 s line is the
# keppler.impact_settling claim's bound, fixed there before any result.
title: "Keppler: impact settling time over pendulum mass x modal damping"
description: >
  Settling time into +-1 deg after the rope pendulum's first contact with the
  hand (Keppler Fig. 5 set-up, continuous plant with Drake point contact, 2 s),
  over the pendulum mass and Keppler's modal link-side damping factor xi_D, and
  for the motor PD over the mass alone. inf: still outside the band at the next
  contact (impact_contacts counts them) or at the end of the run. The line is the 0.3 s bound of the
  keppler.impact_settling claim.
base: keppler_hold
# Start at rest on the hold posture (the impact run of the claims), 2 s.
set: {initial_offset: [], duration: 2.0}
pendulum: {mass: 3.0}
cases:
  - label: Keppler
  - label: motor PD
    set: {controller: !MotorPd {kp: [300.0, 300.0, 300.0, 300.0], kd: [20.0, 20.0, 20.0, 20.0]}}
    skip_axes: [controller.xi_d.0]
axes:
  - {path: pendulum.mass, label: pendulum mass, unit: kg, values: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
     full_values: [0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 2.75, 3.0, 3.25, 3.5, 3.75,
                   4.0, 4.5, 5.0, 5.5, 6.0, 7.0]}
  - {path: controller.xi_d.0, label: xi_D, values: [0.1, 0.3, 0.5, 0.7, 0.9, 1.1],
     full_values: [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65,
                   0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.4]}
metrics: [impact_settling_time, impact_peak_error, impact_contacts, peak_torque, diverged]
figures:
  - !HeatMap {metric: impact_settling_time, x: pendulum.mass, y: controller.xi_d.0, reduce: max,
              threshold: 0.3}
  - !Lines {metric: impact_settling_time, x: pendulum.mass, series: controller.xi_d.0,
            threshold: 0.3}
  - !Lines {metric: impact_peak_error, x: pendulum.mass, series: controller.xi_d.0}
