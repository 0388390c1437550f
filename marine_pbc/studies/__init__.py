"""Studies: many runs of one base scenario (``marine-pbc sweep`` / ``report``).

A layer above the runner: :mod:`.spec` (study files, key paths, seeds, the
resolved runs), :mod:`.worker` (one run -> one row), :mod:`.engines` (local
process pool, Dask), :mod:`.results` (the Parquet file, resume),
:mod:`.summary` and :mod:`.plot` (tables, figures), :mod:`.cli`.
Nothing below the runner knows about studies.
"""

from __future__ import annotations

from marine_pbc.studies.spec import Run, Study, load_study, run_seeds

__all__ = ["Run", "Study", "load_study", "run_seeds"]
