"""The summary table of a study's rows (printed by ``sweep`` and ``report``).

Grid studies: one line per grid point with the main metrics — the value when
the point has one run, else mean / std / max over its ok runs (population
std, ``numpy.std``). Random studies (and the random part of grid × random):
the 5th / 50th / 95th percentiles (``numpy.percentile``, linear) of each main
metric over the ok runs, and the worst runs by the chosen metric. Failed runs
(``diverged``, ``error``) are counted and listed, never averaged.
Headings are shown in degrees; the file keeps radians. A metric that is 0 in
every ok run (typically the saturated time) gets one line instead of columns.
"saturated [s]" is the time during which at least one thruster is saturated
(``saturated_time/any``), as in ``run`` and ``compare``. Runs whose files
(``--runs-dir``) could not be written are counted and the first reason shown.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

MAIN_METRICS = ("all/rms_position", "all/max_position", "all/rms_heading", "effort",
                "saturated_time/any")
"""Metrics of the summary table (columns of the results file)."""

DEFAULT_METRIC = "all/rms_position"

WORST_RUNS = 5
"""How many of the worst runs are listed."""

LISTED_FAILURES = 5
"""How many failed runs are listed with their message."""


def _unit(metric: str) -> tuple[str, float]:
    if metric.endswith("heading") or metric.endswith("heading_error"):
        return "deg", 180.0 / math.pi
    if "position" in metric:
        return "m", 1.0
    if metric == "effort":
        return "N²s", 1.0
    if metric.startswith("saturated_time"):
        return "s", 1.0
    return "", 1.0


def fmt_value(v: Any) -> str:
    """A varied value, compactly (vectors as [a, b, c])."""
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(fmt_value(x) for x in v) + "]"
    return str(v)


def _num(x: float) -> str:
    if x is None or not math.isfinite(x):
        return "nan" if x is None or math.isnan(x) else str(x)
    return f"{x:.4g}"


def metric_values(rows: list[dict[str, Any]], metric: str) -> np.ndarray:
    """The metric over the ok runs, in the table's units."""
    _, scale = _unit(metric)
    vals = [r.get(metric) for r in rows if r.get("status") == "ok"]
    return np.array([np.nan if v is None else v * scale for v in vals], float)


def group_by(rows: list[dict[str, Any]], keys: list[str]) -> list[tuple[tuple, list[dict]]]:
    """Rows grouped by the values of ``keys``, groups in run order."""
    groups: dict[str, tuple[tuple, list[dict]]] = {}
    for r in sorted(rows, key=lambda r: r["run"]):
        vals = tuple(r.get(k) for k in keys)
        groups.setdefault(json.dumps(vals, default=str), (vals, []))[1].append(r)
    return list(groups.values())


def _table(header: list[str], lines: list[list[str]]) -> list[str]:
    widths = [max(len(h), *(len(ln[i]) for ln in lines)) if lines else len(h)
              for i, h in enumerate(header)]
    out = ["  ".join(h.rjust(w) if i else h.ljust(w) for i, (h, w) in
                     enumerate(zip(header, widths, strict=True)))]
    out += ["  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in
                      enumerate(zip(ln, widths, strict=True))) for ln in lines]
    return out


SHORT_NAMES = {"all/rms_position": "RMS pos", "all/max_position": "max pos",
               "all/rms_heading": "RMS psi", "all/max_heading": "max psi",
               "final/position_error": "final pos", "effort": "effort",
               "saturated_time/any": "saturated"}
"""Column headings of the tables (the file's column names elsewhere)."""


def metric_head(metric: str, short: bool = False) -> str:
    unit, _ = _unit(metric)
    name = SHORT_NAMES.get(metric, metric) if short else metric
    return f"{name} [{unit}]" if unit else name


def _never_nonzero(rows: list[dict[str, Any]], metric: str) -> bool:
    x = metric_values(rows, metric)
    return bool(x.size) and bool(np.all(x[np.isfinite(x)] == 0))


def status_line(rows: list[dict[str, Any]], n_runs: int | None = None) -> str:
    counts = {s: sum(r.get("status") == s for r in rows) for s in ("ok", "diverged", "error")}
    total = f"{len(rows)} of {n_runs} runs" if n_runs and n_runs != len(rows) else \
        f"{len(rows)} runs"
    return f"{total}: {counts['ok']} ok, {counts['diverged']} diverged, {counts['error']} error"


