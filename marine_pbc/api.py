"""The Python API: load a scenario, change it by key path, run it, read its metrics and
write its outputs, as ``marine-pbc run`` does (README "Python API").

::

    import marine_pbc

    sc = marine_pbc.load("paper_circle", {"controller.gains.K_d": [0.6, 1.0, 0.2]},
                         duration=30.0)
    res = marine_pbc.run(sc)
    res.metrics["rms_position_m"]         # a ``marine-pbc compare`` row
    print(res.summary())                  # the text ``marine-pbc run`` prints
    res.write(rrd="run.rrd", csv="run.csv")

Overrides use the key paths of study files (``controller.gains.K_d``,
``disturbances[0].value``, ``seed``; :mod:`marine_pbc.studies.keypath`): each value is
set in the scenario's YAML data before validation, so a bad key path or value is the
same one-line :class:`~marine_pbc.errors.ScenarioError` naming the key path as in the
file, and a run loaded with overrides is the run of the edited file, bit for bit.
Writing follows ``run``'s rules (:mod:`marine_pbc.io.safety`): no input of the run is
ever an output, an existing file is replaced only with ``force=True``, and the files
are written to temporaries and renamed into place together (or none is).

This module sits above ``studies`` in the layers (it reuses their key paths) and below
the command line.
"""

from __future__ import annotations

import dataclasses
import functools
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from marine_pbc.errors import OutputError, ScenarioError

if TYPE_CHECKING:
    from marine_pbc.analysis.metrics import Summary
    from marine_pbc.io.recording import VehicleGeometry
    from marine_pbc.record import RunRecord
    from marine_pbc.scenario import Scenario

__all__ = ["Observation", "Result", "Simulation", "controller_of", "load", "run"]  # noqa: F822


def __getattr__(name: str):
    if name in ("Simulation", "Observation"):  # the step-wise simulation (marine_pbc.stepping)
        from marine_pbc import stepping

        return getattr(stepping, name)
    raise AttributeError(f"module 'marine_pbc.api' has no attribute {name!r}")


def _plain(value: Any) -> Any:
    """``value`` with numpy arrays and scalars (and tuples) as plain lists and numbers,
    the data a YAML file could hold."""
    if hasattr(value, "tolist") and callable(value.tolist):  # numpy array or scalar
        return _plain(value.tolist())
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _scenario_file(name_or_path: str | Path) -> Path:
    """A scenario file path, or a bundled scenario's name (``"paper_circle"``) resolved;
    :class:`ScenarioError` (with the closest bundled name) when there is neither."""
    from marine_pbc.io.catalog import is_file, resolve_scenario, suggestion

    if not isinstance(name_or_path, (str, Path)):
        raise ScenarioError("scenario", name_or_path,
                            "a scenario file path or a bundled scenario name")
    arg = str(name_or_path)
    path = arg if isinstance(name_or_path, Path) else resolve_scenario(arg)
    if not is_file(path):
        hint = suggestion(arg)
        extra = f"; did you mean {hint!r}?" if hint else " (see marine-pbc list)"
        raise ScenarioError(str(path), arg,
                            f"an existing scenario file or a bundled scenario name{extra}")
    return Path(path)


def _with_controller(data: Any, controller: str, source: str) -> Any:
    """``data`` with ``controller.type`` set as ``marine-pbc run --controller`` does."""
    from marine_pbc.analysis.compare import CONTROLLER_TYPES, variant_data

    if controller not in CONTROLLER_TYPES:
        raise ScenarioError("controller", controller, f"one of {', '.join(CONTROLLER_TYPES)}")
    try:
        return variant_data(data, controller)
    except ScenarioError as e:
        raise ScenarioError("controller", controller,
                            f"a controller with tuned default gains ({source} has "
                            f"controller.type {e.value!r} and {controller} has none)") from None


