# Where the published super-twisting gains (k1 = 9, k2 = 11) stop working as the arm gets lighter,
# and which k2 restores them: the two-link arm's link masses from 1 to 10 kg (plant and model alike,
# via the sweep-only key urdf.mass, see docs/sweeps.md) against NRFTC's k2.
name: paper_mass_gain
description: "Two-link arm (paper Section V-A): link masses 1-10 kg x NRFTC's super-twisting gain k2"
base: ../paper_table2.yaml
set: {sim.T: 6.0}                    # the human force starts at t = 4 s; 2 s of it are enough
controllers: [NRFTC]
axes:
  - {key: urdf.mass, name: link_mass, values: [1.0, 2.0, 3.0, 5.0, 7.0, 10.0]}   # [kg], every link
  - {key: "controllers[NRFTC].params.k2", name: k2, unit: "m/s^3", values: [3.0, 5.0, 11.0, 20.0, 40.0, 80.0, 160.0, 320.0]}
mode: grid
repeats: 1
seed: 0
success: {max_abs_after: 1.0e-3}     # works: |e| <= 1 mm on both axes after the 2 s transient
