"""Episodes written as ``.rrd`` recordings with the single-run layout.

``RecordEpisode(env, folder)`` writes each finished episode (terminated or truncated) of a
:class:`~marine_pbc.envs.env.MarinePbcEnv` to ``folder/<scenario>-episode-<k>.rrd`` (with
``name_prefix``), the same recording ``marine-pbc run --out`` writes, so a learnt policy is
looked at like any run.  An existing file is never replaced (``force=True`` allows it).
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym

from marine_pbc.errors import OutputError

__all__ = ["RecordEpisode"]


class RecordEpisode(gym.Wrapper):
    """Write every finished episode to a recording (module docstring)."""

    def __init__(self, env, folder, *, name_prefix: str | None = None,
                 force: bool = False) -> None:
        super().__init__(env)
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise OutputError(f"folder: {self.folder} is not a directory")
        self.prefix = name_prefix or f"{env.unwrapped.scenario.name}-episode"
        self.force = force
        self.episode = 0
        self.written: list[Path] = []

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            self._write()
        return obs, reward, terminated, truncated, info

    def _write(self) -> None:
        from marine_pbc.io.outputs import write_outputs
        from marine_pbc.io.safety import check_output_path, scenario_inputs

        base = self.env.unwrapped
        result = base.finish()
        path = self.folder / f"{self.prefix}-{self.episode}.rrd"
        self.episode += 1
        target = check_output_path(str(path), "rrd", inputs=scenario_inputs(base.scenario),
                                   force=self.force)
        self.written += write_outputs(result.record, scenario_text=base.scenario.text,
                                      geometry=result.geometry, rrd=target, csv=None,
                                      force=self.force)
