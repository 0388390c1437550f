"""Shared test helpers (from test_scenario.py): BAD_CASES, FILE, expected_key, write_case."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import yaml

MODEL_NAME = "uuv.xml"
"""The generated scenarios point at a placeholder model file beside them (the
loader only checks that it exists), so these tests do not depend on models/."""


def good_scenario() -> dict[str, Any]:
    """A valid planar scenario as the dict ``yaml.safe_load`` would return."""
    return {
        "name": "good",
        "description": "a valid scenario",
        "seed": 3,
        "model": {"file": MODEL_NAME, "joints": "planar"},
        "simulation": {"duration": 10.0, "dt": 0.01, "integrator": "RK4"},
        "controller": {
            "mode": "continuous",
            "gains": {
                "S11": [-0.3, -0.3, -1.0],
                "S22": [-30, -40, -40],
                "S33": [-5, -5, -1],
                "K_I": [0.5, 0.5, 0.5],
                "K_d": [0.3, 0.5, 0.1],
            },
        },
        "reference": {"type": "circle", "radius": 3.5, "period": 75.0, "center": [0, 0],
                      "start_phase_deg": 0, "direction": 1, "heading": "tangent"},
        "disturbances": [
            {"type": "body_step", "value": [100, 200, 20], "start": 2},
            {"type": "body_sine", "amplitude": [50, 100, 10], "omega": 1.5, "start": 4,
             "end": 8},
            {"type": "ned_constant", "force": [-10, -10], "start": 5},
        ],
        "noise": {"position": 0.02, "heading_deg": 0.2, "velocity_linear": 0.01,
                  "velocity_angular_deg": 0.1},
        "thrusters": {"limit": None, "time_constant": None},
        "allocation": {"mode": "pseudo_inverse"},
        "initial": {"position": [3.5, 0.0], "attitude_deg": [90], "velocity": [0, 0, 0],
                    "zeta": [0, 0, 0]},
        "output": {"rrd": None, "csv": None},
    }


_TOKEN = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def _split(path: str) -> list[str | int]:
    return [name if name else int(idx) for name, idx in _TOKEN.findall(path)]


def _set(d: dict, path: str, value: Any) -> dict:
    *head, last = _split(path)
    node: Any = d
    for k in head:
        node = node[k]
    node[last] = value
    return d


def _del(d: dict, path: str) -> dict:
    *head, last = _split(path)
    node: Any = d
    for k in head:
        node = node[k]
    del node[last]
    return d


def S(path: str, value: Any):
    return lambda d: _set(d, path, value)


def D(path: str):
    return lambda d: _del(d, path)


def both(*changes):
    def apply(d):
        for c in changes:
            c(d)
        return d
    return apply


FILE = "{file}"
"""Placeholder in an expected key path for the scenario file's path."""


