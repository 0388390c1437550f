# BlueROV2 Heavy station keeping (scenarios/bluerov2_station_keeping_current.yaml:
# T200 curve, saturate allocation, current switched on at t = 10 s) over a grid of
# current speeds and directions (towards, from north, clockwise): 4 x 4 = 16 runs.
# The table shows how far the onset pushes the vehicle, whether the T200s saturate,
# and that the integral action brings the error back (final error).
#
#   marine-pbc sweep scenarios/studies/bluerov2_current_grid.yaml --out current_grid.parquet
#   marine-pbc report current_grid.parquet --x current.speed --metric all/max_position --plot current_grid.png
name: bluerov2_current_grid
description: "BlueROV2 station keeping: current speed 0.1-0.7 m/s x direction 0-135 deg"
base: ../bluerov2_station_keeping_current.yaml
seed: 9
grid:
  current.speed: [0.1, 0.3, 0.5, 0.7]
  current.direction_deg: [0, 45, 90, 135]
