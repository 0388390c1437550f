"""Where the files that ship with the package are: MJCF models, scenarios, C source.

Every lookup of a bundled file goes through this module, which asks
:func:`importlib.resources.files` for the package that holds it; nothing is
found through paths relative to the repository.  In the repository the files
stay at the top level, beside ``marine_pbc/``; ``pyproject.toml`` maps them into
the package (``package-dir``), so an installed wheel or sdist carries them as

- ``models/*.xml``            → ``marine_pbc.models``    (:func:`models_dir`)
- ``scenarios/*.yaml``        → ``marine_pbc.scenarios`` (:func:`scenarios_dir`)
- ``scenarios/studies/*.yaml`` → ``marine_pbc.scenarios/studies`` (:func:`studies_dir`)
- ``marine_pbc/sim/native/_fastpath.c`` → ``marine_pbc.sim.native`` (:func:`fastpath_source`)

In an editable install (``pip install -e .``) setuptools' import hook resolves
``marine_pbc.models`` to the checkout's ``models/`` (hence the docstring-only
``__init__.py`` there and in ``scenarios/``: the hook maps regular packages, not
namespace ones), so the same calls return the checkout's files.  Both layouts
keep ``models/`` beside ``scenarios/``, so a bundled scenario's
``model.file: ../models/X.xml`` resolves in the checkout and when installed.

The files are only read, never written: MuJoCo reads a model (and the files it
includes) by path, so the package must be installed as files on disk (any pip
install is; a zip import is refused with :class:`ResourceError`).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from marine_pbc.errors import MarinePbcError

MODELS_PACKAGE = "marine_pbc.models"
"""Package holding the bundled MJCF models."""

SCENARIOS_PACKAGE = "marine_pbc.scenarios"
"""Package holding the bundled scenario files."""

STUDIES_SUBDIR = "studies"
"""Sub-directory of the scenarios package holding the bundled study files."""

FASTPATH_SOURCE = ("sim", "native", "_fastpath.c")
"""Path of the native fast path's C source inside ``marine_pbc`` (looked up from the
top-level package, so that finding it does not import ``marine_pbc.sim``, hence mujoco)."""


class ResourceError(MarinePbcError):
    """A bundled file cannot be found as a file on disk."""


def _directory(package: str) -> Path:
    """The directory of ``package`` on disk (resolved through importlib.resources)."""
    try:
        root = resources.files(package)
    except ModuleNotFoundError as exc:
        if exc.name is None or not (package == exc.name or package.startswith(exc.name + ".")):
            raise  # a missing dependency, not the package itself
        raise ResourceError(f"bundled package {package!r} is not installed "
                            "(reinstall marine-pbc)") from None
    if not isinstance(root, Path) or not root.is_dir():
        raise ResourceError(f"bundled package {package!r} is at {root}, expected a directory "
                            "on disk (install marine-pbc with pip, not as a zip)")
    return root


def models_dir() -> Path:
    """Directory of the bundled MJCF models (``models/`` in the repository)."""
    return _directory(MODELS_PACKAGE)


def scenarios_dir() -> Path:
    """Directory of the bundled scenario files (``scenarios/`` in the repository)."""
    return _directory(SCENARIOS_PACKAGE)


def studies_dir() -> Path:
    """Directory of the bundled study files (``scenarios/studies/``; may not exist)."""
    return scenarios_dir() / STUDIES_SUBDIR


def fastpath_source() -> Path:
    """The C source of the native fast path (``marine_pbc/sim/native/_fastpath.c``)."""
    return _directory("marine_pbc").joinpath(*FASTPATH_SOURCE)
