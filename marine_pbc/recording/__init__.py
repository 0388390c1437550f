"""Write a run record as a rerun recording (``.rrd``) and read it back.

The file is written without a viewer (``rerun run.rrd`` opens it) and is meant
to be both a visual record and a data file: every time series is stored as
float64 ``rr.Scalars`` under an entity path that names it, so
:func:`read_recording` / :func:`record_from_recording` return the logged arrays
bit for bit.

Entity layout (``n`` = 3 or 6 DOF, ``m`` thrusters, pose names ``x, y, psi`` or
``x, y, z, phi, theta, psi``, velocity/force axis names ``u, v, r`` or
``u, v, w, p, q, r``):

==========================  ==================================================
``time/t``                  simulation time t [s] as float64 (the ``sim_time``
                            timeline is integer nanoseconds, so this series is
                            what makes ``t`` lossless)
``pose/<pose>``             η (heading continuous) [m, rad]
``reference/<pose>``        η* [m, rad]
``error/<pose>``            η̃ = η − η* [m, rad]
``velocity/<axis>``         ν [m/s, rad/s]
``tau_c/<axis>``            controller output τc [N, N m]
``disturbance/<axis>``      disturbance τd (body frame) [N, N m]
``zeta/<1..n>``             integrator state ζ
``Hd``                      closed-loop energy H_d (42)
``thrust/<1..m>``           thruster forces applied [N] (after curve, limits,
                            dead band, rate limit; the lag's input)
``command/<1..m>``          thruster commands (curve units: T200 V; ideal: N)
``saturated/<1..m>``        1.0 where a thruster command hit its limit, else 0.0
``world``                   3D scene, NED view coordinates (``FRD``: x north,
                            y east, z down)
``world/vehicle``           vehicle pose per step (``Transform3D``: translation
                            and quaternion from η), body axes
``world/vehicle/hull``      box with the hull half extents (static)
``world/vehicle/thrusters`` thruster positions and directions (static arrows,
                            body frame)
``world/path``              travelled path (static line strip)
``world/reference_path``    reference path (static line strip)
``world/target``            reference position per step (point)
``plots/xy/...``            the same paths in the x–y plane for a 2D view
                            (``path``, ``reference``, ``vehicle``, ``target``)
``info/scenario``           scenario text (static text document)
``info/meta``               ``record.meta`` as JSON (static text document)
``info/version``            ``marine_pbc.__version__`` (static text document)
==========================  ==================================================

Every temporal series is indexed by the duration timeline ``sim_time``. All of
it is sent in bulk with ``send_columns`` (one call per entity), and the path
strips are logged once as static data.

Determinism: wall-clock log time and log ticks are disabled and the recording
id is a ``uuid5`` of the application id, the scenario text and the metadata, so
the same record gives the same recording id and identical series. The files are
not byte-identical: rerun gives every row and chunk a time-based id (TUID) when
it is logged, and the blueprint store gets a fresh random id.
"""

from __future__ import annotations

from marine_pbc.recording.layout import (
    META_ENTITY,
    RECORDING_NAMESPACE,
    SCENARIO_ENTITY,
    TIME_ENTITY,
    TIMELINE,
    VERSION_ENTITY,
    Recording,
    VehicleGeometry,
    default_blueprint,
    series_layout,
)
from marine_pbc.recording.reader import (
    read_recording,
    record_from_recording,
)
from marine_pbc.recording.writer import (
    meta_json,
    write_recording,
)

__all__ = [
    "TIMELINE",
    "TIME_ENTITY",
    "SCENARIO_ENTITY",
    "META_ENTITY",
    "VERSION_ENTITY",
    "RECORDING_NAMESPACE",
    "VehicleGeometry",
    "Recording",
    "series_layout",
    "default_blueprint",
    "meta_json",
    "write_recording",
    "read_recording",
    "record_from_recording",
]
