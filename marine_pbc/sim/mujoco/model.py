"""Load the MJCF vehicle, choose its joint variant, and read its parameters.

The joint set written in the file is replaced with MjSpec (``joints="planar"``:
slide x, slide y, hinge z; ``"free"``: a free joint), thruster limits and
first-order dynamics are set on the thruster actuators, and, when the
controller integrates ζ in continuous time, one force-free integrator actuator
per ζ component is added so MuJoCo integrates ζ with the same integrator as the
vehicle.  The hydrodynamic coefficients are read from the model's
``marine_pbc_*`` ``<custom><numeric>`` fields, the rigid body from the compiled
body, the allocation matrix from the thruster sites.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from marine_pbc.errors import ModelError
from marine_pbc.physics.hydrodynamics import parse_quadratic_damping, rigid_body_mass
from marine_pbc.physics.joints import JOINT_SETS, FreeJoints, PlanarJoints
from marine_pbc.physics.vehicle import Plant, VehicleParams
from marine_pbc.sim.mujoco.callbacks import callback_lifted

VEHICLE_BODY = "vehicle"
"""Name of the vehicle body in every model."""

THRUSTER_PREFIX = "thruster_"
"""Actuators (and their sites) whose names start with this are thrusters."""

INTEGRATOR_PREFIX = "marine_pbc_zeta_"
"""Names of the added integrator actuators that carry ζ."""

NUMERIC = {
    "added_mass": "marine_pbc_added_mass",
    "damping_linear": "marine_pbc_damping_linear",
    "damping_quadratic": "marine_pbc_damping_quadratic",
    "buoyancy": "marine_pbc_buoyancy",
    "center_of_buoyancy": "marine_pbc_center_of_buoyancy",
}
"""The MJCF ``<custom><numeric>`` fields holding the hydrodynamic coefficients."""

GRAVITY_TOL = 1e-9
"""Gravity must be (0, 0, +g) to this tolerance: the world frame is NED."""


@dataclass(frozen=True)
class CompiledVehicle:
    """A compiled model with everything the simulator needs to know about it.

    Attributes
    ----------
    model : the compiled ``mujoco.MjModel``.
    joints : :class:`~marine_pbc.physics.joints.PlanarJoints` or
        :class:`~marine_pbc.physics.joints.FreeJoints`.
    params : 6-DOF vehicle coefficients.
    plant : the model restricted to the simulated DOFs (the controller's design model).
    B6 : (6, m) body-frame thrust allocation matrix τ = B6 u.
    thruster_ids : (m,) actuator ids of the thrusters.
    integrator_ids : (k,) actuator ids of the ζ integrators (empty if none).
    thruster_positions, thruster_directions : (m, 3) site positions and unit thrust axes (body).
    half_extents : (3,) half sizes of the hull box (for drawing).
    path : the MJCF file.
    """

    model: mujoco.MjModel
    joints: type[PlanarJoints] | type[FreeJoints]
    params: VehicleParams
    plant: Plant
    B6: np.ndarray
    thruster_ids: np.ndarray
    integrator_ids: np.ndarray
    thruster_positions: np.ndarray
    thruster_directions: np.ndarray
    half_extents: np.ndarray
    path: Path

    @property
    def n(self) -> int:
        """Number of controlled DOFs: 3 (planar) or 6 (free)."""
        return self.plant.n

    @property
    def m(self) -> int:
        """Number of thrusters."""
        return len(self.thruster_ids)

    @property
    def B(self) -> np.ndarray:
        """(n, m) allocation matrix restricted to the simulated DOFs (3×4 planar)."""
        return self.B6[list(self.joints.dofs), :]


def load_vehicle(
    path: str | Path,
    joints: str = "planar",
    *,
    thruster_limits: tuple[float, float] | None | str = "model",
    thruster_time_constant: float | None = None,
    n_integrators: int = 0,
    integrator: str | None = None,
    timestep: float | None = None,
) -> CompiledVehicle:
    """Compile a vehicle model in one of its joint variants.

    Parameters
    ----------
    path : MJCF file with a body named ``vehicle`` and ``thruster_*`` motor actuators on sites.
    joints : ``"planar"`` (slide x, slide y, hinge z) or ``"free"``.
    thruster_limits : ``"model"`` keeps the file's ctrlrange; ``None`` makes thrusters ideal
        (unlimited); ``(lo, hi)`` sets the force limits [N].
    thruster_time_constant : first-order thruster lag [s] (``dyntype="filter"``, exact under
        RK4), or ``None`` for none.
    n_integrators : number of force-free integrator actuators to add (ζ states).
    integrator : ``"RK4"`` or ``"Euler"`` to override the file's integrator.
    timestep : override the file's timestep [s].

    Raises
    ------
    ModelError
        If the file is missing or invalid, lacks the hydrodynamic fields, or has MuJoCo-side
        terms (damping, armature, fluid forces, gravity not +z) that break the exact method.
    """
    path = Path(path)
    if joints not in JOINT_SETS:
        raise ModelError(
            f"unknown joint variant {joints!r}, expected one of: {', '.join(JOINT_SETS)}"
        )
    if not path.is_file():
        raise ModelError(f"model file not found: {path}")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception as exc:  # MuJoCo raises ValueError with the parser message
        raise ModelError(f"{path}: cannot parse MJCF: {_one_line(exc)}") from exc

    body = spec.body(VEHICLE_BODY)
    if body is None:
        raise ModelError(f"{path}: no body named {VEHICLE_BODY!r}")
    for joint in list(body.joints):
        spec.delete(joint)
    if joints == "planar":
        body.add_joint(name="vehicle_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
        body.add_joint(name="vehicle_y", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 1, 0])
        body.add_joint(name="vehicle_yaw", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
        first_joint = "vehicle_x"
    else:
        body.add_freejoint(name="vehicle_root")
        first_joint = "vehicle_root"

    thrusters = [a for a in spec.actuators if a.name.startswith(THRUSTER_PREFIX)]
    if not thrusters:
        raise ModelError(f"{path}: no actuators named {THRUSTER_PREFIX}*")
    for act in thrusters:
        if thruster_limits is None:
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        elif thruster_limits != "model":
            lo, hi = thruster_limits
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.ctrlrange = [lo, hi]
        if thruster_time_constant is not None:
            act.dyntype = mujoco.mjtDyn.mjDYN_FILTER
            act.dynprm[0] = thruster_time_constant
    for i in range(n_integrators):
        act = spec.add_actuator(
            name=f"{INTEGRATOR_PREFIX}{i + 1}",
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            target=first_joint,
            dyntype=mujoco.mjtDyn.mjDYN_INTEGRATOR,
            gainprm=[0.0] * 10,
            biasprm=[0.0] * 10,
        )
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.actlimited = mujoco.mjtLimited.mjLIMITED_FALSE
    if integrator is not None:
        choices = {"RK4": mujoco.mjtIntegrator.mjINT_RK4, "Euler": mujoco.mjtIntegrator.mjINT_EULER}
        if integrator not in choices:
            raise ModelError(f"unknown integrator {integrator!r}, expected one of: RK4, Euler")
        spec.option.integrator = choices[integrator]
    if timestep is not None:
        spec.option.timestep = timestep

    # no callback (e.g. of a running simulation in this process) during the compile
    try:
        with callback_lifted():
            model = spec.compile()
    except Exception as exc:
        raise ModelError(f"{path}: cannot compile: {_one_line(exc)}") from exc
    return _describe(model, JOINT_SETS[joints], path)


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _numeric(model: mujoco.MjModel, key: str, size: int | None, path: Path) -> np.ndarray:
    name = NUMERIC[key]
    nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if nid < 0:
        raise ModelError(f"{path}: missing <custom><numeric name={name!r}>")
    adr, n = model.numeric_adr[nid], model.numeric_size[nid]
    data = np.array(model.numeric_data[adr : adr + n], dtype=float)
    if size is not None and data.size != size:
        raise ModelError(f"{path}: numeric {name!r} has {data.size} values, expected {size}")
    if not np.all(np.isfinite(data)):
        raise ModelError(f"{path}: numeric {name!r} has non-finite values")
    return data


def _describe(model: mujoco.MjModel, joints: type, path: Path) -> CompiledVehicle:
    gravity = np.array(model.opt.gravity)
    g = float(np.linalg.norm(gravity))
    if abs(gravity[0]) > GRAVITY_TOL or abs(gravity[1]) > GRAVITY_TOL or gravity[2] <= 0:
        raise ModelError(f"{path}: gravity must point along +z (NED world frame), got {gravity}")
    if model.opt.density != 0 or model.opt.viscosity != 0:
        raise ModelError(f"{path}: MuJoCo fluid forces must be off (density = viscosity = 0)")
    if np.any(model.dof_damping != 0) or np.any(model.dof_armature != 0):
        raise ModelError(
            f"{path}: joint damping/armature must be zero (the exact added-mass "
            "method applies all hydrodynamics itself)"
        )
    if model.nv != joints.nv:
        raise ModelError(f"{path}: expected only the vehicle's joints, found nv = {model.nv}")
    exact = (mujoco.mjtIntegrator.mjINT_RK4, mujoco.mjtIntegrator.mjINT_EULER)
    if model.opt.integrator not in exact:
        raise ModelError(f"{path}: the integrator must be RK4 or Euler (the exact added-mass "
                         "method does not hold for implicit integrators)")

    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, VEHICLE_BODY)
    if model.nbody != 2:
        raise ModelError(f"{path}: the vehicle must be a single rigid body (found "
                         f"{model.nbody - 1} bodies besides the world)")
    mass = float(model.body_mass[bid])
    r_g = np.array(model.body_ipos[bid])
    # Inertia about the CG in the principal frame body_iquat, moved to the body origin.
    Rq = np.zeros(9)
    mujoco.mju_quat2Mat(Rq, model.body_iquat[bid])
    Rq = Rq.reshape(3, 3)
    I_g = Rq @ np.diag(model.body_inertia[bid]) @ Rq.T
    I_o = I_g + mass * (r_g @ r_g * np.eye(3) - np.outer(r_g, r_g))  # parallel axis theorem
    try:
        params = VehicleParams(
            M_RB=rigid_body_mass(mass, r_g, I_o),
            M_A=_numeric(model, "added_mass", 36, path).reshape(6, 6),
            D_lin=_numeric(model, "damping_linear", 36, path).reshape(6, 6),
            D_quad=parse_quadratic_damping(_numeric(model, "damping_quadratic", None, path)),
            W=mass * g,
            B=float(_numeric(model, "buoyancy", 1, path)[0]),
            r_g=r_g,
            r_b=_numeric(model, "center_of_buoyancy", 3, path),
        )
    except ValueError as exc:
        raise ModelError(f"{path}: {exc}") from exc

    names = [model.actuator(i).name for i in range(model.nu)]
    thr = np.array([i for i, n in enumerate(names) if n.startswith(THRUSTER_PREFIX)], dtype=int)
    integ = np.array([i for i, n in enumerate(names) if n.startswith(INTEGRATOR_PREFIX)], dtype=int)
    positions, directions, B6 = [], [], []
    for a in thr:
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_SITE:
            raise ModelError(f"{path}: thruster {names[a]!r} must act on a site")
        sid = model.actuator_trnid[a, 0]
        if model.site_bodyid[sid] != bid:
            raise ModelError(f"{path}: thruster site of {names[a]!r} is not on the vehicle body")
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, model.site_quat[sid])
        R = R.reshape(3, 3)
        gear = model.actuator_gear[a]
        force = R @ gear[:3]  # body-frame force per unit ctrl
        torque = np.cross(model.site_pos[sid], force) + R @ gear[3:]
        positions.append(np.array(model.site_pos[sid]))
        directions.append(force / max(np.linalg.norm(force), 1e-300))
        B6.append(np.concatenate([force, torque]))

    gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "hull")
    half = np.array(model.geom_size[gid]) if gid >= 0 else np.array([0.5, 0.35, 0.25])
    return CompiledVehicle(
        model=model,
        joints=joints,
        params=params,
        plant=Plant(params, joints.dofs),
        B6=np.array(B6).T,
        thruster_ids=thr,
        integrator_ids=integ,
        thruster_positions=np.array(positions),
        thruster_directions=np.array(directions),
        half_extents=half,
        path=path,
    )
