# expect: navigation.sensors.imu.rate_hz
name: paper_circle_clean
description: "Paper scenario 1 without noise: circle r = 3.5 m, T = 75 s, eq. (54) disturbance"
seed: 1
model:
  file: models/open_frame_uuv.xml
  joints: planar
simulation:
  duration: 1.0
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
  type: circle
  radius: 3.5
  period: 75.0
  center: [0.0, 0.0]
  start_phase_deg: 0
  direction: 1
  heading: tangent
disturbances:
  - {type: body_step, value: [100, 200, 20], start: 20}
  - {type: body_sine, amplitude: [50, 100, 10], omega: 1.5707963267948966, phase: 0,
     start: 70, end: 120}
noise: null          # noise-free
thrusters:
  limit: null
  time_constant: null
allocation:
  mode: pseudo_inverse
initial:
  position: [3.5, 0.0]
  attitude_deg: [90]
  velocity: [0, 0, 0]
  zeta: [0, 0, 0]
navigation: {sensors: {imu: {rate_hz: -100}}}