def load(name_or_path: str | Path, overrides: Mapping[str, Any] | None = None, *,
         seed: int | None = None, duration: float | None = None,
         controller: str | None = None) -> Scenario:
    """Load and validate a scenario, with values changed by key path.

    Parameters
    ----------
    name_or_path : str or pathlib.Path
        A scenario YAML file, or the name of a bundled scenario (``"paper_circle"``,
        see ``marine-pbc list``); a file of that name in the working directory wins.
        A :class:`~pathlib.Path` is always a file.
    overrides : mapping of str to value, optional
        Key path → value, the key paths of study files: ``"controller.gains.K_d"``,
        ``"disturbances[0].value"``, ``"seed"``, ``"simulation.duration"``. Values are
        what the YAML would hold (numbers, lists, mappings; numpy arrays are taken as
        lists), in the file's units (degrees under ``_deg`` keys). Set in the order
        given, after ``controller``.
    seed, duration : optional
        As ``marine-pbc run --seed`` / ``--duration``: the noise (and current) seed and
        the simulated time [s], applied last.
    controller : str, optional
        As ``marine-pbc run --controller``: run this ``controller.type`` instead of the
        scenario's (a baseline the scenario does not configure gets its tuned gains).

    Returns
    -------
    Scenario
        Frozen and validated. With overrides or ``controller``, its ``text`` (stored in
        a recording) is the YAML of the changed data; otherwise the file as written.

    Raises
    ------
    ScenarioError
        One line naming the key path (or the keyword), the value and what was
        expected: a missing file, a bad key path, a value the file could not hold.
    """
    from marine_pbc.scenario import read_scenario_data, scenario_from_data, with_overrides
    from marine_pbc.studies.keypath import set_path
    from marine_pbc.studies.spec import scenario_text

    path = _scenario_file(name_or_path)
    if overrides is not None and not isinstance(overrides, Mapping):
        raise ScenarioError("overrides", overrides,
                            "a mapping of key paths to values, such as "
                            "{'controller.gains.K_d': [30, 30, 30]}")
    data, text = read_scenario_data(path)
    changed = controller is not None or bool(overrides)
    if controller is not None:
        data = _with_controller(data, controller, str(path))
    if overrides:
        if not isinstance(data, dict):  # the validation names the problem
            scenario_from_data(data, path, text)
        for key, value in overrides.items():
            set_path(data, key, _plain(value), key)
    scenario = scenario_from_data(data, path, text)
    if changed:  # the text stored with the run is the data that ran
        scenario = dataclasses.replace(scenario, text=scenario_text(data))
    scenario = with_overrides(scenario, seed=_plain(seed))
    return with_overrides(scenario, duration=_plain(duration))


@dataclasses.dataclass(frozen=True, eq=False)
class Result:
    """One finished run: what :func:`run` returns.

    Attributes
    ----------
    scenario : Scenario
        The scenario that ran.
    record : RunRecord
        Every logged series, one row per step (``record.t``, ``record.eta``, ...).
    simulator : str
        ``"fast"`` (the native C path) or ``"clean"`` (the numpy path).
    reason : str or None
        Why the clean path ran (None on the fast path).
    wall_time_s : float
        Wall-clock time of set-up plus stepping [s].
    geometry : VehicleGeometry
        The vehicle's drawing data, for the recording.
    """

    scenario: Scenario
    record: RunRecord
    simulator: str
    reason: str | None
    wall_time_s: float
    geometry: VehicleGeometry

    @functools.cached_property
    def stats(self) -> Summary:
        """The statistics ``marine-pbc run`` prints
        (:func:`marine_pbc.analysis.metrics.summarize` over the disturbance windows)."""
        from marine_pbc.analysis.metrics import disturbance_windows, summarize

        with _quiet():
            return summarize(self.record, disturbance_windows(self.scenario))

    @functools.cached_property
    def metrics(self) -> dict[str, Any]:
        """The metrics of a ``marine-pbc compare`` row
        (:func:`marine_pbc.analysis.compare.run_metrics`): ``rms_position_m``,
        ``max_position_m``, ``rms_heading_deg``, ``max_heading_deg``,
        ``final_position_m``, ``effort_N2s``, ``saturated_s`` and ``windows``."""
        from marine_pbc.analysis.compare import run_metrics

        with _quiet():
            return run_metrics(self.record, self.scenario)

    def golden_metrics(self) -> dict[str, float]:
        """The flat metrics of the regression tests
        (:func:`marine_pbc.analysis.metrics.golden_metrics`)."""
        from marine_pbc.analysis.metrics import golden_metrics

        with _quiet():
            return golden_metrics(self.record, self.scenario)

    def summary(self) -> str:
        """The summary ``marine-pbc run`` prints (without the ``wrote`` lines)."""
        from marine_pbc.analysis.metrics import fault_lines, format_summary

        sc = self.scenario
        duration = sc.simulation.duration
        path = "fast" if self.reason is None else f"clean ({self.reason})"
        return "\n".join([
            f"{sc.name}: {sc.n} DOF, {duration:g} s, {sc.reference.kind} reference, "
            f"seed {sc.seed}",
            format_summary(self.stats, self.wall_time_s, duration),
            *fault_lines(sc),
            f"simulator: {path}"])

    def write(self, rrd: str | Path | None = None, csv: str | Path | None = None, *,
              force: bool = False) -> list[Path]:
        """Write the rerun recording and/or the CSV, as ``marine-pbc run`` does.

        Parameters
        ----------
        rrd, csv : str or pathlib.Path, optional
            The recording (``.rrd``, the scenario text stored in it) and the CSV to
            write; at least one.
        force : bool
            Replace existing files (never an input of the run: the scenario file, the
            model and its files).

        Returns
        -------
        list of pathlib.Path
            The paths written.

        Raises
        ------
        OutputError
            One line naming ``rrd`` or ``csv``: an input of the run, an existing file
            without ``force``, a missing directory, a failed write. Every path is
            checked before anything is written, and the files are renamed into place
            together: on an error every existing file is as it was.
        """
        from marine_pbc.io.outputs import write_outputs
        from marine_pbc.io.safety import check_output_path, same_file, scenario_inputs

        if rrd is None and csv is None:
            raise OutputError("write: give rrd= and/or csv=, the files to write")
        sc = self.scenario
        inputs = scenario_inputs(sc)
        paths = {}
        for option, value in (("rrd", rrd), ("csv", csv)):
            if value is None:
                continue
            if not isinstance(value, (str, Path)):
                raise OutputError(f"{option}: got {value!r}, expected a file path")
            paths[option] = check_output_path(str(value), option, inputs=inputs, force=force)
        if len(paths) == 2 and same_file(paths["rrd"], paths["csv"]):
            raise OutputError("rrd and csv name the same file")
        return write_outputs(self.record, scenario_text=sc.text, geometry=self.geometry,
                             rrd=paths.get("rrd"), csv=paths.get("csv"), force=force)


