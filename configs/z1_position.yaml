# Unitree Z1 (example-robot-data, gripper locked: 6 DOF), 3-D position task (redundant by 3: the orientation is
# free and held near the start posture by the null-space term): a 3 cm circle in the x-y plane.
name: z1_position
seed: 0
robot:
  urdf: z1
  ee_frame: gripperStator
  task: position
  gravity: [0.0, 0.0, -9.81]
trajectory:
  type: circle
  centre: [0.277, 0.107, 0.127]
  radius: 0.03
  omega: 3.141592653589793
  plane: xy
start:
  q0: [0.302, 2.125, -1.286, 1.202, 0.195, -0.356]
human_force:
  type: sinusoid
  amplitude: [5.0, 5.0, 0.0]
  omega: 5.0
  phase: [-20.0, -20.0, 0.0]          # sin(5 (t - 4)): the human starts pushing smoothly at t_on
  t_on: 4.0
  Kf: 1.0
disturbance:
  type: paper
  amplitudes: [0.287, 0.380, 0.191, 0.052, 0.022, 0.001]
sim: {T: 10.0, dt: 0.001, control_dt: 0.001, integrator: rk4}
controllers:
  - name: NRFTC
    law: nrftc
    surface: nfts
    robust: super_twisting
    force_compensation: bound
    params: {k1: 9.0, k2: 16.1, Kf: 1.0, f_bar: [5.1, 5.1, 0.0]}
    null_space: {kp: 10.0, kd: 6.3}
  - name: LSMC
    law: lsmc
    force_compensation: none
    params: {Kp: [35.6, 35.7, 41.7], k1pp: [2.13, 2.14, 2.50], k2pp: [5.93, 5.95, 6.95]}
    null_space: {kp: 10.0, kd: 6.3}
