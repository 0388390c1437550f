# Monte Carlo over design-model errors on paper scenario 1 (circle, disturbance
# (54), measurement noise), IDA-PBC against the MIMO PID baseline: each controller
# is designed on the plant's coefficients with added mass and linear/quadratic
# damping scaled by factors drawn uniformly in [0.7, 1.3] (controller.model.scale),
# 100 draws each (the same draws for both controllers), 200 runs, each with its own
# noise seed. Each controller type takes its own gains, so the grid varies the whole
# `controller` mapping: the paper's IDA-PBC gains, and PID with its tuned defaults.
#
#   marine-pbc sweep scenarios/studies/model_error_monte_carlo.yaml --out model_error.parquet
#   marine-pbc report model_error.parquet --metric all/rms_position --plot model_error.png
name: model_error_monte_carlo
description: "Paper circle, IDA-PBC vs PID designed with added mass and damping off by up to 30 %, 200 runs"
base: ../paper_circle.yaml
seed: 2022
grid:
  controller:
    - type: ida_pbc
      mode: continuous
      gains: {S11: [-0.3, -0.3, -1.0], S22: [-30, -40, -40], S33: [-5, -5, -1],
              K_I: [0.5, 0.5, 0.5], K_d: [0.3, 0.5, 0.1]}
    - {type: pid, mode: continuous}   # gains: the tuned defaults (README, "Controllers")
random:
  n: 100
  seed: 11
  controller.model.scale.added_mass: {uniform: [0.7, 1.3]}
  controller.model.scale.damping_linear: {uniform: [0.7, 1.3]}
  controller.model.scale.damping_quadratic: {uniform: [0.7, 1.3]}
