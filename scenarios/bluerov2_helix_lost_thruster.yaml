# BlueROV2 Heavy on bluerov2_helix.yaml's helix, losing thruster 1 at t = 60 s.
#
# Everything as in bluerov2_helix.yaml (the helix r = 2 m, T = 40 s, diving 0.05 m/s, the
# per-axis gains, the body-frame step from 20 s, RK4 at dt = 0.01 s, T200 limits +-30.4 N),
# plus one fault: thruster 1 (thrust_1, a horizontal thruster) gives no force from
# t = 60 s on. With allocation.fault_aware: true the allocator re-allocates around it from
# that step (column 1 of B removed: the seven left still span all six DOF), as a vehicle
# with fault detection would; the tracking error stays small after a short transient
# (see tests/actuation/test_faults.py). Set fault_aware: false to see the allocator that does not know.
name: bluerov2_helix_lost_thruster
description: "BlueROV2 Heavy, 6-DOF helix as bluerov2_helix, thruster 1 lost at t = 60 s, fault-aware allocation"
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
  fault_aware: true    # re-allocate around the lost thruster from the fault time
faults:
  - {thruster: 1, type: lost, start: 60}
initial:
  position: [2.0, 0.0, 1.0]
  attitude_deg: [0, 0, 90]
  velocity: [0, 0, 0, 0, 0, 0]
