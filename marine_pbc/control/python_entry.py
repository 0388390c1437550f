"""``controller.type: python``: a user's controller named in a scenario by its factory.

A scenario names the factory like an entry point, ``controller.entry:
"package.module:factory"`` (a module path, a colon, an attribute path), and gives it
keyword arguments under ``controller.params``.  Building the run (never reading the
scenario) imports the module and calls::

    factory(**controller.params, n=..., period=..., plant=...)

with, of the three context keywords, those the factory's signature names (all three if it
takes ``**kwargs``): ``n`` the degrees of freedom (3 planar, 6), ``period`` the control
period T [s] in ``sampled`` mode (None in ``continuous`` mode), ``plant`` the design model
(:class:`marine_pbc.physics.vehicle.Plant`: ``controller.model``, else the vehicle's own).
A class is a factory too.  The factory returns the controller: an object with
``compute(t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot) -> tau`` (and optionally
``reset()`` and ``energy(...)``, :mod:`marine_pbc.control.external`), which the loop calls
through :class:`~marine_pbc.control.external.ExternalController`.  Each build calls the
factory again with fresh copies of the parameters.

The module is looked up on ``sys.path`` (installed packages, ``PYTHONPATH``) and then in
the scenario file's directory (added to the end of ``sys.path`` for the import only).

Every failure is one :class:`~marine_pbc.errors.ControllerError` line naming
``controller.entry``: a module that does not import (with the error it raised), a missing
or non-callable attribute, a factory that raises, an object without ``compute``.  Whoever
builds the run decides whether the code may run: :func:`check_allowed` refuses it unless
the user allowed it (``--allow-code``, ``allow_code=True``), and :func:`user_errors` keeps
a user's controller failing while running a ControllerError on either simulator.
"""

from __future__ import annotations

import copy
import importlib
import sys
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from marine_pbc.control.registry import CONTROLLERS
from marine_pbc.errors import ControllerError, SimulationError, short_repr

__all__ = ["CONTEXT_KEYWORDS", "ENTRY_FORM", "build_user_controller", "check_allowed",
           "entry_files", "load_factory", "make_user_controller", "split_entry",
           "user_errors"]

ENTRY_KEY = "controller.entry"

CONTEXT_KEYWORDS = ("n", "period", "plant")
"""The keywords the factory may take besides ``controller.params`` (reserved there)."""

ENTRY_FORM = "a string 'package.module:factory' (a module path, a colon, the factory's name)"
"""What ``controller.entry`` must be, for error messages."""

MAX_ERROR_CHARS = 300
"""Longest text of a user's exception put into an error line (its message may be long)."""

COMPUTE_SIGNATURE = "compute(t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot)"


def split_entry(entry: object) -> tuple[str, str] | None:
    """``(module, attribute)`` of a well-formed entry (dotted identifiers either side of
    one colon), else None.  Imports nothing."""
    if not isinstance(entry, str) or entry.count(":") != 1:
        return None
    module, attr = entry.split(":")
    parts = [*module.split("."), *attr.split(".")]
    if not all(p.isidentifier() for p in parts):
        return None
    return module, attr


def entry_files(cfg) -> list[Path]:
    """The source files of ``cfg.entry``'s module and of the packages above it, found as
    the import would find them (``sys.path``, then ``cfg.entry_dir``) but without running
    any of them: inputs of the run, which no output may replace.  ``[]`` for another
    controller type, a module that is not a file, or one not found."""
    from importlib.machinery import PathFinder

    parts = split_entry(getattr(cfg, "entry", None))
    if parts is None:
        return []
    search: list[str] | None = [*sys.path, *([str(cfg.entry_dir)] if cfg.entry_dir else [])]
    found, name = [], ""
    for part in parts[0].split("."):
        name = f"{name}.{part}" if name else part
        try:
            spec = PathFinder.find_spec(name, search)
        except (ImportError, ValueError, OSError):
            return found
        if spec is None:
            return found
        if spec.has_location and spec.origin:
            found.append(Path(spec.origin))
        search = list(spec.submodule_search_locations or [])
    return found


def _error(entry: str, expected: str) -> ControllerError:
    return ControllerError(f"{ENTRY_KEY}: got {short_repr(entry)}, expected {expected}")


def _exception_text(exc: BaseException) -> str:
    text = " ".join(f"{type(exc).__name__}: {exc}".split())
    return text if len(text) <= MAX_ERROR_CHARS else text[: MAX_ERROR_CHARS - 3] + "..."


