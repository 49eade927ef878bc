"""Raw tables from files: named numeric columns, nothing assumed about their meaning.

Text tables (CSV with comma, semicolon or tab, or whitespace-separated; a header line or none; ``#`` and
``%`` comment lines) and MATLAB .mat files. Every problem is one :class:`InputDataError` naming the file,
the column and the row (data rows count from 1; the line number in the file is given too).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from models.errors import InputDataError

#: A number is never longer than this; a longer field is a broken file, not a value.
MAX_FIELD_CHARS = 64
TEXT_SUFFIXES = (".csv", ".txt", ".dat", ".tsv")


@dataclass(frozen=True)
class Table:
    """Columns by name (a file without a header names them "1", "2", ... from the left)."""

    path: Path
    columns: dict[str, np.ndarray]
    has_header: bool

    @property
    def n_rows(self) -> int:
        return max((c.size for c in self.columns.values()), default=0)


def read_table(path: Path) -> Table:
    """Read a text table or a .mat file; refuses anything else with the reason."""
    path = Path(path)
    if not path.is_file():
        raise InputDataError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix == ".mat":
        return _read_mat(path)
    if suffix in TEXT_SUFFIXES:
        return _read_text(path)
    raise InputDataError(f"{path}: unknown format {suffix or '(no suffix)'!r}; expected .mcap, .mat or a text "
                         f"table ({', '.join(TEXT_SUFFIXES)})")


def _decode(path: Path) -> str:
    raw = path.read_bytes()
    if not raw.strip():
        raise InputDataError(f"{path}: empty file")
    if b"\x00" in raw[:4096]:
        raise InputDataError(f"{path}: binary data, not a text table")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputDataError(f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); "
                             f"save the table as UTF-8") from None


def _delimiter(line: str) -> str | None:
    for d in (",", ";", "\t"):
        if d in line:
            return d
    return None  # whitespace


def _split(line: str, delim: str | None) -> list[str]:
    fields = line.split(delim) if delim else line.split()
    return [f.strip().strip('"').strip("'").strip() for f in fields]


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _read_text(path: Path) -> Table:
    text = _decode(path)
    lines = [(no, line) for no, line in enumerate(text.splitlines(), start=1)
             if line.strip() and not line.lstrip().startswith(("#", "%"))]
    if not lines:
        raise InputDataError(f"{path}: no data (only comments or blank lines)")
    delim = _delimiter(lines[0][1])
    first = _split(lines[0][1], delim)
    for f in first:
        if len(f) > MAX_FIELD_CHARS:
            raise InputDataError(f"{path}: line {lines[0][0]}: a field of {len(f)} characters; not a column name "
                                 f"or a number")
    has_header = not all(_is_number(f) for f in first)
    if has_header:
        names = first
        body = lines[1:]
        empty = [k + 1 for k, n in enumerate(names) if not n]
        if empty:
            raise InputDataError(f"{path}: header line {lines[0][0]}: column {empty[0]} has no name")
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise InputDataError(f"{path}: header line {lines[0][0]}: column name {dup[0]!r} appears twice")
        if not body:
            raise InputDataError(f"{path}: a header ({', '.join(names)}) and no data rows")
    else:
        names = [str(k + 1) for k in range(len(first))]
        body = lines
    values = np.empty((len(body), len(names)))
    for r, (line_no, line) in enumerate(body, start=1):
        fields = _split(line, delim)
        if len(fields) != len(names):
            raise InputDataError(f"{path}: row {r} (line {line_no}) has {len(fields)} fields, "
                                 f"{'the header has' if has_header else 'the first row has'} {len(names)}")
        for c, f in enumerate(fields):
            if len(f) > MAX_FIELD_CHARS:
                raise InputDataError(f"{path}: column {names[c]!r}, row {r} (line {line_no}): a field of {len(f)} "
                                     f"characters; not a number")
            try:
                v = float(f)
            except ValueError:
                what = "an empty cell" if not f else f"{f!r} is not a number"
                raise InputDataError(f"{path}: column {names[c]!r}, row {r} (line {line_no}): {what}") from None
            if not np.isfinite(v):
                raise InputDataError(f"{path}: column {names[c]!r}, row {r} (line {line_no}): {f!r} is not a "
                                     f"finite number")
            values[r - 1, c] = v
    return Table(path, {n: values[:, k].copy() for k, n in enumerate(names)}, has_header)


def _read_mat(path: Path) -> Table:
    import scipy.io

    try:
        m = scipy.io.loadmat(path)
    except NotImplementedError:
        raise InputDataError(f"{path}: a MATLAB v7.3 (HDF5) file; save it with save(..., '-v7')") from None
    except Exception as exc:  # noqa: BLE001 - scipy raises many kinds for a file that is not a .mat
        raise InputDataError(f"{path}: not a readable .mat file ({type(exc).__name__}: {exc})") from None
    cols = {}
    for k, v in m.items():
        if k.startswith("__") or not isinstance(v, np.ndarray) or v.dtype.kind not in "fiu":
            continue
        if v.ndim > 2 or (v.ndim == 2 and min(v.shape) > 1):
            continue  # a matrix is not a column; named in the error below if nothing else is left
        col = v.astype(float).ravel()
        bad = np.flatnonzero(~np.isfinite(col))
        if bad.size:
            raise InputDataError(f"{path}: variable {k!r}, row {bad[0] + 1}: not a finite number")
        cols[k] = col
    if not cols:
        names = [k for k in m if not k.startswith("__")]
        raise InputDataError(f"{path}: no numeric vector in the file (variables: {', '.join(names) or 'none'})")
    return Table(path, cols, True)
