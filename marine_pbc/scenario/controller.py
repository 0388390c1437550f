"""``controller:``: its type (read from the controller registry), mode, rate, singularity
margin, design model and gains (each controller's own gain parser,
:data:`marine_pbc.control.registry.CONTROLLERS`), or for ``type: python`` the ``entry``
naming a user's factory and its ``params`` (checked in form only: reading a scenario never
imports the entry, :mod:`marine_pbc.control.python_entry`); and the MJCF file lookup it
shares with ``model:``."""

from __future__ import annotations

import copy
import keyword
import math
import os
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from marine_pbc.control.python_entry import CONTEXT_KEYWORDS, ENTRY_FORM, split_entry
from marine_pbc.control.registry import CONTROLLER_TYPES, CONTROLLERS
from marine_pbc.errors import ScenarioError, short_repr
from marine_pbc.physics.vehicle import SCALE_FACTORS
from marine_pbc.scenario.checks import _check_keys, _choice, _mapping, _number, _required, _string
from marine_pbc.scenario.config import (
    CONTROLLER_MODES,
    MAX_GAIN_ABS,
    MAX_SCALE_FACTOR,
    MAX_SINGULARITY_MARGIN_DEG,
    MODELS_DIR,
    RATE_MULTIPLE_TOL,
    ControllerConfig,
    DesignModelConfig,
)

__all__ = ["CONTROLLER_TYPES", "parse_controller", "model_file"]


def model_file(file: str, key: str, base_dir: Path) -> Path:
    """An MJCF file relative to the scenario's directory, else among the bundled models."""
    candidates = [Path(base_dir) / file]
    if not Path(file).is_absolute():
        candidates.append(MODELS_DIR / file)
    for c in candidates:
        try:
            found = c.is_file()
        except (OSError, ValueError):  # a name longer than NAME_MAX, a NUL
            found = False
        if found:
            return c.resolve()
    shown = " or ".join(str(c) if str(c).isprintable() and len(str(c)) <= 300
                        else short_repr(str(c)) for c in dict.fromkeys(candidates))
    raise ScenarioError(key, file, f"an existing model file (looked for {shown})")


def _parse_design_model(v: Any, base_dir: Path) -> DesignModelConfig | None:
    """``controller.model``: ``file`` (another MJCF) and/or ``scale`` (factors)."""
    path = "controller.model"
    if v is None:
        return None
    d = _mapping(v, path, "a mapping with file and/or scale")
    _check_keys(d, path, ("file", "scale"))
    file = model_path = None
    if "file" in d:
        file = _string(d["file"], f"{path}.file", "the path of an MJCF model file (a string)")
        model_path = model_file(file, f"{path}.file", base_dir)
    scale: list[tuple[str, float]] = []
    if "scale" in d:
        spath = f"{path}.scale"
        sd = _mapping(d["scale"], spath, f"a mapping of factors ({', '.join(SCALE_FACTORS)})")
        _check_keys(sd, spath, SCALE_FACTORS)
        for name in SCALE_FACTORS:
            if name not in sd:
                continue
            key = f"{spath}.{name}"
            what = (f"a factor in (0, {MAX_SCALE_FACTOR:g}]" if name == "mass"
                    else f"a factor in [0, {MAX_SCALE_FACTOR:g}]")
            x = _number(sd[name], key, positive=name == "mass", nonnegative=True, what=what)
            if x > MAX_SCALE_FACTOR:
                raise ScenarioError(key, sd[name], what)
            scale.append((name, x))
    if file is None and not scale:
        return None  # `model: {}` or only factors of 1 omitted: the plant itself
    return DesignModelConfig(file=file, path=model_path, scale=tuple(scale))


def _gain_matrix(v: Any, path: str, n: int) -> np.ndarray:
    expected = f"a list of {n} numbers (the diagonal) or a {n}×{n} nested list ({n} DOF)"
    if not isinstance(v, list) or len(v) != n:
        raise ScenarioError(path, v, expected)
    if all(not isinstance(x, list) for x in v):
        return np.diag([_gain(x, f"{path}[{i}]") for i, x in enumerate(v)])
    if not all(isinstance(row, list) and len(row) == n for row in v):
        raise ScenarioError(path, v, expected)
    return np.array([[_gain(x, f"{path}[{i}][{j}]") for j, x in enumerate(row)]
                     for i, row in enumerate(v)])


def _gain(v: Any, path: str) -> float:
    x = _number(v, path)
    if abs(x) > MAX_GAIN_ABS:
        raise ScenarioError(path, v, f"a gain entry of magnitude at most {MAX_GAIN_ABS:g}")
    return x


CODE_KEYS = ("entry", "params")
"""The keys of ``controller.type: python`` (refused with the other types)."""


