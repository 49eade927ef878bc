"""Output paths that never destroy anything: one rule for every file a command writes.

Every command that writes a file asks here first (:func:`check_new_file`, before any work starts) and
writes through :func:`write_new_file` (or :func:`written_new_file`) when the content is ready:

* an existing file is refused unless the user said ``--force``; with it, only a regular file is replaced,
  never a symbolic link (its target would be destroyed), a file with another hard link (another name for
  the same data, a log for instance), a device, a fifo or a folder;
* a path that is one of the command's own inputs is refused even then (compared by device and inode, so
  a link to an input counts as the input);
* the content goes to a temporary file in the target's folder and is put in place only when complete: a
  failed write (a full disk) leaves nothing behind, and a new file is linked in exclusively, so of two
  commands writing one new output one wins and the other gets exit 6 ("created meanwhile");
* a missing folder is created where the command documents it (figure folders, ``-o`` of ``fit``,
  ``simulate`` and ``sweep``) and is an error otherwise (``--view save=/nonexistent/x.rrd``).
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Callable, Iterable
from contextlib import contextmanager
from pathlib import Path

from sas_rig.rig.errors import OutputExistsError, StorageError, storage_error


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
        What the file is, for the message ("-o file").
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
        st = _check_replaceable(path, what)
        _REPLACEABLE[_key(path)] = (st.st_dev, st.st_ino)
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


#: Files the user allowed to replace (--force), by absolute path: (device, inode) when checked. A writer
#: replaces one only while it is still that file; anything else at the name was made meanwhile.
_REPLACEABLE: dict[str, tuple[int, int]] = {}


def _key(path: Path) -> str:
    return os.path.abspath(path)


def _check_replaceable(path: Path, what: str) -> os.stat_result:
    """With --force, only a plain regular file of one name may be replaced."""
    st = os.lstat(path)
    if stat.S_ISLNK(st.st_mode):
        raise OutputExistsError(f"{what} {str(path)!r} is a symbolic link (to {os.readlink(path)!r}); --force "
                                f"replaces files, never what a link points to: remove the link or give another name")
    if not stat.S_ISREG(st.st_mode):
        kind = ("a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                "a fifo" if stat.S_ISFIFO(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode) else "not a file")
        raise OutputExistsError(f"{what} {str(path)!r} is {kind}; --force replaces regular files only")
    if st.st_nlink > 1:
        raise OutputExistsError(f"{what} {str(path)!r} has {st.st_nlink - 1} other hard link(s): replacing it would "
                                f"change the data under another name; remove the other names or give another name")
    return st


@contextmanager
def written_new_file(path: Path | str, *, what: str = "output", suffix: str | None = None):
    """Write a file whole or not at all: yields a temporary path in the target's folder to write to; when the
    block ends without an error the file is put in place (a new name exclusively; an existing file only if
    :func:`check_new_file` was told ``force`` for it and it is still the file it checked), otherwise the
    temporary file is removed.

    ``suffix`` is the temporary file's suffix (default: the target's, for writers that go by it).

    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> with written_new_file(d / "a.txt") as tmp:
    ...     _ = tmp.write_text("whole")
    >>> (d / "a.txt").read_text(), sorted(p.name for p in d.iterdir())
    ('whole', ['a.txt'])
    """
    path = Path(path)
    try:
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix if suffix is None else suffix,
                                    dir=path.parent)
    except OSError as exc:
        raise storage_error(exc, f"{what} {str(path)!r}") from None
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        _put_in_place(tmp, path, what)
    except OSError as exc:
        if isinstance(exc, (OutputExistsError, StorageError)):
            raise
        raise storage_error(exc, f"{what} {str(path)!r}") from None
    finally:
        tmp.unlink(missing_ok=True)


def write_new_file(path: Path | str, write: Callable[[Path], object], *, what: str = "output",
                   suffix: str | None = None) -> Path:
    """``write(tmp_path)`` the content, then put it at ``path`` as :func:`written_new_file` does."""
    with written_new_file(path, what=what, suffix=suffix) as tmp:
        write(tmp)
    return Path(path)


def _umask() -> int:
    """The process's umask, read without changing it where Linux tells it (``/proc/self/status``)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)  # elsewhere: the only portable way, set back at once
    os.umask(mask)
    return mask


def _put_in_place(tmp: Path, path: Path, what: str) -> None:
    # mkstemp makes the file 0600 whatever the umask; an output is made as open() would make it
    os.chmod(tmp, 0o666 & ~_umask())
    with open(tmp, "rb+") as f:  # on disk before it has a name: a crash leaves the old file or the new one
        os.fsync(f.fileno())
    try:
        os.link(tmp, path)  # exclusive: fails if the name exists (another command made it meanwhile)
        return
    except FileExistsError:
        pass
    except OSError:  # a file system without hard links: claim the name exclusively, then move the file over it
        try:
            os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644))
            os.replace(tmp, path)
            return
        except FileExistsError:
            pass
    allowed = _REPLACEABLE.get(_key(path))
    st = os.lstat(path)
    if allowed is None or allowed != (st.st_dev, st.st_ino):
        raise OutputExistsError(f"{what} {str(path)!r} was created meanwhile (by another command?); nothing "
                                f"replaced") from None
    _check_replaceable(path, what)  # again: it may have become a link since the command started
    os.replace(tmp, path)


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
