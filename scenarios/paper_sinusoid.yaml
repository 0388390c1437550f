# Paper scenario 2 (Donaire, Romero & Perez 2017, section 5): sinusoidal
# tracking in the horizontal plane, starting off the reference, with a force
# constant in the NED frame from t = 70 s and additive measurement noise.
#
# - Reference: advances along x (start heading 0) at 0.2 m/s (x from 0 to
#   30 m over 150 s) with a lateral sinusoid of amplitude 1.2 m and period
#   30 s, starting at (0, 0). The paper gives no numbers; these fit Figure 4.
# - Initial state (from the paper): x = 1 m, y = 0.5 m, psi = 90 deg, at rest.
# - Disturbance: none until t = 70 s, then F_N = F_E = -10 N constant in NED
#   (so time-varying in the body frame as the vehicle turns).
# - Noise: assumed sigmas typical of a DVL/USBL-aided INS (the paper gives
#   none): position 0.02 m, heading 0.2 deg, linear velocity 0.01 m/s,
#   yaw rate 0.1 deg/s.
# - Paper gains, continuous control, ideal thrusters, RK4 at dt = 0.01 s, 150 s.
name: paper_sinusoid
description: "Paper scenario 2: sinusoid 0.2 m/s, amplitude 1.2 m, T = 30 s, NED force from 70 s, measurement noise"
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
noise:
  position: 0.02
  heading_deg: 0.2
  velocity_linear: 0.01
  velocity_angular_deg: 0.1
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
