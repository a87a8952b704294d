# Franka Panda (example-robot-data, fingers locked: 7 DOF), 6-D pose task on a figure-eight with a constant tool
# orientation; the redundant DOF is held near the start posture by a null-space PD term projected with
# I - J^T Jbar^T. NRFTC vs the LSMC baseline; force and disturbance scaled to the arm (docs/larger_arms.md).
name: panda_figure8
seed: 0
robot:
  urdf: panda
  ee_frame: panda_hand_tcp
  task: pose
  locked_joints: [panda_finger_joint1, panda_finger_joint2]
  gravity: [0.0, 0.0, -9.81]
trajectory:
  type: figure_eight
  centre: [0.133, -0.167, 0.265]       # the start position
  width: 0.08
  height: 0.05
  omega: 1.5707963267948966
  plane: xy
  orientation: {type: constant}
start:
  q0: [-1.58, 0.627, 0.21, -2.407, 0.485, 0.705, 0.334]
human_force:
  type: sinusoid
  amplitude: [5.5, 5.5, 0, 0, 0, 0]
  omega: 5.0
  phase: [-20.0, -20.0, 0, 0, 0, 0]    # sin(5 (t - 4)): the human starts pushing smoothly at t_on
  t_on: 4.0
  Kf: 1.0
disturbance:
  type: paper
  amplitudes: [1.061, 1.294, 0.807, 0.775, 0.057, 0.053, 0.007]
sim: {T: 10.0, dt: 0.001, control_dt: 0.001, integrator: rk4}
controllers:
  - name: NRFTC
    law: nrftc
    surface: nfts
    robust: super_twisting
    force_compensation: bound
    params: {k1: 15.7, k2: 120.0, Kf: 1.0, f_bar: [5.61, 5.61, 0, 0, 0, 0]}
    null_space: {kp: 10.0, kd: 6.3}
  - name: LSMC
    law: lsmc
    force_compensation: none
    params: {Kp: [76.5, 96.6, 196.5, 6.75, 2.7, 2.25], k1pp: [4.59, 5.80, 11.79, 0.41, 0.16, 0.14],
             k2pp: [12.75, 16.1, 32.75, 1.13, 0.45, 0.38]}
    null_space: {kp: 10.0, kd: 6.3}
