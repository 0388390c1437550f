"""The controllers: one :class:`ControllerEntry` per value of ``controller.type``.

An entry holds everything the YAML side needs -- the name, the gain parser, the builder of
the numpy controller, the size of its own state z and whether left-out gains take tuned
defaults; the scenario parser, ``compare``, the command line and the runner read
:data:`CONTROLLERS` (docs/extending.md).  The native side (the C id and the encoder of the
fast path) is keyed by the numpy class in ``marine_pbc.sim.native._controllers``.

Standard library only at import (the command line lists the names before numpy loads);
the numpy modules are imported when a controller is built.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Protocol

from marine_pbc.errors import GainError, ScenarioError
from marine_pbc.registry import Registry

GAIN_NAMES = ("S11", "S22", "S33", "K_I", "K_d")
"""IDA-PBC's gain matrices under ``controller.gains`` (each optional: tuned defaults)."""

GAIN_CONDITIONS = {
    "S11": "S11 + S11ᵀ negative definite",
    "S22": "S22 + S22ᵀ negative definite",
    "S33": "S33 + S33ᵀ negative definite",
    "K_I": "K_I symmetric positive definite",
    "K_d": "K_d symmetric positive definite",
}
"""What each IDA-PBC gain must satisfy (section 4 of the paper), for error messages."""


class GainReader(Protocol):
    """The scenario parser's checkers a gain parser uses (each raises ScenarioError)."""

    def matrix(self, v: Any, path: str, n: int) -> Any:
        """n numbers (the diagonal) or an n×n nested list, as an (n, n) array."""

    def check_keys(self, d: dict, path: str, allowed: tuple[str, ...]) -> None:
        """Refuse a key of ``d`` not in ``allowed`` (naming it, with a close match)."""

    def required(self, d: dict, key: str, path: str, expected: str) -> Any:
        """``d[key]``, or ScenarioError saying it is missing."""


@dataclass(frozen=True)
class ControllerEntry:
    """One controller family (see the module docstring and docs/extending.md)."""

    name: str
    """The value of ``controller.type``."""
    implementation: str
    """``module:Class`` of the numpy controller (:meth:`load`)."""
    summary: str
    """One line: the law and its source."""
    parse_gains: Callable[[ControllerEntry, dict, int, GainReader], dict]
    """``(entry, controller.gains mapping, n, reader)`` -> the ``ControllerConfig`` fields
    of the gains; raises ScenarioError naming ``controller.gains.<key>``."""
    build: Callable[[Any, Any], Any]
    """``(ControllerConfig, design plant)`` -> the numpy controller."""
    states: Callable[[Any, int], int]
    """``(ControllerConfig, n)`` -> the size of the controller's own state z."""
    tuned: bool = True
    """Gains left out take defaults tuned on the design model (``controller.gains``
    optional; every bundled controller); False: every gain is required."""
    matrices: tuple[str, ...] = ()
    """Gain matrices under ``controller.gains``, in the order of the gains dataclass."""
    flags: Mapping[str, bool] = field(default_factory=dict)
    """Boolean options under ``controller.gains`` and their defaults."""
    semi_definite: tuple[str, ...] = ()
    """Matrices that may be positive semi-definite (the others must be definite)."""
    runs_code: bool = False
    """Built by the user's Python code that ``controller.entry`` names (``python``): it
    takes ``controller.entry`` and ``controller.params`` instead of gains, and the runner
    builds it only when the caller allows code (``--allow-code``, ``allow_code=True``)."""

    @property
    def gains_what(self) -> str:
        """What ``controller.gains`` must be, for error messages."""
        if not self.tuned:
            return f"a mapping of {', '.join(self.matrices)}"
        return f"a mapping of {self.name} gains"

    def load(self) -> type:
        """The numpy controller class (imports its module)."""
        module, _, name = self.implementation.partition(":")
        return getattr(importlib.import_module(module), name)


# ---------------------------------------------------------------------------- parsers


