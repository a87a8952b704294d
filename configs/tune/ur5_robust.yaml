# UR5, 6-D pose task (configs/ur5_circle_pose.yaml): tune NRFTC's super-twisting gains over the scorecard's
# perturbations (nominal, controller masses -20 % / +20 %, a 1 kg payload, sensing noise, 1- and 3-period sensing
# delays, a 5 ms torque lag, friction, a 20 N push at t = 3 s), each alone, for the worst max |e| after 2 s.
name: ur5_robust
description: "UR5 pose circle: NRFTC's k1, k2 over the scorecard's perturbations (worst case)"
base: ../ur5_circle_pose.yaml
set: {sim.T: 6.0, output.transient: 2.0}
controller: NRFTC
params:
  k1: [1, 300, log]
  k2: [1, 3000, log]
scenarios: [scorecard]
objective: {type: worst, metric: max_abs_after}
constraints: ["max_abs_tau <= effort", "joint_limit_violations == 0"]
sampler: tpe
trials: 24
batch: 4
seed: 0
start: [theory, base]
