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
``zeta/<1..n>``             the controller's integrator state (IDA-PBC's ζ; a
                            baseline's ∫η̃ dt)
``Hd``                      the controller's energy function (IDA-PBC's H_d (42),
                            backstepping's V; NaN for PID)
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
``plots/xy/...``            the same paths in the x–y plane for the 2D top
                            view (``path``, ``reference``, ``vehicle``,
                            ``target``), stored as (east, −north) so that the
                            view is north up, east right (rerun's 2D y is down)
``plots/xy/frame/...``      the top view's ``grid``, ``ticks`` (``N 2 m``, ...),
                            ``compass`` and ``legend`` (static)
``plots/deg/...``           plot-only copies in degrees: ``pose|reference|error/
                            <angle>`` [deg], ``velocity/<p|q|r>`` [deg/s]
``info/scenario``           scenario text (static text document)
``info/meta``               ``record.meta`` as JSON (static text document)
``info/version``            ``marine_pbc.__version__`` (static text document)
``info/end``                ``rows: N``, written last (static text document):
                            a file without it was cut short
==========================  ==================================================

Several runs in one file (``marine-pbc compare --out``):
:func:`write_compare_recording` writes each run with this layout under its own prefix
``runs/<scenario>/<controller>`` with a blueprint overlaying them, and
:func:`read_compare_recording` reads them back (:mod:`marine_pbc.io.recording.multi`);
:func:`blueprint_views` lists the views a file's blueprint holds.

Every temporal series is indexed by the duration timeline ``sim_time``. It is
streamed in chunks of ``CHUNK_ROWS`` rows (one chunk per entity and slice of
rows, one slice in flight at a time), so writing needs a bounded amount of
memory beyond the record; the path strips are static data.

The recording's name (rerun's recording properties) is the scenario's name
(``record.meta["scenario"]``), not the file's. Determinism: the same arguments give a
byte-identical file, under any file name. Wall-clock log time
and log ticks are disabled; the recording id is a ``uuid5`` of the application
id, the scenario text and the metadata; row and chunk ids are a counter, not
rerun's clock-based ids; the blueprint is canonical; and no footer is written by
default (its manifest is in hash-map order; ``write_recording(..., footer=True)``
adds it, identical only up to it). See :mod:`marine_pbc.io.recording.rrdfile`.
"""

from __future__ import annotations

from marine_pbc.io.recording.blueprint import default_blueprint
from marine_pbc.io.recording.layout import (
    META_ENTITY,
    RECORDING_NAMESPACE,
    SCENARIO_ENTITY,
    TIME_ENTITY,
    TIMELINE,
    VERSION_ENTITY,
    Recording,
    VehicleGeometry,
    series_layout,
)
from marine_pbc.io.recording.multi import CompareRun, run_prefixes, write_compare_recording
from marine_pbc.io.recording.reader import (
    as_run_record,
    blueprint_views,
    read_compare_recording,
    read_recording,
    record_from_recording,
)
from marine_pbc.io.recording.writer import meta_json, write_recording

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
    "as_run_record",
    "blueprint_views",
    "CompareRun",
    "run_prefixes",
    "write_compare_recording",
    "read_compare_recording",
]
