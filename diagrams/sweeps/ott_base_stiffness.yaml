# Ott et al. (IROS 2006): the quasi-static base estimate (8)-(9) is a contraction
# when alpha_g + alpha_c < 1 (Assumptions 1-2, in the K_b-norm), and both scale with
# 1 / K_b. The 0.5 m move of Figs. 4-7 over the base stiffness (both the plant's and
# the controller's model: passive_spring_scale), from the paper's K_b down past the
# sampled assumption boundary: with 3 and 5 iterations (the controller refuses to
# build where the sampled assumptions fail; those rows say so and still give the
# sampled alpha), and with 3 iterations built anyway (override_assumptions).
title: "Ott: steady-state error and contraction factor over base stiffness"
description: >
  Ott's 0.5 m move (Figs. 4-7, continuous control and plant, 15 s) with the base
  stiffness K_b scaled from 1 (10000 Nm/rad) down to 0.01, for 3 and 5 iterations
  of (9) and for 3 iterations with the assumption check overridden. Measured: the
  steady-state translational task error at the end of the run, and the sampled
  contraction factor sup ||dT/dx_b||_K and alpha_g + alpha_c of the Assumption 1-2
  check (line: 1, where the guarantee ends). Below the boundary the controller
  refuses to build unless overridden; the table gives the reason.
base: ott_move_3iter
# 15 s: the filtered 0.5 m step is within 3e-6 m of its goal. The desired signal
# of Ott's controller is a task-space displacement, so |q - q_d| starts near 2 rad
# (the joint angles); only a state far off (10 rad) or not finite counts as diverged.
set: {duration: 15.0}
diverged_error: 10.0
cases:
  - label: 3 iterations
  - label: 5 iterations
    set: {controller: !OttCompliance {iterations: 5}}
  - label: 3 iterations, assumptions overridden
    set: {controller: !OttCompliance {override_assumptions: true}}
axes:
  - {path: passive_spring_scale, label: K_b / 10000 Nm/rad, low: 0.01, high: 1.0, num: 11,
     spacing: log, full_num: 41}
metrics: [ott_task_error, ott_orientation_error, ott_contraction, ott_alpha,
          ott_local_contraction, diverged]
figures:
  - !Lines {metric: ott_task_error, x: passive_spring_scale, log_x: true, log_y: true}
  - !Lines {metric: ott_alpha, x: passive_spring_scale, log_x: true, log_y: true, threshold: 1.0}
  - !Lines {metric: ott_contraction, x: passive_spring_scale, log_x: true, log_y: true,
            threshold: 1.0}
