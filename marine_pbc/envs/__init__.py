"""Gymnasium environments of marine_pbc (``pip install "marine-pbc[rl]"``), registered on
import (README "Gymnasium environments"):

- ``marine_pbc/Scenario-v0``: any scenario (keyword ``scenario=``: a file or bundled name);
- ``marine_pbc/PaperCircle-v0``: the paper's circle (``paper_circle``, 10 Hz, thrusters
  bounded to ±THRUST_BOUND_PAPER_N for the normalised action);
- ``marine_pbc/BlueROV2StationKeeping-v0``: the BlueROV2 Heavy holding station in a 0.3 m/s
  current with T200 thrusters (``bluerov2_station_keeping_current``, 10 Hz).

Each has a native batched vector env (``gymnasium.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point")``).  Modules: :mod:`.core` (spaces, scaling,
reward), :mod:`.env`, :mod:`.vector`, :mod:`.expert` (built-in controllers as policies),
:mod:`.record` (episodes as ``.rrd``).
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as exc:  # pragma: no cover - the extra is not installed
    raise ImportError("marine_pbc.envs needs gymnasium: pip install \"marine-pbc[rl]\"") from exc

__all__ = ["ENV_IDS", "THRUST_BOUND_PAPER_N"]

THRUST_BOUND_PAPER_N = 200.0
"""u_max of the paper vehicle's (ideal, unlimited) thrusters for the normalised action [N]:
above the largest command IDA-PBC gives on the paper's circle (149 N, at the start)."""

_ENTRY = "marine_pbc.envs.env:MarinePbcEnv"
_VECTOR = "marine_pbc.envs.vector:MarinePbcVectorEnv"

ENV_IDS = {
    "marine_pbc/Scenario-v0": {},
    "marine_pbc/PaperCircle-v0": {"scenario": "paper_circle",
                                  "thrust_bound": THRUST_BOUND_PAPER_N},
    "marine_pbc/BlueROV2StationKeeping-v0": {"scenario": "bluerov2_station_keeping_current"},
}
"""Registered ids and their keywords."""

for _id, _kwargs in ENV_IDS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(_id, entry_point=_ENTRY, vector_entry_point=_VECTOR,
                           kwargs=dict(_kwargs), disable_env_checker=False)
