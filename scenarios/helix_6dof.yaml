# Six-DOF helix tracking (not in the paper; the paper's design covers 6 DOF,
# its case study is planar). Uses the fully actuated 8-thruster variant of the
# open-frame vehicle with a free joint.
#
# - Reference: helix of radius 3 m and period 60 s about the vertical axis
#   through (0, 0), descending at 0.02 m/s from z = 1 m (NED: z down), heading
#   tangent. The vehicle starts on it, at rest: with the circle's phase
#   convention the helix starts at center + (radius, 0, 0) = (3, 0, 1) m,
#   heading 90 deg, roll = pitch = 0.
# - Disturbance: a constant body-frame force/moment [20 N, 10 N, 15 N, 2 N m,
#   2 N m, 5 N m] from t = 20 s (rejected by the integral action).
# - Gains: diagonal, chosen to satisfy the design conditions (S11, S22, S33
#   negative definite, K_I and K_d positive definite); translational entries
#   as in the paper's planar case, angular ones a bit stiffer for roll/pitch.
# - Continuous control, ideal thrusters, RK4 at dt = 0.01 s, no noise, 120 s.
name: helix_6dof
description: "6-DOF helix r = 3 m, T = 60 s, descending 0.02 m/s, constant body disturbance from 20 s"
seed: 0
model:
  file: ../models/open_frame_uuv_6dof.xml
  joints: free
simulation:
  duration: 120.0
  dt: 0.01
  integrator: RK4
controller:
  mode: continuous
  singularity_margin_deg: 5
  gains:
    S11: [-0.3, -0.3, -0.3, -1.0, -1.0, -1.0]
    S22: [-40, -40, -40, -40, -40, -40]
    S33: [-2, -2, -2, -2, -2, -2]
    K_I: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
    K_d: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
reference:
  type: helix
  radius: 3.0
  period: 60.0
  depth_rate: 0.02
  center: [0.0, 0.0, 1.0]
disturbances:
  - {type: body_step, value: [20, 10, 15, 2, 2, 5], start: 20}
thrusters:
  limit: null
  time_constant: null
allocation:
  mode: pseudo_inverse
initial:
  position: [3.0, 0.0, 1.0]
  attitude_deg: [0, 0, 90]
  velocity: [0, 0, 0, 0, 0, 0]