def parse_ida_pbc_gains(entry: ControllerEntry, g: dict, n: int, reader: GainReader) -> dict:
    """S11, S22, S33, K_I, K_d, each optional (left out: tuned on the design model at build
    time, :func:`marine_pbc.control.ida_pbc_tuned.tuned_gains`), each given one checked
    against its condition of the paper (:class:`marine_pbc.control.ida_pbc.Gains`; the
    conditions are per matrix, so a given matrix that meets its own holds with any tuned
    others).  The ``ControllerConfig`` fields of the given matrices (None for the others)."""
    import numpy as np

    from marine_pbc.control.ida_pbc import Gains

    gpath = "controller.gains"
    reader.check_keys(g, gpath, GAIN_NAMES)
    mats = {name: reader.matrix(g[name], f"{gpath}.{name}", n)
            for name in GAIN_NAMES if name in g}
    stand_in = {name: (-np.eye(n) if name.startswith("S") else np.eye(n))
                for name in GAIN_NAMES}  # meet every condition: only the given ones are judged
    try:
        Gains(**{**stand_in, **{k: m.copy() for k, m in mats.items()}})
    except np.linalg.LinAlgError as e:  # MAX_GAIN_ABS should prevent it; never a traceback
        raise ScenarioError(gpath, "(the gain matrices)",
                            f"gains whose eigenvalues can be computed ({e})") from None
    except GainError as e:
        name = e.matrix if e.matrix in GAIN_NAMES else "S11"
        cond = GAIN_CONDITIONS.get(e.matrix, "gains satisfying the IDA-PBC conditions")
        detail = str(e).removeprefix(f"{e.matrix}: ")
        if "eigenvalues" in detail:
            detail = detail[detail.index("eigenvalues"):]
        raise ScenarioError(f"{gpath}.{name}", g.get(name), f"{cond} ({detail})") from None
    out: dict = dict.fromkeys(GAIN_NAMES)
    for k, m in mats.items():
        arr = np.array(m, dtype=float)
        arr.flags.writeable = False
        out[k] = arr
    return out


def parse_baseline_gains(entry: ControllerEntry, g: dict, n: int, reader: GainReader) -> dict:
    """The entry's matrices (each optional, SPD or SPSD) and flags:
    ``{"baseline": {name: read-only (n, n) array or bool}}``; matrices left out are absent
    (tuned at build time)."""
    from marine_pbc.control.gains import spd_matrix

    gpath = "controller.gains"
    allowed = entry.matrices + tuple(entry.flags)
    unknown = [k for k in g if k not in allowed]
    if unknown:
        raise ScenarioError(f"{gpath}.{unknown[0]}", g[unknown[0]],
                            f"one of {', '.join(allowed)} for controller.type: {entry.name}")
    out: dict = {}
    for name in entry.matrices:
        if name not in g:
            continue
        path = f"{gpath}.{name}"
        m = reader.matrix(g[name], path, n)
        semi = name in entry.semi_definite
        try:
            m = spd_matrix(name, m, n, semi=semi)
        except GainError as e:
            cond = "symmetric positive semi-definite" if semi else "symmetric positive definite"
            raise ScenarioError(path, g[name], f"a {cond} matrix "
                                f"({str(e).removeprefix(f'{name}: ')})") from None
        out[name] = m
    for name, default in entry.flags.items():
        v = g.get(name, default)
        if not isinstance(v, bool):
            raise ScenarioError(f"{gpath}.{name}", v, "true or false")
        out[name] = v
    return {"baseline": out}


def parse_backstepping_gains(entry: ControllerEntry, g: dict, n: int,
                             reader: GainReader) -> dict:
    """As :func:`parse_baseline_gains`, and K_p Λ symmetric when both are given."""
    import numpy as np

    fields = parse_baseline_gains(entry, g, n, reader)
    out = fields["baseline"]
    if "Lambda" in out and "K_p" in out:
        KpL = out["K_p"] @ out["Lambda"]
        if not np.allclose(KpL, KpL.T, rtol=0, atol=1e-12 * max(1.0, np.abs(KpL).max())):
            raise ScenarioError("controller.gains.K_p", g["K_p"],
                                "K_p with K_p Λ symmetric (e.g. K_p and Lambda both diagonal)")
    return fields


# ---------------------------------------------------------------------------- builders


def _build_ida_pbc(cfg, plant):
    """IDA-PBC with the scenario's gains, any left out tuned on ``plant``."""
    from marine_pbc.control.ida_pbc import IdaPbcController

    given = {name: getattr(cfg, name) for name in GAIN_NAMES}
    if all(m is not None for m in given.values()):
        gains = cfg.gains()  # all given: exactly as before the tuned defaults existed
    else:
        from marine_pbc.control.ida_pbc_tuned import tuned_gains

        gains = tuned_gains(plant, **{k: m for k, m in given.items() if m is not None})
    return IdaPbcController(plant, gains, singularity_margin=cfg.singularity_margin)