def _import(module: str, search_dir: Path | None):
    """Import ``module``, with ``search_dir`` at the end of ``sys.path`` meanwhile."""
    extra = None if search_dir is None else str(search_dir)
    added = extra is not None and extra not in sys.path
    if added:
        sys.path.append(extra)
    try:
        importlib.invalidate_caches()  # a module written since the interpreter started
        return importlib.import_module(module)
    finally:
        if added:
            try:
                sys.path.remove(extra)
            except ValueError:  # the module's own code removed it
                pass


def load_factory(entry: str, search_dir: Path | None = None) -> Callable[..., Any]:
    """The callable ``entry`` names, its module imported (:class:`ControllerError` naming
    ``controller.entry`` if it is malformed, does not import, or names nothing callable)."""
    parts = split_entry(entry)
    if parts is None:
        raise _error(entry, ENTRY_FORM)
    module_name, attr = parts
    try:
        obj: Any = _import(module_name, search_dir)
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - a user's module: name it, one line
        raise _error(entry, f"a module that imports (importing {module_name} raised "
                            f"{_exception_text(exc)})") from None
    where = module_name
    for name in attr.split("."):
        if not hasattr(obj, name):
            raise _error(entry, f"a factory in module {module_name} ({where} has no "
                                f"attribute {name!r})")
        obj = getattr(obj, name)
        where = f"{where}.{name}"
    if not callable(obj):
        raise _error(entry, f"a callable factory ({where} is {type(obj).__name__} "
                            f"{short_repr(obj)})")
    return obj


def check_allowed(cfg, *, allow_code: bool) -> None:
    """Refuse a controller config whose controller is the user's Python code
    (``controller.type: python``, a ``ControllerConfig``) unless ``allow_code``; when
    allowed, import its factory (not called yet), so that a module that does not import is
    one line before anything runs.  Nothing for the other types."""
    if not CONTROLLERS.get(cfg.type).runs_code:
        return
    if not allow_code:
        raise ControllerError(
            f"controller.type: {cfg.type} runs the Python code of {ENTRY_KEY} "
            f"{short_repr(cfg.entry)}; a scenario runs code only if the user allows it: "
            "--allow-code on the command line (allow_code=True in Python)")
    load_factory(cfg.entry, cfg.entry_dir)


@contextmanager
def user_errors() -> Iterator[None]:
    """A :class:`ControllerError` that a simulator wrapped in a :class:`SimulationError`
    (the clean path reports what its MuJoCo callback raised that way) comes out as itself:
    a user's controller that raises or returns a bad command is the user's error, not a
    failed run, on either simulator."""
    try:
        yield
    except SimulationError as exc:
        if isinstance(exc.__cause__, ControllerError):
            raise exc.__cause__ from None
        raise


def _context_for(factory: Callable[..., Any], context: dict[str, Any]) -> dict[str, Any]:
    """The context keywords ``factory`` takes: those its signature names, all with
    ``**kwargs`` (or when it has no signature to read)."""
    import inspect

    try:
        sig = inspect.signature(factory)
    except (TypeError, ValueError):
        return dict(context)
    params = sig.parameters.values()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
        return dict(context)
    names = {p.name for p in params if p.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD,
                                                  inspect.Parameter.KEYWORD_ONLY)}
    return {k: v for k, v in context.items() if k in names}


def make_user_controller(entry: str, params: Mapping[str, Any] | None = None, *, n: int,
                         period: float | None, plant: Any,
                         search_dir: Path | None = None) -> Any:
    """Import ``entry``'s factory and call it (see the module docstring); the object it
    returns, checked to have ``compute``."""
    factory = load_factory(entry, search_dir)
    kwargs = copy.deepcopy(dict(params or {}))
    kwargs.update(_context_for(factory, {"n": n, "period": period, "plant": plant}))
    try:
        user = factory(**kwargs)
    except Exception as exc:  # noqa: BLE001 - a user's code: name it, one line
        given = ", ".join(kwargs) or "no arguments"
        raise ControllerError(f"{ENTRY_KEY}: the factory {entry} raised "
                              f"{_exception_text(exc)} (called with {given})") from None
    if not callable(getattr(user, "compute", None)):
        raise ControllerError(f"{ENTRY_KEY}: the factory {entry} returned "
                              f"{type(user).__name__} {short_repr(user)}, expected an object "
                              f"with a {COMPUTE_SIGNATURE} method")
    return user


def build_user_controller(cfg, plant):
    """The loop's controller of a ``controller.type: python`` config: the factory's object
    behind :class:`~marine_pbc.control.external.ExternalController`, named by its entry in
    error messages."""
    from marine_pbc.control.external import ExternalController

    user = make_user_controller(cfg.entry, cfg.params, n=plant.n, period=cfg.period,
                                plant=plant, search_dir=cfg.entry_dir)
    return ExternalController(user, plant.n, plant=plant, name=cfg.entry)
