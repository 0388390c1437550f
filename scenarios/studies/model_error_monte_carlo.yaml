# Monte Carlo over design-model errors on paper scenario 1 (circle, disturbance
# (54), measurement noise): the IDA-PBC controller is designed on the plant's
# coefficients with added mass and linear/quadratic damping scaled by factors
# drawn uniformly in [0.7, 1.3] (controller.model.scale), 200 runs, each with its
# own noise seed. The percentiles show how much the tracking depends on knowing
# the hydrodynamics. (Comparing with the PID baseline needs controller.type,
# which scenarios do not have yet.)
#
#   marine-pbc sweep scenarios/studies/model_error_monte_carlo.yaml --out model_error.parquet
#   marine-pbc report model_error.parquet --metric all/rms_position --plot model_error.png
name: model_error_monte_carlo
description: "Paper circle, IDA-PBC designed with added mass and damping off by up to 30 %, 200 runs"
base: ../paper_circle.yaml
seed: 2022
random:
  n: 200
  seed: 11
  controller.model.scale.added_mass: {uniform: [0.7, 1.3]}
  controller.model.scale.damping_linear: {uniform: [0.7, 1.3]}
  controller.model.scale.damping_quadratic: {uniform: [0.7, 1.3]}
