"""Scenario files: schema, loading and validation.

A scenario YAML file describes one run (model, integration, controller gains,
reference, disturbances, measurement noise, thruster limits, initial state and
default outputs). :func:`load_scenario` reads it with a safe loader (bounded: at
most 1 MiB, 32 levels of nesting, 100,000 values with aliases expanded; no
duplicate or unhashable keys) and turns it into frozen dataclasses; every problem is reported as one
:class:`~marine_pbc.errors.ScenarioError` naming the full key path
(``disturbances[1].start``), the offending value and what was expected.

Units: SI and radians everywhere in the dataclasses. Degrees appear only in
the YAML, under keys ending in ``_deg``; they are converted here.

The reference and disturbance ``params`` mappings hold exactly the keyword
arguments of the constructors in :mod:`marine_pbc.guidance.references` and
:mod:`marine_pbc.physics.disturbances` (``Circle(**params)`` etc.), already in SI
units and radians.

Schema (n = 3 for ``model.joints: planar``, 6 for ``free``; "pos" vectors are
[x, y] / [x, y, z], "att" vectors [psi] / [phi, theta, psi]; [default])::

    name: str [file stem]          description: str [""]        seed: int >= 0 [0]
    model:       file (relative to the scenario file, else models/), joints [planar]
    simulation:  duration > 0, dt in (0, duration], integrator RK4|Euler [RK4]
    controller:  type ida_pbc|pid|backstepping|pd|python [ida_pbc] (control/registry.py),
                 mode continuous|sampled [continuous], rate_hz (sampled only; 1/rate
                 an integer multiple of dt), singularity_margin_deg in (0, 90) [5],
                 gains: ida_pbc: S11 S22 S33 K_I K_d [tuned], each n numbers (diagonal) or n×n;
                 pid: K_p K_d K_i [tuned], feed_forward [false], anti_windup [true];
                 backstepping: Lambda K_d K_p [tuned], integral [false];
                 pd: K_p K_d [tuned], feed_forward [false];
                 python (no gains): entry "package.module:factory" (not imported when
                 read; built only if code is allowed), params {keyword: value} [{}]
                 (control/python_entry.py),
                 model (omit: the plant's own coefficients): file (another MJCF, same
                 joints; relative to the scenario, else models/) and/or scale: {mass,
                 added_mass, damping_linear, damping_quadratic, buoyancy,
                 center_of_buoyancy_z} factors [1] (mass > 0, others >= 0, <= 1000)
    reference:   type circle:    radius, period, center [0,0], start_phase_deg [0],
                                 direction ±1 [1], heading tangent | heading_deg,
                                 depth (free only) [0]
                 type sinusoid:  forward_speed > 0, amplitude, period, start [0,0],
                                 start_heading_deg [0], heading | heading_deg, depth
                 type constant:  position (pos), attitude_deg (att)
                 type waypoints: points, times (increasing), heading given|tangent
                                 [given]; given: rows pos+att_deg, tangent: rows pos
                 type helix:     (free only) radius, period, depth_rate,
                                 center [x,y(,z)], start_phase_deg, direction, heading
    disturbances: list of {type, start [0], end [forever]} with
                 body_step: value (n) | body_sine: amplitude (n), omega | frequency_hz,
                 phase | phase_deg [0] (sin(omega t + phase), t absolute) |
                 ned_constant: force [F_N, F_E(, F_D)], torque (optional)
    current:     (omit/null: still water) {type, start [0], end [forever]} with
                 constant: velocity [v_N, v_E] (planar) | [v_N, v_E(, v_D)] (free) m/s,
                 or speed [m/s] + direction_deg (the direction it flows towards,
                 from north, clockwise: 90 = towards east) |
                 gauss_markov: speed {mean, time_constant, sigma, min, max,
                 initial [mean]} (m/s, s), direction_deg {the same keys, degrees}:
                 x' + (x - mean)/time_constant = w clipped to [min, max], sigma the
                 stationary standard deviation, discretised exactly on the dt grid
                 (linear inside a step), drawn from its own Generator seeded from
                 seed (independent of the noise draws); windows switch on steps
    noise:       (omit/null: none) position, heading_deg (planar) | attitude_deg
                 (free), velocity_linear, velocity_angular_deg; sigmas >= 0 [0]
    thrusters:   limit null | model | L > 0 | [min, max] | one [min, max] per thruster
                 (force [N]) [null], time_constant null | > 0 [null],
                 model ideal | t200 | table [ideal; table if curve is given],
                 curve (table only) [[command, force], ...] both strictly increasing,
                 dead_band >= 0 (|command| below it: zero force; N ideal, V t200) [0],
                 rate_limit null | > 0 [N/s] on each thruster's force [null]
                 (see marine_pbc.actuation.thrusters: F⁻¹ exact, command clipped to the range the
                 limits leave, applied force F(command); t200 commands |V| <= 0.97166)
    allocation:  mode pseudo_inverse | saturate (needs a limit or a curve) [pseudo_inverse],
                 fault_aware false | true (re-allocate around the faults) [false]
    faults:      (omit/null: none) list of {thruster K (1-based), type lost | stuck |
                 efficiency, value (stuck: force [N], optional; efficiency: in [0, 1]),
                 start [0], end [forever]} (see marine_pbc.actuation.faults); windows switch
                 on steps
    initial:     position (pos), attitude_deg (att), velocity (n), zeta (n) [zeros]
    output:      rrd, csv: default CLI output paths (relative to the cwd, no NUL) [null]
    navigation:  (omit/null: none) sensors: a mapping name -> {type [the name], rate_hz,
                 parameters} or a list of {type, name [type], rate_hz, parameters}; type
                 imu | dvl | depth | heading | usbl (navigation/sensors.py: SENSORS), rate_hz
                 > 0 with 1/rate_hz a multiple of dt [the type's], parameters in datasheet
                 units (docs/navigation.md), a usbl latency <= duration; validated and
                 built (NavigationConfig.build), not yet used by a run

``name`` must not contain NUL; the CLI's default recording ``NAME.rrd`` replaces path
separators by ``_`` and drops leading dots, so it stays in the working directory.
Gain entries are bounded by ``MAX_GAIN_ABS`` (1e100) so the design checks cannot
overflow.
"""


