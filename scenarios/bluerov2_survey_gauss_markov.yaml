# BlueROV2 Heavy flying a lawn-mower survey at 2 m depth in a varying (Gauss-Markov) current.
#
# - Reference: waypoints with tangent heading, two 10 m survey legs along north 3 m apart
#   and a third back, joined by 3 m cross legs: (0,0) -> (10,0) -> (10,3) -> (0,3) -> (0,6)
#   -> (10,6) at z = 2 m, at t = 0, 40, 55, 95, 110, 150 s (0.25 m/s on the legs), a C2
#   quintic path at rest at both ends (marine_pbc.guidance.references.Waypoints), then held to 170 s.
# - Current: first-order Gauss-Markov speed (mean 0.2 m/s, time constant 60 s, stationary
#   sigma 0.05 m/s, bounds [0, 0.4] m/s) and direction (mean 45 deg, i.e. towards
#   north-east; time constant 120 s, sigma 20 deg, bounds [0, 90] deg), drawn from the
#   scenario seed. The controller does not know it: the integral action rejects its slowly
#   varying body-frame part, the rest is a bounded tracking error.
# - Thrusters: the T200 curve (commands |V| <= 0.97166, force range +-30.6 N), saturate
#   allocation. Gains of bluerov2_helix.yaml (poles near -1 1/s, rotations -2 1/s).
# - Continuous control, RK4 at dt = 0.01 s, no noise.
name: bluerov2_survey_gauss_markov
description: "BlueROV2 Heavy lawn-mower survey at 2 m in a Gauss-Markov current (0.2 m/s mean), T200 curve, saturate allocation"
seed: 4
model:
  file: ../models/bluerov2_heavy.xml
  joints: free
simulation:
  duration: 170.0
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
  type: waypoints
  heading: tangent
  points: [[0, 0, 2], [10, 0, 2], [10, 3, 2], [0, 3, 2], [0, 6, 2], [10, 6, 2]]
  times: [0, 40, 55, 95, 110, 150]
current:
  type: gauss_markov
  speed: {mean: 0.2, time_constant: 60, sigma: 0.05, min: 0.0, max: 0.4}
  direction_deg: {mean: 45, time_constant: 120, sigma: 20, min: 0, max: 90}
thrusters:
  model: t200
allocation:
  mode: saturate
initial:
  position: [0.0, 0.0, 2.0]
  attitude_deg: [0, 0, 0]
