"""Output paths that never destroy anything: checked before any work starts.

Every command that writes a file asks here first. An existing file is refused unless the user said
``--force``; a path that is one of the command's own inputs is refused even then (``rig replay A.mcap
--save A.mcap`` would read a log while overwriting it). A missing folder is created where the command
documents it (figure folders) and is an error otherwise (``--view save=/nonexistent/x.rrd``).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from rig.errors import OutputExistsError, StorageError, storage_error


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return a.resolve() == b.resolve()


def check_new_file(path: Path | str, *, force: bool = False, inputs: Iterable[Path | str] = (),
                   what: str = "output", create_folder: bool = False) -> Path:
    """Return ``path`` if a file may be written there; raise a one-line error otherwise.

    Parameters
    ----------
    path : Path
        The file to be written.
    force : bool
        Allow replacing an existing file (never one of ``inputs``).
    inputs : iterable of Path
        Files the command reads; writing over one of them is always refused.
    what : str
        What the file is, for the message ("--save file").
    create_folder : bool
        Create the parent folder when it is missing (else a missing folder is an error).

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> check_new_file(d / "a.rrd") == d / "a.rrd"
    True
    """
    path = Path(path)
    for src in inputs:
        if _same_file(path, Path(src)):
            raise OutputExistsError(f"{what} {str(path)!r} is also an input; an output never replaces its input")
    if path.is_dir():
        raise OutputExistsError(f"{what} {str(path)!r} is a folder; give a file name")
    if path.exists() or path.is_symlink():
        if not force:
            raise OutputExistsError(f"{what} {str(path)!r} exists; use --force to replace it")
    parent = path.parent
    if not parent.is_dir():
        if parent.exists():
            raise StorageError(f"{what} {str(path)!r}: {str(parent)!r} is not a folder")
        if not create_folder:
            raise StorageError(f"{what} {str(path)!r}: no folder {str(parent)!r}")
        make_folder(parent, what)
    elif not os.access(parent, os.W_OK):
        raise StorageError(f"cannot write {what} {str(path)!r}: permission denied")
    return path


def make_folder(folder: Path | str, what: str = "output folder", *, exists_error: type = StorageError) -> Path:
    """Create ``folder`` (and its parents) if needed; one-line errors when that is impossible (a file in the
    way raises ``exists_error``)."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise exists_error(f"{what} {str(folder)!r} exists and is not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:  # a part of the path is a file
        raise StorageError(f"{what} {str(folder)!r}: a part of the path is a file, not a folder") from None
    except OSError as exc:
        raise storage_error(exc, f"{what} {str(folder)!r}") from None
    return folder


def check_new_files(folder: Path | str, names: Iterable[str], *, force: bool = False,
                    inputs: Iterable[Path | str] = (), what: str = "output") -> list[Path]:
    """Check every file a command will write into ``folder`` before writing any (the folder is created)."""
    folder = make_folder(folder, f"{what} folder", exists_error=OutputExistsError)
    inputs = list(inputs)
    return [check_new_file(folder / n, force=force, inputs=inputs, what=what) for n in names]
