# BlueROV2 Heavy holding a pose in a current: the vehicle starts at rest at the
# origin, 1 m deep, heading north, and must stay there while a 0.3 m/s current
# towards east (direction_deg: 90, from north, clockwise) is switched on at
# t = 10 s. Real thrusters: the T200 curve (docs/equations.md section 8; commands
# |V| <= 0.9717, ~30.6 N at most) with saturation-aware allocation.
#
# Seen from the controller (IDA-PBC, which does not know the current) a current
# at a fixed heading is a constant body-frame force once the vehicle holds its
# pose: the drag on the relative velocity. The integral action rejects it, so
# the pose error returns to zero after the onset transient (the current's
# step in v_c^n, switched on a step boundary). Gains: those of
# bluerov2_helix.yaml (per-axis scaled by the vehicle's inertia).
name: bluerov2_station_keeping_current
description: "BlueROV2 Heavy station keeping in a 0.3 m/s current from 10 s, T200 curve, saturate allocation"
seed: 0
model:
  file: ../models/bluerov2_heavy.xml
  joints: free
simulation:
  duration: 90.0
  dt: 0.01
  integrator: RK4
controller:
  mode: continuous
  gains:
    S11: [-0.05, -0.05, -0.03125, -1.0, -1.0, -1.0]
    S22: [-40, -40, -64, -2.0, -2.0, -2.0]
    S33: [-20, -20, -32, -1.0, -1.0, -1.0]
    K_I: [0.025, 0.025, 0.015625, 1.0, 1.0, 1.0]
    K_d: [5.0, 5.0, 8.0, 0.5, 0.5, 0.5]
reference:
  type: constant
  position: [0.0, 0.0, 1.0]
  attitude_deg: [0, 0, 0]
current:
  type: constant
  speed: 0.3
  direction_deg: 90
  start: 10
thrusters:
  model: t200
allocation:
  mode: saturate
initial:
  position: [0.0, 0.0, 1.0]
  attitude_deg: [0, 0, 0]
