# Keppler's impact test (Fig. 5): the Keppler controller holds the posture while a
# 3 kg sphere on a 0.6 m rope, released at 45 deg, swings into the hand and bounces
# off (Drake point contact). The claim keppler.impact_settling runs this set-up.
description: "Keppler Fig. 5: the rope pendulum hits the holding hand, modal damping"
robot: hand_arm
trajectory: !Hold {positions: [0.3, 0.2, 0.0, 1.3]}
controller: !KepplerPb
  kp: [1000.0, 900.0, 750.0, 750.0]
  damping: modal
  xi_d: [0.5]
  xi_kd: [0.7]
environment: !RopePendulum {mass: 3.0}
control_period: 0.001
duration: 2.0
check: {port: tracking_error_velocity}