from __future__ import annotations

from marine_pbc.scenario.config import (
    ALLOCATION_MODES,
    CONTROLLER_MODES,
    DISTURBANCE_TYPES,
    GAIN_CONDITIONS,
    GAIN_NAMES,
    INTEGRATORS,
    JOINT_DOFS,
    MAX_SINGULARITY_MARGIN_DEG,
    MODELS_DIR,
    RATE_MULTIPLE_TOL,
    REFERENCE_TYPES,
    SCENARIOS_DIR,
    STEP_COUNT_TOL,
    AllocationConfig,
    ControllerConfig,
    DesignModelConfig,
    DisturbanceConfig,
    InitialConfig,
    ModelConfig,
    NoiseConfig,
    OutputConfig,
    ReferenceConfig,
    Scenario,
    SimulationConfig,
    ThrusterConfig,
    n_attitude,
    n_position,
)
from marine_pbc.scenario.loader import (
    load_scenario,
    parse_scenario_text,
    read_scenario_data,
    scenario_from_data,
)
from marine_pbc.scenario.motion import CIRCLE_KEYS, HELIX_KEYS, SINUSOID_KEYS
from marine_pbc.scenario.sections import TOP_KEYS, parse_scenario, with_overrides

__all__ = [
    "SCENARIOS_DIR",
    "MODELS_DIR",
    "RATE_MULTIPLE_TOL",
    "STEP_COUNT_TOL",
    "MAX_SINGULARITY_MARGIN_DEG",
    "JOINT_DOFS",
    "INTEGRATORS",
    "CONTROLLER_MODES",
    "ALLOCATION_MODES",
    "REFERENCE_TYPES",
    "DISTURBANCE_TYPES",
    "GAIN_NAMES",
    "GAIN_CONDITIONS",
    "n_position",
    "n_attitude",
    "ModelConfig",
    "SimulationConfig",
    "ControllerConfig",
    "DesignModelConfig",
    "ReferenceConfig",
    "DisturbanceConfig",
    "NoiseConfig",
    "ThrusterConfig",
    "AllocationConfig",
    "InitialConfig",
    "OutputConfig",
    "Scenario",
    "load_scenario",
    "parse_scenario_text",
    "read_scenario_data",
    "scenario_from_data",
    "CIRCLE_KEYS",
    "SINUSOID_KEYS",
    "HELIX_KEYS",
    "TOP_KEYS",
    "parse_scenario",
    "with_overrides",
]
