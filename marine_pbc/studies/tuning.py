"""Tuning files and the tuning loop of ``marine-pbc tune``: every controller tuned the same way.

A tuning file (YAML; README, "Tuning")::

    name: paper_circle_pid           # [file stem]
    description: "..."               # [""]
    base: ../paper_circle.yaml       # a scenario file (relative to this file), a bundled
                                     # scenario name, or a list of them (averaged over)
    controller:                      # the controller block of every run
      type: pid                      # required: the controller to tune
      gains: {K_i: [0, 0, 0]}        # fixed gains [none]; other keys (mode, model, ...)
                                     # replace the base scenario's
    gains:                           # what is tuned: a parameter per diagonal entry
      K_p.0: {log_uniform: [1, 1000]}
      K_p.1: {log_uniform: [1, 1000]}
      K_d:   {log_uniform: [1, 1000]} # no index: every diagonal entry, one value
    objective:                       # J of one run (lower is better), averaged over runs
      metrics: {all/rms_position: 1.0, all/rms_heading: 0.5}
      effort_weight: 0.0             # [0] times effort = ∫‖τc‖² dt
      effort_cap: 1.0e6              # [none] see below
    budget: 30                       # trials, >= 1
    seed: 0                          # [0] sampler and run seeds
    sampler: tpe                     # [tpe] or cmaes
    startup_trials: 10               # [10] TPE's random trials before the model is used
    overrides: {simulation.duration: 40}   # [none] key path -> value, every run
    evaluate:                        # the runs of each trial
      seeds: 2                       # [1] a count (derived from seed) or a list of seeds
      variations: [{}]               # [[{}]] key path -> value mappings, one run set each
    held_out:                        # [none] the best gains judged on other runs
      seeds: 5
      variations:
        - {}
        - {controller.model.scale.added_mass: 1.2, controller.model.scale.damping_linear: 1.2,
           controller.model.scale.damping_quadratic: 1.2}

Parameterisation (constraints hold by construction, nothing is rejected): a parameter
``NAME.i`` is diagonal entry ``i`` of the gain matrix ``NAME`` of the controller type
(IDA-PBC: S11, S22, S33, K_I, K_d; PID: K_p, K_d, K_i; backstepping: Lambda, K_d, K_p;
PD: K_p, K_d); ``NAME`` alone sets every diagonal entry to one value. Tuned matrices are
diagonal, so K_p Λ is symmetric. For IDA-PBC's S11, S22 and S33 the parameter is the
entry's magnitude: ``S22.0: {log_uniform: [1, 100]}`` tunes S22[0][0] in [-100, -1], so
S + Sᵀ < 0 always; every other entry is the value itself, positive (K_i of PID may be 0:
``uniform: [0, hi]``). A range must be ``[lo, hi]`` with lo < hi, lo > 0 for
``log_uniform`` (and for ``uniform`` of a definite matrix). Diagonal entries of a
partly tuned matrix that are not tuned come from ``controller.gains`` (a list of n
numbers), else the base scenario's gains of the same controller type; the matrices not
tuned at all from there, else the controller's tuned defaults.

Objective of one run: ``J = Σ w_m · m + effort_weight · effort``, ``m`` the metrics of
the run summary (the columns of a sweep's results: ``all/rms_position`` [m],
``all/rms_heading`` [rad], 6 DOF also ``all/rms_roll``, ``all/rms_pitch`` [rad] and
``all/rms_depth`` [m], ``<window>/max_position``, ``final/position_error``, ``effort``,
``saturated_time/any``, ...); with ``effort_cap`` C a run whose effort E
exceeds C has J multiplied by ``1 + EFFORT_CAP_SLOPE · (E/C − 1)``. A trial's value is
the mean J over its runs (bases × variations × seeds); a trial with any run that
diverged or failed is told to the sampler as failed (never the best).

Runs of trial ``t``: case ``c`` (base-major, then variation, then seed) is run index
``t · n_cases + c`` of the results file; the held-out runs follow the last trial's: first
the best gains on each held-out case, then the base scenario's own gains (or the tuned
defaults) on the same cases. Seeds: ``SeedSequence([seed, 0])`` (training) and
``SeedSequence([seed, 1])`` (held out) spawned, 63 bits each, when given as a count.

Determinism: trials are asked in batches of ``batch`` (the worker count); before each
trial is asked the sampler is re-created with a seed derived from ``(seed, trial
number)``, the batch's runs go to the engine together, and the values are told in trial
order once the whole batch is back, so the trials depend on the file, the seed and the
batch size only (not on which run finishes first), and a resumed tuning
(the Optuna journal beside the results) asks the same trials as an uninterrupted one.
"""

from __future__ import annotations

from marine_pbc.studies.tuning_loop import (  # noqa: F401 (the public names of tuning)
    TuneOutcome,
    held_out_tasks,
    make_sampler,
    open_study,
    optuna_module,
    tune,
)
from marine_pbc.studies.tuning_outputs import (  # noqa: F401
    best_yaml,
    held_out_table,
    history,
    param_importances,
    trials_table,
    tuning_summary,
)
from marine_pbc.studies.tuning_parse import (  # noqa: F401
    describe_tuning,
    is_tuning_data,
    is_tuning_file,
    load_tuning,
    metric_names,
    tuning_description,
)
from marine_pbc.studies.tuning_spec import (  # noqa: F401
    EFFORT_CAP_SLOPE,
    PHASES,
    Case,
    Param,
    TuneSpec,
    run_objective,
    run_seed_list,
    trial_seed,
    trial_value,
)