def grid_table(rows: list[dict[str, Any]], grid_keys: list[str],
               metrics: tuple[str, ...] = MAIN_METRICS) -> list[str]:
    groups = group_by(rows, grid_keys)
    single = all(len(g) == 1 for _, g in groups)
    metrics = tuple(m for m in metrics if not _never_nonzero(rows, m))
    header = [*grid_keys, "runs", "failed"]
    for m in metrics:
        head = metric_head(m, short=True)
        header += [head] if single else [f"{head} mean", "std", "max"]
    lines = []
    for vals, g in groups:
        failed = sum(r.get("status") != "ok" for r in g)
        line = [fmt_value(v) for v in vals] + [str(len(g)), str(failed)]
        for m in metrics:
            x = metric_values(g, m)
            x = x[np.isfinite(x)]
            if single:
                line.append(_num(float(x[0])) if x.size else "-")
            elif x.size:
                line += [_num(float(x.mean())), f"{float(x.std()):.2g}", _num(float(x.max()))]
            else:
                line += ["-", "-", "-"]
        lines.append(line)
    return _table(header, lines)


def percentile_table(rows: list[dict[str, Any]],
                     metrics: tuple[str, ...] = MAIN_METRICS) -> list[str]:
    lines = []
    for m in metrics:
        x = metric_values(rows, m)
        x = x[np.isfinite(x)]
        if x.size:
            p5, p50, p95 = np.percentile(x, [5, 50, 95])
            lines.append([metric_head(m), _num(p5), _num(p50), _num(p95), _num(x.mean()),
                          _num(x.max())])
        else:
            lines.append([metric_head(m), "-", "-", "-", "-", "-"])
    return _table(["metric", "p5", "p50", "p95", "mean", "max"], lines)


def worst_runs(rows: list[dict[str, Any]], keys: list[str], metric: str,
               k: int = WORST_RUNS) -> list[str]:
    ok = [r for r in rows if r.get("status") == "ok" and r.get(metric) is not None
          and math.isfinite(r[metric])]
    ok.sort(key=lambda r: r[metric], reverse=True)
    _, scale = _unit(metric)
    out = [f"worst runs by {metric_head(metric)}:"]
    for r in ok[:k]:
        shown = ", ".join(f"{key} = {fmt_value(r.get(key))}" for key in keys)
        out.append(f"  run {r['run']}: {_num(r[metric] * scale)}" + (f" ({shown})"
                                                                     if shown else ""))
    return out


def failures(rows: list[dict[str, Any]], k: int = LISTED_FAILURES) -> list[str]:
    bad = [r for r in rows if r.get("status") != "ok"]
    out = [f"  run {r['run']} {r.get('status')}: {r.get('message', '')}" for r in bad[:k]]
    if len(bad) > k:
        out.append(f"  ... and {len(bad) - k} more")
    return out


def summary_text(rows: list[dict[str, Any]], meta: dict[str, Any],
                 metric: str = DEFAULT_METRIC) -> str:
    """The whole summary: status line, grid or percentile table, worst runs, failures."""
    grid_keys, random_keys = list(meta.get("grid_keys", [])), list(meta.get("random_keys", []))
    metrics = MAIN_METRICS if metric in MAIN_METRICS else (metric, *MAIN_METRICS)
    lines = [f"study {meta.get('name', '?')}: " + status_line(rows, meta.get("n_runs"))]
    if not rows:
        return "\n".join(lines)
    if grid_keys:
        lines += grid_table(rows, grid_keys, metrics)
        lines += [f"{m}: 0 in every ok run" for m in metrics if _never_nonzero(rows, m)]
    if meta.get("random_n"):
        if not grid_keys:
            lines += percentile_table(rows, metrics)
        lines += worst_runs(rows, [*grid_keys, *random_keys], metric)
    lines += failures(rows)
    unwritten = [r for r in rows if r.get("files_error")]
    if unwritten:
        lines.append(f"{len(unwritten)} runs kept their metrics but not their run files "
                     f"(run {unwritten[0]['run']}: {unwritten[0]['files_error']})")
    return "\n".join(lines)
