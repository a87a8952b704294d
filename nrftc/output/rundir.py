"""The run directory: its creation (a fresh folder, or a previous run's replaced), the free-space check, and
the one writer of its files: :func:`write_text` for a text file, :func:`writing` around any other writer (a
log, a figure, a table). Both announce the file to the run's manifest first (when there is one) and turn an
OS error into an :class:`~nrftc.core.exceptions.OutputError` naming the file (exit 1: the files written
before it stay); :func:`write_text` writes atomically (a reader never sees half a file). Used by
``nrftc run``, ``nrftc hw run``, ``nrftc sweep``, ``nrftc tune`` and the scorecard.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ..core.exceptions import NrftcError, OutputError, PlaybackError, RemedyError
from ..core.io import atomic_write_text, free_disk_bytes, os_cause
from .manifest import MANIFEST, RunManifest, read_manifest, remove_previous_run

__all__ = ["RunDirExists", "check_output_space", "make_run_dir", "path_exists", "save_log", "write_text", "writing"]


class RunDirExists(RemedyError, FileExistsError):
    """The run directory exists and is not empty (pass force=True / --force to reuse it).

    The message names the library's keywords (``force=True``, ``out_dir``) raised from
    :func:`run_experiment`; the command prints its options (``--force``, ``--out``): ``cli_message``.
    """


def make_run_dir(name: str, out_dir: str | os.PathLike | None, base: str, force: bool) -> Path:
    """Create the run directory (``out_dir``, or ``<base>/<name>-<timestamp>``).

    With ``force``, a non-empty directory is reused only if it holds a previous run's manifest
    (``run.json``): the files that manifest lists are removed first, and nothing else.

    Raises:
        RunDirExists: it exists, is not empty and ``force`` is false, or it holds no manifest.
        OutputError: the folder cannot be created (a file in the way, read-only, a name too long).
        IncompleteRunError: another live nrftc process is writing the previous run there.
    """
    if out_dir is None:
        stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        run = Path(base) / f"{name}-{stamp}"
        i = 1
        while _non_empty(run) and not force:
            run = Path(base) / f"{name}-{stamp}-{i}"
            i += 1
    else:
        run = Path(out_dir)
    try:
        return _prepare_run_dir(run, force)
    except OSError as err:
        if isinstance(err, NrftcError):  # RunDirExists, OutputError: already ours
            raise
        raise OutputError(run, os_cause(err)) from err


def _prepare_run_dir(run: Path, force: bool) -> Path:
    if run.exists() or run.is_symlink():
        if not run.is_dir():
            raise RunDirExists(f"{run}: exists and is not a folder", "choose another out_dir", "choose another --out")
        if _non_empty(run):
            if not force:
                raise RunDirExists(
                    f"{run}: run directory exists and is not empty",
                    "pass force=True to replace the previous run in it, or another out_dir",
                    "use --force to overwrite or --out",
                )
            if read_manifest(run) is None:
                raise RunDirExists(
                    f"{run}: not empty and holds no {MANIFEST}: not an nrftc run directory",
                    "force=True replaces only a previous nrftc run, choose another out_dir",
                    "--force replaces only a previous nrftc run, choose another --out",
                )
            remove_previous_run(run)
    run.mkdir(parents=True, exist_ok=True)
    return run


def path_exists(path: Path) -> bool:
    """``path.exists()``, False where the OS cannot tell (a name too long, a symlink loop)."""
    try:
        return path.exists()
    except OSError:  # a name too long, a loop: make_run_dir reports it
        return False


def _non_empty(path: Path) -> bool:
    return path.is_dir() and any(path.iterdir())


def check_output_space(run_dir: Path, needed: int) -> None:
    """Refuse a run whose files would not fit in the free space of ``run_dir``'s filesystem.

    Raises:
        OutputError: (exit code 2) less free space than ``needed`` [bytes].
    """
    free = free_disk_bytes(run_dir)
    if free is not None and free < needed:
        raise OutputError(
            run_dir, f"about {_mib(needed)} needed, {_mib(free)} free (No space left on device): free some or use --out"
        )


def _mib(n: int) -> str:
    return f"{n / (1 << 20):.1f} MiB"


def save_log(log: Any, run_dir: Path, name: str, manifest: RunManifest) -> Path:
    """Write one controller's log as ``<run_dir>/<name>.npz`` (announced to the manifest first), then record the
    controller as done with the log's status; returns the file's path."""
    path = run_dir / f"{name}.npz"
    with writing(path, manifest):
        log.save(path)
    manifest.controller_done(name, log.status)
    return path


@contextlib.contextmanager
def writing(
    path: Path, manifest: RunManifest | None = None, record: bool = True, during_run: bool = True
) -> Iterator[None]:
    """Record ``path`` in the manifest (if there is one and ``record``), then write; an OS error becomes an
    OutputError naming ``path`` (exit 1 ``during_run``, else 2: nothing ran yet)."""
    if record and manifest is not None:
        manifest.will_write(path)
    try:
        yield
    except OSError as err:
        if isinstance(err, OutputError):
            raise
        raise OutputError(path, os_cause(err), during_run=during_run) from err
    except PlaybackError as err:
        cause = err.__cause__
        if isinstance(cause, OSError):
            raise OutputError(path, os_cause(cause), during_run=during_run) from err
        raise


def write_text(
    path: str | os.PathLike, text: str, manifest: RunManifest | None = None, during_run: bool = True
) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically, announced to ``manifest`` first (if given); the path.

    Raises:
        OutputError: the file cannot be written (read-only, full, a name too long), naming it (exit 1
            ``during_run``, else 2).
    """
    path = Path(path)
    with writing(path, manifest, during_run=during_run):
        atomic_write_text(path, text)
    return path
