"""The seafloor of an MJCF model, and the ranges of acoustic beams (DVL) to it.

The seafloor is every geom whose name starts with :data:`SEAFLOOR_PREFIX` (``seafloor``,
``seafloor_slope``, ...): planes, height fields, meshes or primitives, on the world body or
any other (a vehicle's own geoms are never the seafloor unless so named).  Ranges are
MuJoCo's own ray intersections with those geoms (``mju_rayGeom``, ``mj_rayHfield``,
``mj_rayMesh``: what ``mj_ray`` does per geom), so no other geom (a marker, the hull) blocks a
beam.  A MuJoCo plane (and a height field) is hit only from the side of its local +z: in the
NED models (z down) a seafloor plane below the vehicle needs ``zaxis="0 0 -1"``::

    <geom name="seafloor" type="plane" pos="0 0 30" zaxis="0 0 -1" size="0 0 1"/>

The beam geometry and its validity are :mod:`marine_pbc.navigation.dvl`'s (pure numpy);
this module only measures distances.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from marine_pbc.errors import ModelError

__all__ = ["SEAFLOOR_PREFIX", "seafloor_geoms", "beam_ranges"]

SEAFLOOR_PREFIX = "seafloor"
"""Geoms named ``seafloor*`` are the seafloor."""

UNIT_TOL = 1e-9
"""|‖d‖ − 1| allowed of a beam direction (they are unit vectors: a range is a distance)."""

_PRIMITIVES = {int(mujoco.mjtGeom.mjGEOM_PLANE), int(mujoco.mjtGeom.mjGEOM_SPHERE),
               int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_ELLIPSOID),
               int(mujoco.mjtGeom.mjGEOM_CYLINDER), int(mujoco.mjtGeom.mjGEOM_BOX)}
_HFIELD = int(mujoco.mjtGeom.mjGEOM_HFIELD)
_MESH = int(mujoco.mjtGeom.mjGEOM_MESH)


def seafloor_geoms(model: mujoco.MjModel) -> np.ndarray:
    """The ids of the seafloor geoms; ModelError when the model has none."""
    ids = [g for g in range(model.ngeom)
           if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or "")
           .startswith(SEAFLOOR_PREFIX)]
    if not ids:
        raise ModelError(f"the model has no seafloor: no geom named {SEAFLOOR_PREFIX}* (a "
                         f"plane with zaxis=\"0 0 -1\" or a height field below the vehicle); "
                         f"a bottom-tracking DVL needs one")
    return np.array(ids, dtype=np.int64)


def _ray(model, data, g: int, pnt: np.ndarray, vec: np.ndarray) -> float:
    kind = int(model.geom_type[g])
    if kind in _PRIMITIVES:
        return mujoco.mju_rayGeom(data.geom_xpos[g], data.geom_xmat[g], model.geom_size[g],
                                  pnt, vec, kind)
    if kind == _HFIELD:
        return mujoco.mj_rayHfield(model, data, g, pnt, vec)
    if kind == _MESH:
        return mujoco.mj_rayMesh(model, data, g, pnt, vec)
    raise ModelError(f"seafloor geom {g} has a type rays cannot hit ({kind})")


def beam_ranges(model: mujoco.MjModel, data: mujoco.MjData, site_pos, beam_dirs_world,
                max_range: float, geoms: np.ndarray | None = None) -> np.ndarray:
    """The distance along each beam from ``site_pos`` to the seafloor.

    Parameters
    ----------
    model, data :
        The model and its current state (geom poses as after ``mj_forward``/``mj_step``).
    site_pos : (3,)
        The transducer's position (world frame, NED).
    beam_dirs_world : (k, 3)
        Unit beam directions (world frame); e.g. ``Dvl.beam_directions(R)``.
    max_range : float
        Longest range reported [m]; a farther return, or none, is ``inf``.
    geoms :
        The seafloor geom ids (default :func:`seafloor_geoms`, which raises ModelError
        when there is no seafloor).

    Returns
    -------
    (k,) ranges [m], ``inf`` where a beam meets no seafloor within ``max_range``.
    """
    if geoms is None:
        geoms = seafloor_geoms(model)
    pnt = np.array(site_pos, dtype=float).reshape(3)
    dirs = np.array(beam_dirs_world, dtype=float)
    if dirs.ndim != 2 or dirs.shape[1] != 3:
        raise ValueError(f"beam_dirs_world must have shape (k, 3), got {dirs.shape}")
    if np.any(np.abs(np.linalg.norm(dirs, axis=1) - 1.0) > UNIT_TOL):
        raise ValueError("beam_dirs_world must be unit vectors")
    if any(not data.geom_xmat[g].any() for g in geoms):
        raise ValueError("the seafloor geoms have no pose yet: call mujoco.mj_forward first")
    out = np.full(dirs.shape[0], math.inf)
    for i in range(dirs.shape[0]):
        vec = np.ascontiguousarray(dirs[i])
        for g in geoms:
            x = _ray(model, data, int(g), pnt, vec)
            if 0.0 <= x < out[i]:
                out[i] = x
    out[out > max_range] = math.inf
    return out
