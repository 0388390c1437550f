"""Shared test helpers (from test_thrusters.py): CYCLING_FORCES."""

from __future__ import annotations

CYCLING_FORCES = (-6.596621908629068, -6.596868146124169, -6.596868146319664,
                  -6.5968681462523096)
"""Forces [N] from which plain safeguarded Newton cycled across the curve's inflection,
shrinking its bracket by ulps, and stopped after 200 steps up to 19.7 N off (found by a
random search of 2·10⁵ forces; an S-shaped F makes Newton's steps alternate sides)."""
