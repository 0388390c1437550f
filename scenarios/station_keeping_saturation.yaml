# Station keeping with thruster saturation and thruster dynamics (not in the
# paper): hold the pose (0, 0, psi = 0) while a body-frame step disturbance
# of [90 N, 60 N, 10 N m] acts between t = 10 s and t = 40 s.
#
# - Thrusters: every thruster limited to +-40 N with a first-order lag of
#   0.2 s. With four thrusters in the X configuration at +-45 deg, the
#   pseudo-inverse asks the most loaded thruster for about
#   (90 cos45 + 60 sin45) / 2 = 53 N > 40 N to cancel the step, so the
#   commands saturate for as long as the step acts (and the integral state
#   winds up); after t = 40 s the vehicle must recover the station.
# - Allocation "saturate": the allocation respects the thruster limits.
# - Paper gains, continuous control, RK4 at dt = 0.01 s, no noise, 90 s.
name: station_keeping_saturation
description: "Station keeping at the origin, body step [90, 60, 10] from 10 s to 40 s saturating +-40 N thrusters (tau = 0.2 s)"
seed: 0
model:
  file: ../models/open_frame_uuv.xml
  joints: planar
simulation:
  duration: 90.0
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
  type: constant
  position: [0.0, 0.0]
  attitude_deg: [0]
disturbances:
  - {type: body_step, value: [90, 60, 10], start: 10, end: 40}
thrusters:
  limit: 40            # N, symmetric: every thruster in [-40, 40] N
  time_constant: 0.2   # s
allocation:
  mode: saturate
initial:
  position: [0.0, 0.0]
  attitude_deg: [0]
  velocity: [0, 0, 0]
