"""Output folders written as one set, by one run at a time.

A run takes the folder's lock (:func:`locked`: a second run is told the folder is busy), builds
its files in a hidden staging folder inside it (:func:`output_set`) and, once every file is
complete, moves them into place. The staging folder is marked complete before the first move,
so a run killed during the moves is finished by the next one (:func:`recover`), and a run
killed earlier leaves the previous set untouched: the folder never holds the metrics of one
run beside the report of another.
"""

from __future__ import annotations

import contextlib
import fnmatch
import json
import os
import shutil
import tempfile
from pathlib import Path

try:  # POSIX; elsewhere runs are not locked against each other
    import fcntl
except ImportError:  # pragma: no cover (Windows)
    fcntl = None

__all__ = [
    "FolderBusy",
    "UnsafeOutput",
    "locked",
    "output_set",
    "command_output",
    "command_set",
    "check_output_folder",
    "carry_over",
    "recover",
    "LOCK_NAME",
    "STAGING_PREFIX",
    "MARKER",
]

#: The lock file of an output folder.
LOCK_NAME = ".twr-lock"
#: Prefix of the staging folders inside an output folder.
STAGING_PREFIX = ".twr-staging-"
_COMPLETE = ".complete"
_OLD = ".old-"


#: The file of an output set that names the command which wrote it (JSON).
MARKER = ".twr-output"


class FolderBusy(ValueError):
    """Another run holds the output folder's lock."""


class UnsafeOutput(ValueError):
    """An output folder that a command must not write into: the root, a source checkout, a
    folder of other files or of another command's output, or one holding symbolic links."""


def check_output_folder(
    folder: str | Path, command: str, legacy=(), owned_if: str | None = None
) -> None:
    """Refuse (:class:`UnsafeOutput`, one line naming the folder) an output folder of
    ``command`` that is the file system's root or a source checkout, that is not empty and
    not a previous output of ``command`` (its :data:`MARKER`, or with none every entry one
    of the ``legacy`` names or patterns the command writes, or a file ``owned_if`` that the
    command writes there), or that holds a symbolic link (a write through it would land
    outside the folder)."""
    folder = Path(folder)
    resolved = folder.resolve()
    if resolved == Path(resolved.anchor):
        raise UnsafeOutput(f"output folder {folder} is the root of the file system")
    if _is_checkout(resolved):
        raise UnsafeOutput(f"output folder {folder} is a source checkout; give a folder of its own")
    if not folder.is_dir():
        return  # created by the run (a file in its place is refused by the caller)
    entries = sorted(
        e.name
        for e in folder.iterdir()
        if e.name != LOCK_NAME and not e.name.startswith(STAGING_PREFIX)
    )
    if not entries:
        return
    owner = _marker(folder)
    if owner is None and owned_if is not None and (folder / owned_if).is_file():
        owner = command
    if owner is None and not (legacy and all(_matches(n, legacy) for n in entries)):
        shown = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
        raise UnsafeOutput(
            f"output folder {folder} is not empty ({shown}) and holds no output of twr "
            f"{command}; give an empty or new folder"
        )
    if owner is not None and owner != command:
        raise UnsafeOutput(
            f"output folder {folder} holds the output of twr {owner}, not of twr {command}; "
            "give another folder"
        )
    for root, dirs, files in os.walk(folder):  # does not follow links
        for name in dirs + files:
            if os.path.islink(os.path.join(root, name)):
                inside = os.path.relpath(os.path.join(root, name), folder)
                raise UnsafeOutput(
                    f"output folder {folder} holds a symbolic link {inside}: twr writes only "
                    "inside its folder; remove the link"
                )


@contextlib.contextmanager
def command_output(folder: str | Path, command: str, legacy=(), owned_if: str | None = None):
    """``with command_output(out, "simulate") as staging:`` one run of ``command`` writing
    its output set: the folder's lock, then :func:`command_set` under it."""
    with locked(folder), command_set(folder, command, legacy, owned_if) as staging:
        yield staging


@contextlib.contextmanager
def command_set(folder: str | Path, command: str, legacy=(), owned_if: str | None = None):
    """The output set of ``command`` (call it under :func:`locked`):
    :func:`check_output_folder`, then the files written into ``staging`` moved into place
    together (:func:`output_set`) with the :data:`MARKER` that names the command."""
    check_output_folder(folder, command, legacy, owned_if)
    with output_set(folder) as staging:
        (staging / MARKER).write_text(json.dumps({"command": command}) + "\n")
        yield staging


