"""``marine-pbc report --plot``: a figure of a study's results (needs matplotlib).

Tuning results (``marine-pbc tune``): the optimisation history and the parameter
importances (:func:`_tuning_figure`). Grid studies: the metric (mean over the ok runs of
each point, error bars ± std when a point has several runs) against the x key (the first grid key
unless ``--x``), one line per combination of the other grid keys; a
vector-valued x key is shown by its values as category labels. Random
studies: the histogram and the empirical CDF of the metric over the ok runs,
or, with ``--x`` a scalar random key, the metric against it (one dot per run).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from marine_pbc.errors import StudyError
from marine_pbc.studies.summary import fmt_value, group_by, metric_head, metric_values


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise StudyError("--plot: needs matplotlib (pip install 'marine-pbc[plot]')") from None
    return plt


def check_format(out: Path, shown: str) -> str:
    """The figure format named by ``out``'s extension, or :class:`StudyError` listing the
    formats matplotlib can write."""
    _pyplot()
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    formats = sorted(FigureCanvasAgg.get_supported_filetypes())
    ext = out.suffix.lstrip(".").lower()
    if ext not in formats:
        raise StudyError(f"--plot: got {shown!r}, expected a file name ending in one of "
                         f"{', '.join('.' + f for f in formats)}")
    return ext


def plot_results(rows: list[dict[str, Any]], meta: dict[str, Any], out: Path, *,
                 x: str | None, metric: str, force: bool = False) -> None:
    """Draw the figure and write it to ``out``: to a temporary file beside it, renamed into
    place (:class:`marine_pbc.io.safety.PendingOutputs`), so that a failure leaves the
    old file and no temporary; ``out`` created meanwhile is replaced only with ``force``."""
    import os

    from marine_pbc.errors import MarinePbcError
    from marine_pbc.io.safety import PendingOutputs

    plt = _pyplot()
    fmt = check_format(out, str(out))
    grid_keys = list(meta.get("grid_keys", []))
    ok = [r for r in rows if r.get("status") == "ok"]
    if not ok:
        raise StudyError(f"--plot: {metric}: no ok runs to plot")
    if "tuning" in meta:
        fig = _tuning_figure(plt, rows, meta)
    elif grid_keys and (x is None or x in grid_keys):
        fig = _grid_figure(plt, rows, grid_keys, x or grid_keys[0], metric)
    else:
        fig = _random_figure(plt, rows, x, metric)
    what = "tuning" if "tuning" in meta else "study"
    fig.suptitle(f"{what} {meta.get('name', '')}: {len(ok)} ok of {len(rows)} runs")
    fig.tight_layout()
    pending = PendingOutputs()
    try:
        fig.savefig(pending.temp_path(out), dpi=120, format=fmt)
        if not force and os.path.lexists(out):
            raise StudyError(f"--plot: {out} was created meanwhile; pass --force to replace it")
        pending.commit()
    except OSError as e:
        raise StudyError(f"--plot: cannot write {out} ({e.strerror or e}); nothing "
                         "written") from None
    except MarinePbcError as e:
        raise StudyError(f"--plot: {e}") from None
    finally:
        pending.discard()
        plt.close(fig)


def _tuning_figure(plt, rows, meta):
    """A tuning's results: the optimisation history (each trial's value, the best so far)
    and the parameters' importances (:func:`marine_pbc.studies.tuning.param_importances`)."""
    import math

    from marine_pbc.studies.tuning import history, param_importances

    hist = history(rows, meta)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    done = [(t, v) for t, v, _ in hist if math.isfinite(v)]
    if done:
        ts, vs = zip(*done, strict=True)
        ax.plot(ts, vs, "o", ms=4, alpha=0.6, label="trial value (mean J of its runs)")
        ax.step(ts, np.minimum.accumulate(vs), where="post", color="C3", label="best so far")
        if max(vs) > 0 and min(vs) > 0 and max(vs) / min(vs) > 30:
            ax.set_yscale("log")
    failed = [t for t, v, _ in hist if not math.isfinite(v)]
    if failed:
        ax.plot(failed, [ax.get_ylim()[1]] * len(failed), "x", color="k", label="failed")
    ax.set_xlabel("trial")
    ax.set_ylabel("objective J")
    ax.set_title("optimisation history")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    imp = param_importances(rows, meta)
    if imp:
        names = list(imp)[::-1]
        bx.barh(names, [imp[n] for n in names], color="C0")
        bx.set_xlabel("importance (PED-ANOVA)")
    else:
        bx.text(0.5, 0.5, "too few finished trials", ha="center", va="center",
                transform=bx.transAxes)
    bx.set_title("parameter importances")
    return fig


def _grid_figure(plt, rows, grid_keys, x, metric):
    others = [k for k in grid_keys if k != x]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    xs_all = [v for (v,), _ in group_by(rows, [x])]
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in xs_all)
    for vals, group in group_by(rows, others):
        pts = []
        for (xv,), g in group_by(group, [x]):
            y = metric_values(g, metric)
            y = y[np.isfinite(y)]
            pos = xv if numeric else xs_all.index(xv)
            pts.append((pos, y.mean() if y.size else np.nan, y.std() if y.size > 1 else 0.0))
        p = np.array(pts, float)
        label = ", ".join(f"{k} = {fmt_value(v)}" for k, v in zip(others, vals, strict=True))
        ax.errorbar(p[:, 0], p[:, 1], yerr=p[:, 2] if np.any(p[:, 2]) else None, marker="o",
                    capsize=3, label=label or None)
    if not numeric:
        ax.set_xticks(range(len(xs_all)), [fmt_value(v) for v in xs_all], rotation=20,
                      ha="right")
    ax.set_xlabel(x)
    ax.set_ylabel(metric_head(metric))
    ax.grid(True, alpha=0.3)
    if others:
        ax.legend(fontsize="small")
    return fig


def _random_figure(plt, rows, x, metric):
    y = metric_values(rows, metric)
    if x is not None:
        ok = [r for r in rows if r.get("status") == "ok"]
        xv = [r.get(x) for r in ok]
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in xv):
            raise StudyError(f"--x: {x} is not a scalar number in every run; plot it as a grid "
                             "key or omit --x")
        fig, ax = plt.subplots(figsize=(7, 4.5))
        ax.plot(xv, y, "o", ms=3)
        ax.set_xlabel(x)
        ax.set_ylabel(metric_head(metric))
        ax.grid(True, alpha=0.3)
        return fig
    y = np.sort(y[np.isfinite(y)])
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    a1.hist(y, bins=max(5, min(50, int(np.sqrt(y.size)) * 2)))
    a1.set_xlabel(metric_head(metric))
    a1.set_ylabel("runs")
    a2.step(y, np.arange(1, y.size + 1) / y.size, where="post")
    a2.set_xlabel(metric_head(metric))
    a2.set_ylabel("fraction of runs ≤ x")
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
    return fig
