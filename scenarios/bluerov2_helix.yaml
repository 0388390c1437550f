# BlueROV2 Heavy tracking a 6-DOF helix (models/bluerov2_heavy.xml: von Benzon et al. 2022
# parameters, eight T200 thrusters limited to their +-30.4 N at full command).
#
# - Reference: helix of radius 2 m and period 40 s (0.31 m/s along the path) about the
#   vertical axis through (0, 0), diving at 0.05 m/s from z = 1 m (NED: z down), heading
#   tangent. The vehicle starts on it, at rest: the helix starts at center + (radius, 0, 0)
#   = (2, 0, 1) m, heading 90 deg, roll = pitch = 0.
# - Disturbance: a constant body-frame force/moment [4 N, -3 N, 2 N, 0.3 N m, -0.3 N m,
#   0.5 N m] from t = 20 s (a tether pull, say), rejected by the integral action.
# - Gains: one normalized closed loop per axis, scaled by that axis's inertia m_i
#   (M = diag(19.86, 20.62, 32.18, 0.449, 0.365, 0.592), rounded to m = 20, 20, 32, and
#   0.5 for the three rotations). The closed loop (41) depends on the plant only through
#   M; with J = I it splits per axis, and S11 = s11/m_i, K_d = m_i kd, S22 = m_i s22,
#   S33 = m_i s33, K_I = kI/m_i give an axis the error dynamics of the unit-mass loop
#   (s11, kd, s22, s33, kI). Translations: (-1, 0.25, -2, -1, 0.5), poles -1 +- 0.71j
#   and -1 [1/s]; rotations the same loop twice as fast, (-0.5, 1, -4, -2, 0.5), poles
#   -2 +- 1.41j and -2 (their inertia is tiny against the thrusters' moment arms, and the
#   slower loop let a 0.5 N m yaw step swing the heading by 13 deg; now 3 deg). Real parts
#   with the true masses: -0.97 to -1.01 (translations), -1.75 to -3.7 (rotations).
#   That is ten times faster than helix_6dof.yaml's 140 kg vehicle (slowest pole
#   -0.09 1/s): this 13.5 kg vehicle has ~4 m/s^2 of horizontal thrust authority, and the
#   loop stays well inside the +-30.4 N limits here (max |thrust| 10 N, no saturation).
#   S11, S22, S33 negative and K_I, K_d positive diagonals: the conditions (36)-(38) hold.
# - Continuous control, RK4 at dt = 0.01 s, no noise, 120 s, pseudo-inverse allocation.
name: bluerov2_helix
description: "BlueROV2 Heavy, 6-DOF helix r = 2 m, T = 40 s, diving 0.05 m/s, T200 limits, body disturbance from 20 s"
seed: 0
model:
  file: ../models/bluerov2_heavy.xml
  joints: free
simulation:
  duration: 120.0
  dt: 0.01
  integrator: RK4
controller:
  mode: continuous
  singularity_margin_deg: 5
  gains:
    S11: [-0.05, -0.05, -0.03125, -1.0, -1.0, -1.0]
    S22: [-40, -40, -64, -2.0, -2.0, -2.0]
    S33: [-20, -20, -32, -1.0, -1.0, -1.0]
    K_I: [0.025, 0.025, 0.015625, 1.0, 1.0, 1.0]
    K_d: [5.0, 5.0, 8.0, 0.5, 0.5, 0.5]
reference:
  type: helix
  radius: 2.0
  period: 40.0
  depth_rate: 0.05
  center: [0.0, 0.0, 1.0]
disturbances:
  - {type: body_step, value: [4, -3, 2, 0.3, -0.3, 0.5], start: 20}
thrusters:
  limit: model         # the model's ctrlrange: +-30.4 N (T200 at full command)
  time_constant: null
allocation:
  mode: pseudo_inverse
initial:
  position: [2.0, 0.0, 1.0]
  attitude_deg: [0, 0, 90]
  velocity: [0, 0, 0, 0, 0, 0]