def carry_over(folder: str | Path, staging: Path, name: str, skip=()) -> None:
    """Copy the regular files of ``folder/name`` into ``staging/name`` (but those the set
    already has and the paths relative to ``folder`` in ``skip``), so that the set replacing
    that subfolder keeps what earlier runs put there (the figures of other experiments,
    files of the user's own beside an export)."""
    source = Path(folder) / name
    if not source.is_dir() or source.is_symlink():
        return
    for path in sorted(source.rglob("*")):
        inside = path.relative_to(folder).as_posix()
        if path.is_file() and not path.is_symlink() and inside not in skip:
            target = staging / name / path.relative_to(source)
            target.parent.mkdir(parents=True, exist_ok=True)
            if not target.exists():
                shutil.copy2(path, target)


def _marker(folder: Path) -> str | None:
    try:
        with open(folder / MARKER, "rb") as f:
            command = json.loads(f.read(4096).decode("utf-8")).get("command")
    except (OSError, ValueError, AttributeError):
        return None
    return command if isinstance(command, str) else None


def _matches(name: str, legacy) -> bool:
    return any(fnmatch.fnmatchcase(name, pattern) for pattern in legacy)


def _is_checkout(path: Path) -> bool:
    """A version-controlled or Python source tree, or a folder that holds this package."""
    if any((path / name).exists() for name in (".git", "pyproject.toml", "setup.py")):
        return True
    package = Path(__file__).resolve().parent
    return path == package or path in package.parents


@contextlib.contextmanager
def locked(folder: str | Path):
    """Hold the lock of ``folder`` (created if missing) for the ``with`` block; raise
    :class:`FolderBusy` at once when another process holds it. The lock goes with the
    process, so a killed run does not leave the folder locked."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / LOCK_NAME, "a") as handle:
        if fcntl is not None:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise FolderBusy(
                    f"output folder {folder} is in use by another run (it holds "
                    f"{LOCK_NAME}); wait for it to finish or give another folder"
                ) from None
        yield folder


@contextlib.contextmanager
def output_set(folder: str | Path):
    """``with output_set(out) as staging:`` write the files (and folders) of one output set
    into ``staging``; when the block ends normally they replace the entries of the same names
    in ``out`` together, and when it raises (or the process dies) ``out`` keeps its previous
    set. Call it under :func:`locked`."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    recover(folder)
    staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=folder))
    try:
        yield staging
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    _sync(staging)
    (staging / _COMPLETE).touch()
    _sync(staging)
    _roll_forward(staging, folder)


def recover(folder: str | Path) -> list[str]:
    """Finish the moves of a complete staging folder left by a killed run and delete the
    incomplete ones; returns what was done (one line per staging folder)."""
    done = []
    for staging in sorted(Path(folder).glob(STAGING_PREFIX + "*")):
        if (staging / _COMPLETE).exists():
            _roll_forward(staging, Path(folder))
            done.append(f"finished the output set of {staging.name}")
        else:
            shutil.rmtree(staging, ignore_errors=True)
            done.append(f"removed the incomplete {staging.name}")
    return done


def _roll_forward(staging: Path, folder: Path) -> None:
    """Move every entry of ``staging`` into ``folder`` (idempotent: a second call after a
    crash half-way finishes the job), then remove ``staging``."""
    for entry in sorted(staging.iterdir()):
        if entry.name == _COMPLETE or entry.name.startswith(_OLD):
            continue
        target = folder / entry.name
        if target.is_dir() and not target.is_symlink():
            old = staging / (_OLD + entry.name)
            shutil.rmtree(old, ignore_errors=True)
            os.replace(target, old)  # a folder cannot be replaced in one step
        os.replace(entry, target)
    shutil.rmtree(staging, ignore_errors=True)


def _sync(folder: Path) -> None:
    """Flush the files of ``folder`` to disk, so that "complete" means complete after a
    power cut too."""
    for path in folder.rglob("*"):
        if path.is_file():
            with open(path, "rb") as f:
                os.fsync(f.fileno())
