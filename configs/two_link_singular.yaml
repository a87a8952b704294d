# The two-link arm driven to within 2 mm of its stretched (singular) pose and back: the task inertia
# Dx = J^-T D J^-1 blows up as the smallest singular value of J goes to 0. nrftc damps the inverse below
# robot.sigma_threshold (task_dynamics.py) and counts the regularized steps in the log and metrics.
name: two_link_singular
seed: 0
robot:
  urdf: ../urdf/two_link_planar.urdf
  ee_frame: ee
  task: xy
  gravity: [0.0, -9.81, 0.0]
  sigma_threshold: 0.05                # damp when sigma_min(J) < 0.05 m
  damping: 0.1
trajectory:                            # out along x from 0.7 m to 0.998 m (reach 1.0 m) and back, 4 s period
  type: line
  start: [0.7, 0.0, 0.0]
  end: [0.998, 0.0, 0.0]
  period: 4.0
start:
  x0: [0.7, 0.0]
  elbow: positive
  elbow_joint: joint2
human_force: {type: none}
disturbance: {type: paper, amplitudes: [1.1, 1.3]}
sim: {T: 8.0, dt: 0.001, control_dt: 0.001, integrator: rk4, torque_limits: urdf}
controllers:
  - name: NRFTC
    law: nrftc
    surface: nfts
    robust: super_twisting
  - name: LSMC
    law: lsmc