BAD_CASES: list[tuple[str, Any, str]] = [
    ("yaml_syntax", "name: x\nsimulation: {duration: 1, dt: [0.01}\n", FILE + ":2:36"),
    ("yaml_duplicate_key", "name: a\nseed: 1\nname: b\n", FILE + ":3:1"),
    ("empty_file", "", FILE),
    ("only_comments", "# nothing here\n", FILE),
    ("list_at_top_level", "- name: x\n- seed: 1\n", FILE),
    ("scalar_at_top_level", "just a string\n", FILE),
    ("unknown_top_level_key", S("colour", "yellow"), "colour"),
    ("unknown_nested_key", S("reference.radiuss", 3.5), "reference.radiuss"),
    ("unknown_gain", S("controller.gains.S44", [1, 1, 1]), "controller.gains.S44"),
    ("unknown_disturbance_key", S("disturbances[1].omgea", 1.0), "disturbances[1].omgea"),
    ("non_string_key", lambda d: {**d, 1: "x"}, "1"),
    ("missing_section", D("simulation"), "simulation"),
    ("missing_required_key", D("simulation.duration"), "simulation.duration"),
    # Gains are optional (tuned defaults), but a partial set's given matrix is still judged:
    ("partial_gain_bad", lambda d: {**d, "controller": {**d["controller"], "gains": {
        "K_I": [0.5, -0.5, 0.5]}}}, "controller.gains.K_I"),
    ("section_not_mapping", S("simulation", [10, 0.01]), "simulation"),
    ("wrong_type_string", S("simulation.duration", "long"), "simulation.duration"),
    ("bool_as_number", S("simulation.dt", True), "simulation.dt"),
    ("bool_in_vector", S("initial.velocity", [0, False, 0]), "initial.velocity[1]"),
    ("bool_in_gain", S("controller.gains.S33", [-5, True, -1]), "controller.gains.S33[1]"),
    ("negative_dt", S("simulation.dt", -0.01), "simulation.dt"),
    ("zero_duration", S("simulation.duration", 0), "simulation.duration"),
    ("dt_longer_than_duration", S("simulation.dt", 20.0), "simulation.dt"),
    ("nan", S("reference.radius", math.nan), "reference.radius"),
    ("inf", S("simulation.duration", math.inf), "simulation.duration"),
    ("nan_in_vector", S("disturbances[0].value", [1, math.nan, 1]), "disturbances[0].value[1]"),
    ("unknown_integrator", S("simulation.integrator", "RK45"), "simulation.integrator"),
    ("unknown_joints", S("model.joints", "hovering"), "model.joints"),
    ("missing_model_file", S("model.file", "no_such_model.xml"), "model.file"),
    ("model_file_not_string", S("model.file", 42), "model.file"),
    ("gain_wrong_length", S("controller.gains.S11", [-0.3, -0.3]), "controller.gains.S11"),
    ("gain_wrong_matrix_shape", S("controller.gains.S11", [[-1, 0], [0, -1]]),
     "controller.gains.S11"),
    ("gain_ragged_matrix", S("controller.gains.K_d", [[1, 0, 0], [0, 1], [0, 0, 1]]),
     "controller.gains.K_d"),
    ("gain_scalar", S("controller.gains.K_d", 0.3), "controller.gains.K_d"),
    ("S22_not_negative_definite", S("controller.gains.S22", [30, -40, -40]),
     "controller.gains.S22"),
    ("S11_symmetric_part_indefinite",
     S("controller.gains.S11", [[-1, 3, 0], [3, -1, 0], [0, 0, -1]]), "controller.gains.S11"),
    ("K_I_not_symmetric", S("controller.gains.K_I", [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]),
     "controller.gains.K_I"),
    ("K_d_not_positive", S("controller.gains.K_d", [0.3, 0, 0.1]), "controller.gains.K_d"),
    ("unknown_controller_mode", S("controller.mode", "discrete"), "controller.mode"),
    ("sampled_without_rate", S("controller.mode", "sampled"), "controller.rate_hz"),
    ("rate_not_multiple_of_dt",
     both(S("controller.mode", "sampled"), S("controller.rate_hz", 30)), "controller.rate_hz"),
    ("rate_faster_than_dt",
     both(S("controller.mode", "sampled"), S("controller.rate_hz", 200)), "controller.rate_hz"),
    ("rate_with_continuous", S("controller.rate_hz", 50), "controller.rate_hz"),
    ("singularity_margin_too_big", S("controller.singularity_margin_deg", 90),
     "controller.singularity_margin_deg"),
    ("reference_missing_type", D("reference.type"), "reference.type"),
    ("unknown_reference_type", S("reference.type", "spiral"), "reference.type"),
    ("negative_radius", S("reference.radius", -1), "reference.radius"),
    ("bad_direction", S("reference.direction", 2), "reference.direction"),
    ("bad_heading_option", S("reference.heading", "north"), "reference.heading"),
    ("heading_and_heading_deg", S("reference.heading_deg", 10), "reference.heading_deg"),
    ("depth_with_planar", S("reference.depth", 2.0), "reference.depth"),
    ("helix_with_planar_joints",
     S("reference", {"type": "helix", "radius": 3, "period": 60, "depth_rate": 0.02}),
     "reference.type"),
    ("constant_wrong_position_length",
     S("reference", {"type": "constant", "position": [0, 0, 0], "attitude_deg": [0]}),
     "reference.position"),
    ("waypoints_times_not_increasing",
     S("reference", {"type": "waypoints", "points": [[0, 0, 0], [5, 0, 0], [5, 5, 90]],
                     "times": [0, 10, 10]}), "reference.times[2]"),
    ("waypoints_tangent_with_angles",
     S("reference", {"type": "waypoints", "heading": "tangent",
                     "points": [[0, 0, 0], [5, 0, 0]], "times": [0, 10]}),
     "reference.points[0]"),
    ("waypoints_tangent_pause",
     S("reference", {"type": "waypoints", "heading": "tangent",
                     "points": [[0, 0], [5, 0], [5, 0], [5, 5]], "times": [0, 10, 20, 30]}),
     "reference"),
    ("disturbances_not_list", S("disturbances", {"type": "body_step"}), "disturbances"),
    ("disturbance_not_mapping", S("disturbances[0]", "body_step"), "disturbances[0]"),
    ("unknown_disturbance_type", S("disturbances[1].type", "gust"), "disturbances[1].type"),
    ("window_end_before_start", S("disturbances[1].end", 3), "disturbances[1].end"),
    ("window_end_equals_start", S("disturbances[1].end", 4), "disturbances[1].end"),
    ("negative_start", S("disturbances[0].start", -1), "disturbances[0].start"),
    ("body_step_wrong_length", S("disturbances[0].value", [100, 200]), "disturbances[0].value"),
    ("ned_force_wrong_length", S("disturbances[2].force", [-10, -10, 0]),
     "disturbances[2].force"),
    ("sine_omega_and_frequency", S("disturbances[1].frequency_hz", 0.25),
     "disturbances[1].frequency_hz"),
    ("sine_missing_omega", D("disturbances[1].omega"), "disturbances[1].omega"),
    ("sine_negative_omega", S("disturbances[1].omega", -1.0), "disturbances[1].omega"),
    ("noise_negative_sigma", S("noise.position", -0.1), "noise.position"),
    ("noise_attitude_key_for_planar", S("noise.attitude_deg", 0.1), "noise.attitude_deg"),
    ("noise_unknown_key", S("noise.depth", 0.1), "noise.depth"),
    ("limits_min_greater_than_max", S("thrusters.limit", [40, -40]), "thrusters.limit"),
    ("limit_negative", S("thrusters.limit", -40), "thrusters.limit"),
    ("limit_three_values", S("thrusters.limit", [-40, 0, 40]), "thrusters.limit"),
    ("time_constant_zero", S("thrusters.time_constant", 0), "thrusters.time_constant"),
    ("unknown_allocation_mode", S("allocation.mode", "qp"), "allocation.mode"),
    ("saturate_without_limits", S("allocation.mode", "saturate"), "allocation.mode"),
    ("initial_position_wrong_length", S("initial.position", [1, 2, 3]), "initial.position"),
    ("initial_attitude_wrong_length", S("initial.attitude_deg", [0, 0, 90]),
     "initial.attitude_deg"),
    ("initial_velocity_wrong_length", S("initial.velocity", [0, 0]), "initial.velocity"),
    ("initial_zeta_not_list", S("initial.zeta", 0), "initial.zeta"),
    ("negative_seed", S("seed", -1), "seed"),
    ("float_seed", S("seed", 1.5), "seed"),
    ("name_not_string", S("name", 12), "name"),
    ("output_not_path", S("output.rrd", 3), "output.rrd"),
    ("free_joints_with_planar_gains", S("model.joints", "free"), "controller.gains.S11"),
]


def write_case(tmp_path: Path, change: Any) -> Path:
    """Write the malformed scenario (and the placeholder model) into tmp_path."""
    (tmp_path / MODEL_NAME).write_text("<mujoco/>\n")
    path = tmp_path / "bad.yaml"
    if isinstance(change, str):
        path.write_text(change)
    else:
        path.write_text(yaml.safe_dump(change(good_scenario()), sort_keys=False))
    return path


def expected_key(key: str, path: Path) -> str:
    return key.replace(FILE, str(path))
