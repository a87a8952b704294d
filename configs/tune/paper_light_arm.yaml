# The paper's two-link arm with 1 kg links (every link; plant and model alike): the published NRFTC gains
# (k1 = 9, k2 = 11) fail there, and no k2 up to 320 restores them with k1 = 9 (configs/sweeps/paper_mass_gain.yaml).
# Tune NRFTC's super-twisting gains under the paper's human force and joint disturbance (in the base config).
name: paper_light_arm
description: "Two-link arm, 1 kg links: NRFTC's k1, k2 for the worst max |e| after the transient"
base: ../paper_table2.yaml
set: {sim.T: 6.0, urdf.mass: 1.0}        # the human force acts from t = 4 s
controller: NRFTC
params:
  k1: [1, 1000, log]
  k2: [1, 10000, log]
scenarios: [nominal]
objective: {type: worst, metric: max_abs_after}
constraints: ["joint_limit_violations == 0"]
sampler: tpe
trials: 40
batch: 4
seed: 0
start: [theory, base]