def _parse_code(d: dict, kind: str, base_dir: Path) -> dict:
    """``entry`` and ``params`` of a controller built by a user's code (checked in form,
    nothing imported): the ``ControllerConfig`` fields."""
    if "gains" in d:
        raise ScenarioError("controller.gains", d["gains"],
                            f"no gains with controller.type: {kind} (its factory takes its "
                            "own parameters from controller.params)")
    entry = _required(d, "entry", "controller", f"{ENTRY_FORM} for controller.type: {kind}")
    if split_entry(entry) is None:
        raise ScenarioError("controller.entry", entry, ENTRY_FORM)
    ppath = "controller.params"
    params = _mapping(d.get("params", {}), ppath,
                      "a mapping of the factory's keyword arguments")
    for k, value in params.items():
        if k in CONTEXT_KEYWORDS:
            raise ScenarioError(f"{ppath}.{k}", value,
                                f"a keyword other than {', '.join(CONTEXT_KEYWORDS)} (the "
                                "factory is given those by the run)")
        if not k.isidentifier() or keyword.iskeyword(k):
            raise ScenarioError(f"{ppath}.{k}", value,
                                "a key that is a Python identifier (a keyword argument of "
                                "the factory)")
    return {"entry": entry, "params": MappingProxyType(copy.deepcopy(params)),
            "entry_dir": Path(os.path.abspath(base_dir))}


def parse_controller(v: Any, n: int, dt: float, base_dir: Path = Path(".")) -> ControllerConfig:
    path = "controller"
    d = _mapping(v, path, "a mapping with mode and gains")
    _check_keys(d, path, ("type", "mode", "rate_hz", "singularity_margin_deg", "gains", "model",
                          *CODE_KEYS))
    kind = _choice(d.get("type", "ida_pbc"), "controller.type", CONTROLLER_TYPES)
    entry = CONTROLLERS.get(kind)
    if not entry.runs_code:
        for key in CODE_KEYS:
            if key in d:
                raise ScenarioError(f"controller.{key}", d[key],
                                    f"no {key} with controller.type: {kind} (entry and params "
                                    "name a Python controller, controller.type: python)")
    design = _parse_design_model(d.get("model"), base_dir)
    mode = _choice(d.get("mode", "continuous"), "controller.mode", CONTROLLER_MODES)
    rate_hz: float | None = None
    sample_steps = 1
    if mode == "sampled":
        rate_v = _required(d, "rate_hz", path, "a positive control rate [Hz] for mode: sampled")
        rate_hz = _number(rate_v, "controller.rate_hz", positive=True,
                          what="a positive control rate [Hz]")
        ratio = 1.0 / rate_hz / dt
        k = round(ratio)
        if k < 1 or abs(ratio - k) > RATE_MULTIPLE_TOL * max(1.0, ratio):
            raise ScenarioError("controller.rate_hz", rate_v,
                                f"a rate whose period 1/rate_hz is an integer multiple of "
                                f"simulation.dt = {dt:g} s (1/rate_hz / dt = {ratio:.6g})")
        sample_steps = int(k)
    elif "rate_hz" in d:
        raise ScenarioError("controller.rate_hz", d["rate_hz"],
                            "no rate_hz with mode: continuous (set mode: sampled to use it)")
    margin_v = d.get("singularity_margin_deg", 5.0)
    margin = _number(margin_v, "controller.singularity_margin_deg", positive=True,
                     what=f"an angle in (0, {MAX_SINGULARITY_MARGIN_DEG:g}) degrees")
    if margin >= MAX_SINGULARITY_MARGIN_DEG:
        raise ScenarioError("controller.singularity_margin_deg", margin_v,
                            f"an angle in (0, {MAX_SINGULARITY_MARGIN_DEG:g}) degrees")
    common = {"mode": mode, "rate_hz": rate_hz, "sample_steps": sample_steps,
              "period": dt * sample_steps if mode == "sampled" else None,
              "singularity_margin": math.radians(margin), "model": design, "type": kind}
    if entry.runs_code:
        return ControllerConfig(**common, **_parse_code(d, kind, base_dir))
    gpath = "controller.gains"
    if entry.tuned:  # gains all optional: tuned defaults
        g = _mapping(d.get("gains", {}), gpath, entry.gains_what)
    else:
        g = _mapping(_required(d, "gains", path, entry.gains_what), gpath, entry.gains_what)
    return ControllerConfig(**common, **entry.parse_gains(entry, g, n, _READER))


class _Reader:
    """The checkers the controllers' gain parsers use (``GainReader``)."""

    @staticmethod
    def matrix(v: Any, path: str, n: int) -> np.ndarray:
        return _gain_matrix(v, path, n)

    @staticmethod
    def check_keys(d: dict, path: str, allowed) -> None:
        _check_keys(d, path, allowed)

    @staticmethod
    def required(d: dict, key: str, path: str, expected: str) -> Any:
        return _required(d, key, path, expected)


_READER = _Reader()
