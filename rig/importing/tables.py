"""Raw tables from files: named numeric columns, nothing assumed about their meaning.

Text tables (CSV with comma, semicolon or tab, or whitespace-separated; a header line or none; ``#`` and
``%`` comment lines) and MATLAB .mat files. Every problem is one :class:`InputDataError` naming the file,
the column and the row (data rows count from 1; the line number in the file is given too).

Published files are read as they are: numbers with a decimal comma where the delimiter is a semicolon, a
tab or whitespace (the import's notes say so; a comma that could as well group thousands is refused), a
trailing delimiter (on the header, the rows or both) and unnamed columns that hold nothing are no columns, and
a column is parsed only when it is read, so a column nobody maps (a sample rate written once in row 1, a text
note) cannot refuse the file.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sas_rig.models.errors import InputDataError

#: A number is never longer than this; a longer field is a broken file, not a value.
MAX_FIELD_CHARS = 64
TEXT_SUFFIXES = (".csv", ".txt", ".dat", ".tsv")


@dataclass(frozen=True)
class Table:
    """Columns by name (a file without a header names them "1", "2", ... from the left).

    A text table's columns are parsed when first read, so a column nobody asks for (a sample rate
    written once, a comment column) cannot refuse the file.
    """

    path: Path
    columns: Mapping[str, np.ndarray]
    has_header: bool
    n_rows: int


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
    for d in (";", "\t", ","):  # beside a semicolon or a tab, a comma is a decimal comma
        if d in line:
            return d
    return None  # whitespace


def _clean(field: str) -> str:
    return field.strip().strip('"').strip("'").strip()


def _split(line: str, delim: str | None) -> list[str]:
    return line.split(delim) if delim else line.split()


def _is_number(s: str, delim: str | None = ",") -> bool:
    if "_" in s:
        return False
    try:
        float(s)
    except ValueError:
        return delim != "," and bool(_DECIMAL_COMMA.match(s))  # 0,5 where commas do not delimit
    return True


#: A number written with a decimal comma (European spreadsheets' exports), where the delimiter is not a comma;
#: a whole number (no comma at all) fits too, as a column may hold some
_DECIMAL_COMMA = re.compile(r"^[+-]?(\d+(,\d*)?|,\d+)([eE][+-]?\d+)?$")
#: What a thousands separator would make of a field: groups of three digits after a first group of 1 to 3
_THOUSANDS = re.compile(r"^[+-]?[1-9]\d{0,2}(,\d{3})+$")


def decimal_comma_values(fields: list[str]) -> np.ndarray | None:
    """A column's fields read with a decimal comma, or None when they are not all numbers that way.

    A comma that could as well group thousands (every field like 1,234 or 12,500) is not guessed: that
    column is refused with both readings named."""
    cleaned = [_clean(f) for f in fields]
    if not any("," in f for f in cleaned) or not all(_DECIMAL_COMMA.match(f) for f in cleaned):
        return None
    with_comma = [f for f in cleaned if "," in f]
    if all(_THOUSANDS.match(f) for f in with_comma):
        example = with_comma[0]
        raise ValueError(f"{example!r} could be {example.replace(',', '.')} (a decimal comma) or "
                         f"{example.replace(',', '')} (a thousands separator)")
    return np.array([f.replace(",", ".") for f in cleaned], dtype=float)


def _read_text(path: Path) -> Table:
    text = _decode(path)
    lines = text.splitlines()
    if "#" in text or "%" in text or not all(ln.strip() for ln in lines):
        kept = [(no, ln) for no, ln in enumerate(lines, start=1)
                if ln.strip() and not ln.lstrip().startswith(("#", "%"))]
        line_nos, lines = [no for no, _ in kept], [ln for _, ln in kept]
    else:
        line_nos = range(1, len(lines) + 1)  # nothing to skip: row k is line k (no list of 100k numbers)
    if not lines:
        raise InputDataError(f"{path}: no data (only comments or blank lines)")
    delim = _delimiter(lines[0])
    first = [_clean(f) for f in _split(lines[0], delim)]
    for f in first:
        if len(f) > MAX_FIELD_CHARS:
            raise InputDataError(f"{path}: line {line_nos[0]}: a field of {len(f)} characters; not a column name "
                                 f"or a number")
    while first and not first[-1]:
        first.pop()  # a trailing delimiter names no column
    if not first:
        raise InputDataError(f"{path}: line {line_nos[0]}: only delimiters, no column name or number")
    has_header = not all(_is_number(f, delim) for f in first)
    header_no = line_nos[0]
    if has_header:
        names = first
        dup = sorted({n for n in names if n and names.count(n) > 1})
        if dup:
            raise InputDataError(f"{path}: header line {line_nos[0]}: column name {dup[0]!r} appears twice")
        if len(lines) == 1:
            raise InputDataError(f"{path}: a header ({', '.join(names)}) and no data rows")
        line_nos, lines = line_nos[1:], lines[1:]
    else:
        names = [str(k + 1) for k in range(len(first))]
    columns = _TextColumns(path, names, has_header, line_nos, lines, delim)
    columns.check_shape(header_no)
    return Table(path, columns, has_header, len(lines))


class _TextColumns(Mapping):
    """A text table's named columns, each parsed to floats when first read (and then kept).

    When every row has the same number of fields (the usual file), the whole body is split once and a
    column is every w-th field; otherwise rows are split one by one.
    """

    def __init__(self, path: Path, names: list[str], has_header: bool, line_nos, lines: list[str],
                 delim: str | None):
        self.path, self.names, self.has_header, self.line_nos = path, names, has_header, line_nos
        self.delim = delim
        self.decimal_comma: list[str] = []  # the columns read with a decimal comma, for the import's notes
        self._index = {n: k for k, n in enumerate(names) if n}
        self._cache: dict[str, np.ndarray] = {}
        self._flat = None
        if delim is not None:
            self._widths = [ln.count(delim) + 1 for ln in lines]
            if min(self._widths) == max(self._widths):
                self._flat, self._stride = delim.join(lines).split(delim), self._widths[0]
        if self._flat is None:
            self._rows = [_split(ln, delim) for ln in lines]
            self._widths = [len(r) for r in self._rows]

    def _fields(self, k: int) -> list[str]:
        """Column ``k``'s raw fields (every row has one: checked before)."""
        if self._flat is not None:
            return self._flat[k::self._stride]
        return [row[k] for row in self._rows]

    def _field(self, r: int, k: int) -> str:
        """Row ``r``'s field in column ``k`` (a row with fewer fields has none: ``_fields`` is for columns
        every row has)."""
        if self._flat is not None:
            return self._flat[r * self._stride + k]
        return self._rows[r][k]

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._cache:
            self._cache[name] = self._parse(name, self._index[name])
        return self._cache[name]

    def __contains__(self, name) -> bool:
        return name in self._index

    def __iter__(self) -> Iterator[str]:
        return iter(self._index)

    def __len__(self) -> int:
        return len(self._index)

    def _width_error(self, r: int) -> InputDataError:
        return InputDataError(f"{self.path}: row {r + 1} (line {self.line_nos[r]}) has {self._widths[r]} fields, "
                              f"{'the header has' if self.has_header else 'the first row has'} {len(self.names)}")

    def _first_value(self, k: int) -> int | None:
        """The first row with a value in column ``k`` (rows too short to have one have none)."""
        if self._flat is not None:
            return next((r for r, f in enumerate(self._fields(k)) if _clean(f)), None)
        return next((r for r, row in enumerate(self._rows) if len(row) > k and _clean(row[k])), None)

    def check_shape(self, header_line: int) -> None:
        """Refuse values where no column is: beyond the last name, or under a column without one (empty
        fields there, as a trailing delimiter leaves, are no column)."""
        n = len(self.names)
        for k in range(n, max(self._widths)):
            r = self._first_value(k)
            if r is not None:
                raise self._width_error(r)
        for k in (k for k, name in enumerate(self.names) if not name):
            r = self._first_value(k)
            if r is not None:
                raise InputDataError(f"{self.path}: header line {header_line}: column {k + 1} has no name "
                                     f"(row {r + 1}, line {self.line_nos[r]}, holds {_clean(self._field(r, k))!r})")

    def _parse(self, name: str, k: int) -> np.ndarray:
        if min(self._widths) <= k:
            raise self._width_error(next(r for r, w in enumerate(self._widths) if w <= k))
        raw = self._fields(k)
        values = None
        # Python and numpy read "0_5" as 5 (digit separators); in a data file it is a broken cell
        if max(map(len, raw)) <= MAX_FIELD_CHARS and not any("_" in f for f in raw):
            try:
                values = np.array(raw, dtype=float)  # the fast path: numpy parses the whole column
            except ValueError:
                pass
        if values is None and self.delim != ",":
            try:
                values = decimal_comma_values(raw)
            except ValueError as exc:
                raise InputDataError(f"{self.path}: column {name!r}: {exc}; write the numbers with a decimal "
                                     f"point") from None
            if values is not None:
                self.decimal_comma.append(name)
        if values is None:
            values = self._parse_cells(name, raw)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            r = int(bad[0])
            raise InputDataError(f"{self.path}: column {name!r}, row {r + 1} (line {self.line_nos[r]}): "
                                 f"{_clean(raw[r])!r} is not a finite number")
        return values

    def _parse_cells(self, name: str, raw: list[str]) -> np.ndarray:
        """Cell by cell: quoted numbers, or the first cell that is not a number, named."""
        values = np.empty(len(raw))
        for r, field in enumerate(raw):
            f = _clean(field)
            where = f"{self.path}: column {name!r}, row {r + 1} (line {self.line_nos[r]})"
            if len(f) > MAX_FIELD_CHARS:
                raise InputDataError(f"{where}: a field of {len(f)} characters; not a number")
            try:
                if "_" in f:
                    raise ValueError(f)
                values[r] = float(f)
            except ValueError:
                raise InputDataError(f"{where}: {'an empty cell' if not f else f'{f!r} is not a number'}") from None
        return values


def _read_mat(path: Path) -> Table:
    from sas_rig.rig.importing.mat_files import read_mat_vectors

    vectors, names = read_mat_vectors(path)
    cols = {}
    for k, col in vectors.items():
        bad = np.flatnonzero(~np.isfinite(col))
        if bad.size:
            raise InputDataError(f"{path}: variable {k!r}, row {bad[0] + 1}: not a finite number")
        cols[k] = col
    if not cols:
        raise InputDataError(f"{path}: no numeric vector with data in the file (variables: {', '.join(names) or 'none'})")
    return Table(path, cols, True, max(c.size for c in cols.values()))
