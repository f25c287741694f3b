# Giusti et al. (T-RO): how robust are classical inverse dynamics (ID, Giusti (8)),
# ID/PB (18) and fwd-ID/PB (19) to what the controller does not know? Table III's
# trajectory (Fig. 5) with an unknown payload at the flange and a controller whose
# link masses and inertias are wrong by a factor (controller_mass_scale: the
# plant keeps the robot file's), each with two sensor-noise seeds. The 0.1 rad
# line is the giusti.payload_bounded claim's bound, fixed there before any result.
title: "Giusti: max tracking error over unknown payload x controller mass error"
description: >
  Max joint-space tracking error ||q - q_d|| of classical ID, ID/PB and fwd-ID/PB
  on Giusti's Table III trajectory (20 s, 1 kHz, Kalman estimates, sensor noise)
  over an unknown payload of 0-6 kg at the flange and a controller model whose
  link masses and inertias are 30 % too light to 30 % too heavy (the plant is
  unchanged), two noise seeds per point (discrete plant). The line is the 0.1 rad
  bound of the giusti.payload_bounded claim.
base: giusti_payload_idpb
# The discrete plant (MultibodyPlant stepping at the 1 ms control period) is about
# twice as fast as the continuous one here and gives the same max error to 0.1 %
# on the shipped payload run.
set: {plant: discrete}
cases:
  - label: ID
    set: {controller: !ClassicalId {extra_pole: [100.0]}}
  - label: ID/PB
  - label: fwd-ID/PB
    set: {controller: !FwdIdPb {}}
axes:
  - {path: payload.mass, label: payload, unit: kg, values: [0.0, 2.0, 4.0, 6.0],
     full_values: [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0]}
  - {path: controller_mass_scale, label: controller mass scale, values: [0.7, 0.85, 1.0, 1.15, 1.3],
     full_values: [0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.15, 1.2, 1.25, 1.3]}
  - {path: sensor_noise.seed, label: noise seed, values: [0, 1], full_values: [0, 1, 2, 3, 4]}
metrics: [max_error_norm, final_error_norm, peak_torque, diverged]
figures:
  - !HeatMap {metric: max_error_norm, x: payload.mass, y: controller_mass_scale, reduce: max,
              log: true, threshold: 0.1}
  - !Strip {metric: max_error_norm, x: payload.mass, over: sensor_noise.seed,
            where: {controller_mass_scale: 1.0}, log: true}
  - !HeatMap {metric: peak_torque, x: payload.mass, y: controller_mass_scale, reduce: max}
