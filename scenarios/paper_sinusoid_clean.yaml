# Paper scenario 2 WITHOUT measurement noise; otherwise identical to
# paper_sinusoid.yaml (see that file for the choices and assumptions):
# sinusoidal reference (0.2 m/s forward, amplitude 1.2 m, period 30 s, from
# (0, 0) heading 0), start at x = 1 m, y = 0.5 m, psi = 90 deg at rest,
# F_N = F_E = -10 N constant in NED from t = 70 s, paper gains, 150 s.
# Deterministic: a good regression case.
name: paper_sinusoid_clean
description: "Paper scenario 2 without noise: sinusoid 0.2 m/s, amplitude 1.2 m, T = 30 s, NED force from 70 s"
seed: 1
model:
  file: ../models/open_frame_uuv.xml
  joints: planar
simulation:
  duration: 150.0
  dt: 0.01
  integrator: RK4
controller:
  mode: continuous
  gains:
    S11: [-0.3, -0.3, -1.0]
    S22: [-30, -40, -40]
    S33: [-5, -5, -1]
    K_I: [0.5, 0.5, 0.5]
    K_d: [0.3, 0.5, 0.1]
reference:
  type: sinusoid
  forward_speed: 0.2
  amplitude: 1.2
  period: 30.0
  start: [0.0, 0.0]
  start_heading_deg: 0
disturbances:
  - {type: ned_constant, force: [-10, -10], start: 70}
noise: null          # noise-free
thrusters:
  limit: null
  time_constant: null
allocation:
  mode: pseudo_inverse
initial:
  position: [1.0, 0.5]
  attitude_deg: [90]
  velocity: [0, 0, 0]
  zeta: [0, 0, 0]
