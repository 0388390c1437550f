"""Output files that never destroy data.

Three guarantees for the files ``marine-pbc run`` writes:

- **Inputs are never outputs.** :func:`run_inputs` lists every file the run reads: the
  scenario, the MJCF model, the controller's design model (``controller.model.file``), a
  Python controller's module and, recursively, what the models pull in (``<include
  file=...>``, meshes, textures, height fields, skins), found the way MuJoCo looks for them
  (``<compiler meshdir/texturedir/assetdir>``). Files are compared by identity
  (``st_dev``, ``st_ino``), so a symbolic or hard link to an input is an input too.
- **Existing files are replaced only on request.** :func:`check_output_path` refuses an
  existing output unless ``force``; it also refuses directories, devices, NUL bytes and
  names longer than the file system allows, before anything runs.
- **A link is never replaced.** An output path that is a symbolic link (or a chain of
  them) to a regular file is written *through*: :func:`output_target` gives the file the
  chain ends at, and the new content replaces that file (temporary beside it, renamed
  onto it), so the link stays a link. A dangling link, a link loop, a link to anything
  but a regular file (``/dev/stdout``, ``/dev/null``, a FIFO) and a link through
  ``/proc`` (a process's open files, the standard streams) are refused.
- **All outputs or none.** :class:`PendingOutputs` hands out temporary paths inside
  short-named temporary directories (``.mpbc-<8 hex>.tmp/``) next to each target, then
  :meth:`~PendingOutputs.commit` renames every file into place with SIGINT and SIGTERM
  blocked; if a rename fails the files already renamed are put back, so the old outputs
  are left as they were. :meth:`~PendingOutputs.discard` removes every temporary.
"""

from __future__ import annotations

import os
import secrets
import stat
import xml.etree.ElementTree as ET
from pathlib import Path

from marine_pbc.control.python_entry import entry_files
from marine_pbc.errors import OutputError, short_repr
from marine_pbc.io.signals import signals_blocked

TEMP_PREFIX = ".mpbc-"
"""Start of every temporary name (a directory, or a backup of a replaced file)."""

TEMP_SUFFIX = ".tmp"

DEFAULT_NAME_MAX = 255
"""NAME_MAX when ``os.pathconf`` cannot tell (the value of ext4, xfs, btrfs, tmpfs)."""

DEFAULT_PATH_MAX = 4096
"""PATH_MAX when ``os.pathconf`` cannot tell (Linux)."""

MAX_LINK_HOPS = 40
"""Longest chain of symbolic links followed for an output (Linux's own limit, MAXSYMLINKS)."""

MAX_INCLUDE_DEPTH = 32
"""Deepest ``<include>`` chain followed when listing a model's files."""

_FILE_ATTRIBUTES = ("file", "fileright", "fileleft", "fileup", "filedown", "filefront",
                    "fileback")
"""MJCF attributes naming a file (``texture`` has the six cube faces)."""

FileId = tuple[int, int]
"""(st_dev, st_ino) of a file: equal for every path, link or hard link to it."""


