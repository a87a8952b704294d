# Section V-A's remark: "The FTSMC is not considered in the simulation results because it meets a singularity
# problem during operation." This config runs FTSMC (surface 11) on the paper case to show it; it exits 1.
# Values the paper gives are marked "paper"; choices where it is silent are marked "ours" with the reason.
name: paper_ftsmc
description: "FTSMC (eq. 11) on the paper case: singular as e -> 0 with edot != 0; NRFTC beside it for contrast"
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

sim:                                   # paper: 10 s; ours: RK4 plant at 1 ms, control at 1 kHz, zero-order hold
  T: 10.0
  dt: 0.001
  control_dt: 0.001
  integrator: rk4

controllers:
  - name: FTSMC                        # surface (11) with NRFTC's robust term; the paper gives no FTSMC values (ours:
    law: ftsmc                         # sigma3 = 5, sigma4 = 1, phi1 = 1, alpha2/beta2 = 5/7). e_y(0) = 0 while
    robust: super_twisting             # edot_y(0) = -0.1 pi: |e|^(alpha2/beta2 - 1) is unbounded at t = 0.
    force_compensation: bound
    params: {sigma3: 5.0, sigma4: 1.0, phi1: 1.0, alpha2: 5, beta2: 7, k1: 9.0, k2: 11.0, Kf: 1.0, f_bar: [5.6, 5.6]}
  - name: NRFTC                        # the same case with the nonsingular surface (12)
    law: nrftc
    surface: nfts
    robust: super_twisting
    force_compensation: bound
    params: {lambda1: 5.0, lambda2: 0.5, phi: 2.0, gamma: 9, iota: 7, k1: 9.0, k2: 11.0, Kf: 1.0,
             f_bar: [5.6, 5.6]}

output:
  transient: 2.0                       # ours: max_abs_after and the plots' zoom start after 2 s
  settling_tol: 0.001                  # ours: settling band 1 mm
  chattering_cutoff: 50.0              # ours: Fx power above 50 Hz counts as chattering
