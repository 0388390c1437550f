# A gain study on paper scenario 1 (the circle under the eq. (54) disturbance and
# measurement noise): the potential-energy gain K_d of Vd = η̃ᵀ K_d η̃ scaled from
# a quarter to four times the paper's diag(0.3, 0.5, 0.1), each value run with
# four measurement-noise seeds (the per-run seeds come from the study seed), so
# the table shows the mean, spread and worst case of each gain.
#
#   marine-pbc sweep scenarios/studies/kd_grid.yaml --out kd_grid.parquet
#   marine-pbc report kd_grid.parquet --plot kd_grid.png
name: kd_grid
description: "K_d scaled x0.25 .. x4 on the paper circle, 4 noise seeds each"
base: ../paper_circle.yaml
seed: 2017
grid:
  controller.gains.K_d:
    - [0.075, 0.125, 0.025]   # x0.25
    - [0.15, 0.25, 0.05]      # x0.5
    - [0.3, 0.5, 0.1]         # the paper's
    - [0.6, 1.0, 0.2]         # x2
    - [1.2, 2.0, 0.4]         # x4
random:
  n: 4                        # no drawn keys: 4 runs per gain differing by seed only