class _quiet:
    """No numpy RuntimeWarning from a divergent run's overflow (it is reported as an
    error instead), as on the command line."""

    def __enter__(self) -> None:
        import numpy as np

        self._err = np.errstate(all="ignore")
        self._warn = warnings.catch_warnings()
        self._err.__enter__()
        self._warn.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc: object) -> None:
        self._warn.__exit__(*exc)
        self._err.__exit__(*exc)


def run(scenario: Scenario | str | Path, *, fast: bool | None = None,
        progress: Callable[[float], None] | None = None,
        notify: Callable[[str], None] | None = None, controller: Any = None,
        allow_code: bool = False) -> Result:
    """Run a scenario headless.

    Parameters
    ----------
    scenario : Scenario, str or pathlib.Path
        A scenario from :func:`load`, or what :func:`load` accepts (loaded without
        overrides).
    fast : bool or None
        ``None`` (as the CLI): the native fast path when it supports the scenario, else
        the clean numpy path (``Result.reason`` says why); ``True``: the fast path or
        :class:`~marine_pbc.sim.native.fast.FastPathUnavailable`; ``False``: the clean
        path.
    progress : callable, optional
        Called with the simulated time [s] as the run goes.
    notify : callable, optional
        Receives the one-line notes ``marine-pbc run`` prints before stepping (the
        compile announcement, the clean-path warning).
    controller : object, optional
        Your own controller instead of the scenario's ``controller.type``: any object
        with ``compute(t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot) -> tau`` (optional
        ``reset()`` and ``energy(...)``, :class:`marine_pbc.protocols.UserController`), run
        in the scenario's mode and rate (``sampled``: once per sample, on the fast path).
    allow_code : bool
        Run a ``controller.type: python`` scenario: import its ``controller.entry`` and
        call the factory (``marine-pbc run --allow-code``). Without it such a scenario
        raises :class:`~marine_pbc.errors.ControllerError` before anything runs (not
        needed with ``controller=``: no code of the scenario's runs).

    Returns
    -------
    Result
        The record and what was run; its metrics, summary and :meth:`Result.write`.

    Raises
    ------
    ModelError, ScenarioError
        The model or a value cannot be used (before any stepping).
    ControllerError
        A user's controller: not allowed, cannot be built, or raised or returned a bad
        command while running (one line naming it).
    SimulationError
        The run failed (divergence, a callback error), with the simulation time.
    """
    from marine_pbc.runner import run_scenario
    from marine_pbc.scenario import Scenario

    if not isinstance(scenario, Scenario):
        scenario = load(scenario)
    with _quiet():
        res = run_scenario(scenario, progress=progress, fast=fast, notify=notify,
                           controller=controller, allow_code=allow_code)
    return Result(scenario=scenario, record=res.record,
                  simulator="fast" if res.reason is None else "clean", reason=res.reason,
                  wall_time_s=res.wall_time_s, geometry=res.geometry)


def controller_of(scenario: Scenario | str | Path):
    """The scenario's built-in controller behind the user-controller protocol.

    A :class:`marine_pbc.control.external.SampledLaw`: ``compute(t, eta, nu, eta_ref,
    eta_ref_dot, eta_ref_ddot) -> tau`` of the scenario's ``controller.type`` with its gains
    (tuned defaults included) on its design model, its ζ advanced by forward Euler over the
    control period (the scenario's sampled period, or ``simulation.dt`` for a continuous
    scenario: the period :class:`Simulation` steps).  Wrap it to build your own controller
    (a residual, a filter); ``reset()`` starts ζ again.
    """
    from marine_pbc.control.external import SampledLaw
    from marine_pbc.runner import build
    from marine_pbc.scenario import Scenario

    if not isinstance(scenario, Scenario):
        scenario = load(scenario)
    setup = build(scenario, fast=False)
    cfg = scenario.controller
    period = scenario.simulation.dt * (cfg.sample_steps if cfg.mode == "sampled" else 1)
    return SampledLaw(setup.controller, period, allocator=setup.hook.allocator,
                      zeta0=scenario.initial.zeta)