def _tuned_builder(gains_path: str) -> Callable[[Any, Any], Any]:
    """A builder ``Controller(plant, Gains.tuned(plant, **cfg.baseline))`` (entry.load())."""
    module, _, name = gains_path.partition(":")

    def build(cfg, plant):
        entry = CONTROLLERS.get(cfg.type)
        gains = getattr(importlib.import_module(module), name)
        return entry.load()(plant, gains.tuned(plant, **cfg.baseline))

    build.__doc__ = f"The controller on ``plant`` with {name}.tuned defaults."
    return build


def _build_python(cfg, plant):
    """The user's controller of ``controller.entry`` (its factory called with
    ``controller.params``), adapted to the loop
    (:func:`marine_pbc.control.python_entry.build_user_controller`)."""
    from marine_pbc.control.python_entry import build_user_controller

    return build_user_controller(cfg, plant)


def _no_gains(entry: ControllerEntry, g: dict, n: int, reader: GainReader) -> dict:
    """``python`` has no gains (the scenario parser refuses ``controller.gains``)."""
    return {}


def _n_states(cfg, n: int) -> int:
    return n


def _no_states(cfg, n: int) -> int:
    return 0


def _backstepping_states(cfg, n: int) -> int:
    return n if cfg.baseline["integral"] else 0


CONTROLLERS: Registry[ControllerEntry] = Registry("controller", "controller.type")
"""Every ``controller.type``, in the order the command line and README list them
(``ida_pbc`` is the default; ``python``, a user's code, last)."""

CONTROLLERS.add(ControllerEntry(
    name="ida_pbc", implementation="marine_pbc.control.ida_pbc:IdaPbcController",
    summary="the paper's IDA-PBC with integral action, (39)-(40)",
    parse_gains=parse_ida_pbc_gains, build=_build_ida_pbc, states=_n_states,
    matrices=GAIN_NAMES))
CONTROLLERS.add(ControllerEntry(
    name="pid", implementation="marine_pbc.control.pid:PidController",
    summary="MIMO nonlinear PID in NED with restoring-force compensation (Fossen 2021, ch. 15)",
    parse_gains=parse_baseline_gains, build=_tuned_builder("marine_pbc.control.pid:PidGains"),
    states=_n_states, matrices=("K_p", "K_d", "K_i"),
    flags=MappingProxyType({"feed_forward": False, "anti_windup": True}),
    semi_definite=("K_i",)))
CONTROLLERS.add(ControllerEntry(
    name="backstepping", implementation="marine_pbc.control.backstepping:BacksteppingController",
    summary="backstepping / Slotine-Li tracking (Fossen 2021, ch. 16)",
    parse_gains=parse_backstepping_gains,
    build=_tuned_builder("marine_pbc.control.backstepping:BacksteppingGains"),
    states=_backstepping_states, matrices=("Lambda", "K_d", "K_p"),
    flags=MappingProxyType({"integral": False})))

CONTROLLERS.add(ControllerEntry(
    name="pd", implementation="marine_pbc.control.pd:PdController",
    summary="MIMO nonlinear PD in NED with restoring-force compensation, no integral action",
    parse_gains=parse_baseline_gains, build=_tuned_builder("marine_pbc.control.pd:PdGains"),
    states=_no_states, matrices=("K_p", "K_d"),
    flags=MappingProxyType({"feed_forward": False})))

CONTROLLERS.add(ControllerEntry(
    name="python", implementation="marine_pbc.control.external:ExternalController",
    summary="a user's controller in Python: controller.entry names its factory, "
            "controller.params its keyword arguments (runs only with --allow-code)",
    parse_gains=_no_gains, build=_build_python, states=_no_states, tuned=False,
    runs_code=True))

CONTROLLER_TYPES = CONTROLLERS.names
"""The values of ``controller.type``."""


def controller_states(cfg, n: int) -> int:
    """Size of the controller's own state z for ``cfg`` (a ``ControllerConfig``)."""
    return CONTROLLERS.get(cfg.type).states(cfg, n)
