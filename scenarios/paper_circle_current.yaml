# Paper scenario 1 (see paper_circle.yaml for every choice and assumption) in an
# ocean current: the same circle, disturbance (54), noise and gains, with a
# current of 0.15 m/s flowing towards north-east (direction_deg: 45, measured
# from north, clockwise) switched on at t = 10 s.
#
# The hydrodynamics use the velocity relative to the water, nu_r = nu - nu_c
# (Fossen 2021, ch. 10; docs/equations.md section 9). Seen from the controller, which does not know the
# current, it is an unknown disturbance that rotates in the body frame as the
# vehicle turns around the circle (once every 75 s): the integral action
# rejects only its constant body-frame part, so the tracking error oscillates
# with the lap period instead of vanishing.
name: paper_circle_current
description: "Paper scenario 1 in a 0.15 m/s current setting north-east: circle r = 3.5 m, T = 75 s, eq. (54), noise"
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
current:             # the water flows towards 45 deg (north-east) at 0.15 m/s from t = 10 s
  type: constant
  speed: 0.15
  direction_deg: 45
  start: 10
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
  position: [3.5, 0.0]
  attitude_deg: [90]
  velocity: [0, 0, 0]
  zeta: [0, 0, 0]
