# Section V-A of the paper on MuJoCo: configs/paper_table2.yaml unchanged but for `plant.engine: mujoco` (and the
# name). The arm, the RK4 plant at 1 ms and every controller are the same; MuJoCo's forward dynamics replaces
# Pinocchio's ABA at each RK4 stage (docs/engines.md). Contacts off (no scene): the metrics equal
# configs/paper_table2.yaml's to rounding (tests/test_engine_mujoco_runs.py; measured 2.8e-14 relative).
name: paper_table2_mujoco
description: "Section V-A on MuJoCo: LSMC (eq. 32), NTSMC (eq. 10) and NRFTC (eqs. 12, 15-18, 29) on the two-link arm"
seed: 0

robot:
  urdf: ../urdf/two_link_planar.urdf   # ours: Table 1 is not in the text; see urdf/README.md
  ee_frame: ee
  task: xy                             # paper: x = [x1, x2], end-effector X/Y position
  gravity: [0.0, -9.81, 0.0]           # ours: the arm moves in the vertical x-y plane

trajectory:                            # paper: xd = [0.7 + 0.1 cos(pi t), 0.1 sin(pi t)]
  type: circle
  centre: [0.7, 0.0, 0.0]
  radius: 0.1
  omega: 3.141592653589793
  phase: 0.0
  plane: xy

start:                                 # paper: x(0) = [0.7, 0] (the circle's centre), xdot(0) = 0
  x0: [0.7, 0.0]
  elbow: positive                      # ours: the paper does not say; elbow with q2 > 0
  elbow_joint: joint2

human_force:                           # paper: f(t) = [5.5 sin(5t), 5.5 cos(5t)] for t >= 4 s, Kf = 1
  type: sinusoid
  amplitude: [5.5, 5.5]
  omega: [5.0, 5.0]
  phase: [0.0, 1.5707963267948966]
  t_on: 4.0
  Kf: 1.0

disturbance:                           # paper: tau_d = [1.1 sin(qdot1), 1.3 sin(qdot2)], added to the torque
  type: paper
  amplitudes: [1.1, 1.3]

plant:
  engine: mujoco                       # ours: MuJoCo's forward dynamics, nrftc's RK4 (sim.integrator)

sim:                                   # paper: 10 s; ours: RK4 plant at 1 ms, control at 1 kHz, zero-order hold
  T: 10.0
  dt: 0.001
  control_dt: 0.001
  integrator: rk4

controllers:
  - name: LSMC                         # paper eq. (32): sigma1 = 5, Kp = 150 I, k1'' = 9, k2'' = 25
    law: lsmc
    force_compensation: none           # eq. (32) has no Ff term
    params: {sigma1: 5.0, Kp: 150.0, k1pp: 9.0, k2pp: 25.0}
  - name: NTSMC                        # paper: surface (10) with sigma2 = 1, alpha1 = 9, beta1 = 7
    law: ntsmc
    robust: super_twisting             # ours: "the same robust term as NRFTC" (k1 = 9, k2 = 11)
    force_compensation: bound          # eq. (18) with the paper's Kf and f_bar
    params: {sigma2: 1.0, alpha1: 9, beta1: 7, k1: 9.0, k2: 11.0, Kf: 1.0, f_bar: [5.6, 5.6]}
  - name: NRFTC                        # paper: phi = 2, gamma = 9, iota = 7, lambda1 = 5, lambda2 = 0.5,
    law: nrftc                         #        k1 = 9, k2 = 11, Kf = 1, f_bar = [5.6, 5.6]
    surface: nfts
    robust: super_twisting
    force_compensation: bound
    params: {lambda1: 5.0, lambda2: 0.5, phi: 2.0, gamma: 9, iota: 7, k1: 9.0, k2: 11.0, Kf: 1.0,
             f_bar: [5.6, 5.6]}

output:
  paper_figures: [2, 3, 4, 5, 6]       # paper: Section V-A's figures; only these titles say 'cf. paper Fig. N'
  transient: 2.0                       # ours: max_abs_after and the plots' zoom start after 2 s
  settling_tol: 0.001                  # ours: settling band 1 mm
  chattering_cutoff: 50.0              # ours: Fx power above 50 Hz counts as chattering