def file_id(path: str | os.PathLike[str]) -> FileId | None:
    """The identity of the file ``path`` leads to (through symlinks), or None."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    return st.st_dev, st.st_ino


# ---------------------------------------------------------------------------
# Inputs of a run
# ---------------------------------------------------------------------------


def model_files(model: Path) -> list[Path]:
    """The model file and every existing file it uses, recursively.

    A file attribute is looked up relative to the main model's directory, the
    including file's directory and the compiler's ``meshdir``/``texturedir``/
    ``assetdir``; every candidate that exists is listed (protecting one file too many
    is harmless, one too few is not). A part that cannot be parsed contributes only
    itself: the model load reports it.
    """
    root_dir = model.parent
    found: dict[FileId, Path] = {}
    dirs: list[Path] = [root_dir]

    def visit(path: Path, depth: int) -> None:
        fid = file_id(path)
        if fid is None or fid in found:
            return
        found[fid] = path
        if depth > MAX_INCLUDE_DEPTH:
            return
        try:
            tree = ET.parse(path)
        except (ET.ParseError, OSError, ValueError):
            return
        elements = list(tree.iter())
        for el in elements:
            if el.tag == "compiler":
                for attr in ("meshdir", "texturedir", "assetdir"):
                    if el.get(attr):
                        dirs.append(root_dir / el.get(attr))
        for el in elements:
            for attr in _FILE_ATTRIBUTES:
                name = el.get(attr)
                if not name:
                    continue
                for base in (root_dir, path.parent, *dirs):
                    candidate = base / name
                    if el.tag == "include":
                        visit(candidate, depth + 1)
                    elif file_id(candidate) is not None:
                        found.setdefault(file_id(candidate), candidate)  # type: ignore[arg-type]

    visit(model, 0)
    return list(found.values())


def run_inputs(scenario_path: Path | None, model_path: Path,
               design_model_path: Path | None = None, code=()) -> dict[FileId, str]:
    """Every file a run reads, by identity, with a description for messages: the scenario,
    the model, the controller's design model (``controller.model.file``), each with its
    files, and the ``code`` files (a Python controller's module, ``entry_files``)."""
    inputs: dict[FileId, str] = {}
    if scenario_path is not None and (fid := file_id(scenario_path)) is not None:
        inputs[fid] = f"the scenario file {scenario_path}"
    for what, path in (("model", model_path), ("design model", design_model_path)):
        for i, p in enumerate(model_files(Path(path)) if path is not None else []):
            if (fid := file_id(p)) is not None:
                inputs.setdefault(fid, f"the {what} file {p}" if i == 0
                                  else f"{p}, a file of the {what} {Path(path).name}")
    for p in code:
        if (fid := file_id(p)) is not None:
            inputs.setdefault(fid, f"{p}, the code of controller.entry")
    return inputs


def scenario_inputs(scenario, scenario_path: Path | None = None) -> dict[FileId, str]:
    """:func:`run_inputs` of a loaded scenario (file, model, design model, Python entry)."""
    design = scenario.controller.model
    dpath = design.path if design is not None and design.path is not None else None
    src = getattr(scenario, "source_path", None) or scenario_path
    return run_inputs(Path(src) if src is not None else None, scenario.model.path, dpath,
                      entry_files(scenario.controller))


# ---------------------------------------------------------------------------
# Checking an output path
# ---------------------------------------------------------------------------


def _pathconf(directory: Path, name: str, default: int) -> int:
    try:
        value = os.pathconf(directory, name)
    except (OSError, ValueError):
        return default
    return value if value and value > 0 else default


def _under_proc(directory: Path) -> bool:
    """Whether ``directory`` is in ``/proc``, whose links (``/proc/self/fd/1``, what
    ``/dev/stdout`` leads to) name open files and streams, not places in a directory."""
    try:
        real = os.path.realpath(directory)
    except (OSError, ValueError):
        return False
    return real == "/proc" or real.startswith("/proc/")


def output_target(path: str | os.PathLike[str], option: str | None = None) -> Path:
    """The file an output path writes to: ``path`` itself unless it is a symbolic link;
    for a link (or a chain of links), the regular file the chain ends at, which the new
    content replaces so that the link stays. :class:`OutputError` (naming ``option``,
    else the path) for a dangling link, a loop, a link through ``/proc`` or a link to
    anything but a regular file; a path that is not a link is returned unchecked.
    """
    p = Path(path)
    shown = short_repr(os.fspath(path))
    where = f"{option}: " if option else ""
    try:
        if not stat.S_ISLNK(os.lstat(p).st_mode):
            return p
    except (OSError, ValueError):
        return p  # missing (or unusable: check_output_path reports it)
    q = p
    for _ in range(MAX_LINK_HOPS):
        try:
            st = os.lstat(q)
        except FileNotFoundError:
            raise OutputError(f"{where}{shown} is a symbolic link to "
                              f"{short_repr(str(q))}, which does not exist; give the "
                              "target's path or remove the link") from None
        except (OSError, ValueError) as e:
            raise OutputError(f"{where}cannot use the symbolic link {shown} "
                              f"({getattr(e, 'strerror', None) or e})") from None
        if not stat.S_ISLNK(st.st_mode):
            break
        if _under_proc(q.parent):
            hint = "; for standard output use --csv -" if option == "--csv" else ""
            raise OutputError(f"{where}{shown} is a symbolic link to an open file or "
                              f"stream ({short_repr(str(q))}), not to a regular file; "
                              f"give a file path{hint}")
        try:
            q = Path(os.path.join(q.parent, os.readlink(q)))
        except OSError as e:
            raise OutputError(f"{where}cannot read the symbolic link {shown} "
                              f"({e.strerror})") from None
    else:
        raise OutputError(f"{where}{shown} is a loop of symbolic links (more than "
                          f"{MAX_LINK_HOPS})")
    if not stat.S_ISREG(st.st_mode):
        kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise OutputError(f"{where}{shown} is a symbolic link to {short_repr(str(q))}, "
                          f"which is {kind}; give a regular file's path")
    return q


def check_output_path(value: str, option: str, *, inputs: dict[FileId, str],
                      force: bool) -> Path:
    """``value`` as an output file path, or :class:`OutputError` naming ``option``.

    Refused: an empty path, NUL bytes, a directory path, a missing or unwritable
    directory, a file name or path longer than the file system allows (NAME_MAX,
    PATH_MAX), anything existing that is not a regular file (or a link to one), any
    input of the run (``inputs``), and an existing file unless ``force``.

    A symbolic link is checked as its target (:func:`output_target`: a dangling link
    or a link to anything but a regular file is refused; the target's directory must
    be writable); the path returned is ``value`` as given, and :class:`PendingOutputs`
    writes through it to the target.
    """
    shown = short_repr(value)
    if value == "":
        raise OutputError(f"{option}: got '', expected a file path")
    if "\0" in value:
        raise OutputError(f"{option}: got {shown}, expected a file path without NUL characters")
    try:
        os.fsencode(value)
    except UnicodeError:  # e.g. a lone surrogate from a library caller
        raise OutputError(f"{option}: got {shown}, expected a file path the file system can "
                          "encode") from None
    p = Path(value)
    if value.endswith(("/", os.sep)) or p.name in ("", ".", ".."):
        raise OutputError(f"{option}: {shown} is not a file path")
    path_max = _pathconf(Path("."), "PC_PATH_MAX", DEFAULT_PATH_MAX)
    if len(os.fsencode(os.path.abspath(value))) >= path_max:
        raise OutputError(f"{option}: the path {shown} is longer than the file system "
                          f"allows ({path_max} bytes)")
    parent = p.parent if str(p.parent) else Path(".")
    try:
        parent_ok = parent.is_dir()
    except OSError as e:  # e.g. a directory name longer than NAME_MAX
        raise OutputError(f"{option}: cannot use directory {short_repr(str(parent))} "
                          f"({e.strerror})") from None
    if not parent_ok:
        raise OutputError(f"{option}: directory {short_repr(str(parent))} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{option}: directory {short_repr(str(parent))} is not writable")
    name_max = _pathconf(parent, "PC_NAME_MAX", DEFAULT_NAME_MAX)
    name_bytes = len(os.fsencode(p.name))
    if name_bytes > name_max:
        raise OutputError(f"{option}: the file name {shown} has {name_bytes} bytes, longer "
                          f"than the file system allows ({name_max})")
    target = output_target(p, option)
    if target is not p and not os.access(target.parent, os.W_OK | os.X_OK):
        raise OutputError(f"{option}: {shown} is a symbolic link to "
                          f"{short_repr(str(target))}, whose directory is not writable")
    try:
        st = os.stat(p)
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise OutputError(f"{option}: cannot use {shown} ({e.strerror})") from None
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise OutputError(f"{option}: {shown} is a directory")
        if not stat.S_ISREG(st.st_mode):
            raise OutputError(f"{option}: {shown} exists and is not a regular file")
        what = inputs.get((st.st_dev, st.st_ino))
        if what is not None:
            raise OutputError(f"{option}: {shown} is an input of the run ({what}); "
                              "choose another output path")
    if (st is not None or os.path.lexists(p)) and not force:
        raise OutputError(f"{option}: {shown} exists; pass --force to replace it")
    return p


def same_file(a: Path, b: Path) -> bool:
    """Whether two output paths name one file (same path, or links to one file)."""
    if os.path.abspath(a) == os.path.abspath(b):
        return True
    ia, ib = file_id(a), file_id(b)
    return ia is not None and ia == ib


# ---------------------------------------------------------------------------
# All or nothing
# ---------------------------------------------------------------------------


def _fresh(directory: Path, suffix: str) -> Path:
    return directory / f"{TEMP_PREFIX}{secrets.token_hex(4)}{suffix}"


def _remove_tree(directory: Path) -> None:
    """Remove a temporary directory of ours and the files in it (no subdirectories)."""
    try:
        entries = list(directory.iterdir())
    except FileNotFoundError:
        return
    except OSError:
        entries = []
    for e in entries:
        try:
            e.unlink()
        except FileNotFoundError:
            pass
    try:
        directory.rmdir()
    except FileNotFoundError:
        pass


class PendingOutputs:
    """Temporary files for a set of outputs, committed together or not at all."""

    def __init__(self) -> None:
        self._items: list[tuple[Path, Path, Path]] = []  # (target, temp dir, temp file)

    def temp_path(self, target: Path, name: str | None = None) -> Path:
        """A path to write ``target``'s new content to, in a fresh temporary directory
        beside ``target``, named ``name`` (default: ``target``'s own name, so that a
        writer embedding the file name sees the final one).

        A ``target`` that is a symbolic link is written through: the temporary goes
        beside the file the link leads to (:func:`output_target`), which :meth:`commit`
        replaces; the link itself stays."""
        name = name or Path(target).name
        target = output_target(target)
        for _ in range(16):
            tmp_dir = _fresh(target.parent, TEMP_SUFFIX)
            try:
                os.mkdir(tmp_dir)
                break
            except FileExistsError:
                continue
            except OSError as e:
                raise OutputError(f"cannot write {short_repr(str(target))}: cannot create a "
                                  f"temporary directory beside it ({e.strerror})") from None
        else:  # pragma: no cover - 16 collisions of 32 random bits
            raise OutputError(f"cannot create a temporary directory beside {target}")
        tmp = tmp_dir / name
        self._items.append((target, tmp_dir, tmp))
        return tmp

    def commit(self) -> None:
        """Rename every temporary file onto its target, with SIGINT/SIGTERM held.

        If a rename fails, the targets already replaced get their old content back
        (kept as a hard link, or moved aside where links are not supported), so the
        old outputs stay as they were; the temporaries are removed either way.
        """
        with signals_blocked():
            done: list[tuple[Path, Path | None]] = []  # (target, its backup)
            try:
                for target, _, tmp in self._items:
                    if os.path.islink(target):  # made a link since temp_path: never replace it
                        raise OutputError(f"{short_repr(str(target))} became a symbolic "
                                          "link while the outputs were written")
                    backup = self._backup(target)
                    try:
                        os.replace(tmp, target)
                    except BaseException:
                        if backup is not None:  # a link beside it, or the moved original
                            if os.path.lexists(target):
                                backup.unlink(missing_ok=True)
                            else:
                                os.replace(backup, target)
                        raise
                    done.append((target, backup))
            except BaseException:
                for target, backup in reversed(done):
                    try:
                        if backup is not None:
                            os.replace(backup, target)
                        else:
                            target.unlink(missing_ok=True)
                    except OSError:
                        pass
                raise
            finally:
                self.discard()
            for _, backup in done:
                if backup is not None:
                    backup.unlink(missing_ok=True)

    @staticmethod
    def _backup(target: Path) -> Path | None:
        """A second name for ``target``'s old content (None if it does not exist)."""
        if not os.path.lexists(target):
            return None
        backup = _fresh(target.parent, ".old")
        try:
            os.link(target, backup, follow_symlinks=False)
        except OSError:  # no hard links here: move it aside (signals are held)
            os.replace(target, backup)
        return backup

    def discard(self) -> None:
        """Remove every temporary file and directory (idempotent)."""
        for _, tmp_dir, _ in self._items:
            _remove_tree(tmp_dir)
        self._items.clear()
