# Paper scenario 1 (Donaire, Romero & Perez 2017, section 5): circular tracking
# in the horizontal plane under the body-frame disturbance of eq. (54), with
# additive measurement noise.
#
# - Reference: circle of radius 3.5 m and period 75 s about the origin,
#   direction +1 (phase increasing from +x = north towards +y = east:
#   clockwise on a north-up chart, positive yaw rate), heading tangent to the
#   path. The paper does not give the numbers; these fit its Figure 1 (x, y
#   within +-4 m, surge ~0.29 m/s, heading ~810 deg after two laps).
# - Initial state: on the reference, at rest. With start_phase 0 the reference
#   starts at (x, y) = center + radius * (cos 0, sin 0) = (3.5, 0) m with the
#   tangent heading 0 + 90 deg, so eta(0) = eta*(0); the velocity error at
#   t = 0 is the reference speed 2*pi*3.5/75 = 0.293 m/s (the vehicle starts
#   at rest).
# - Disturbance (54): a constant body force [100 N, 200 N, 20 N m] from
#   t = 20 s on, plus [50, 100, 10] * sin(0.5*pi*t) between 70 s and 120 s
#   (t the absolute simulation time, as in the paper).
# - Noise: the paper only says "characteristics of practical navigation and
#   data fusion systems". Assumed sigmas, typical of a DVL/USBL-aided INS:
#   position 0.02 m, heading 0.2 deg, linear velocity 0.01 m/s (DVL),
#   yaw rate 0.1 deg/s (gyro).
# - Paper gains, continuous control, ideal thrusters, RK4 at dt = 0.01 s.
name: paper_circle
description: "Paper scenario 1: circle r = 3.5 m, T = 75 s, eq. (54) disturbance, measurement noise"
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
