"""Reading measured tests: the project's MCAP run logs, CSV files, MATLAB .mat files, and the UTFSM damper
bench files. One file is one test. Errors name the file, the column and the row.

System level (the rig): columns ``t`` [s], ``theta`` [rad], ``current`` [A] (commanded; 0 A when the
file has none, as for a torque-driven benchmark), optional ``current_meas`` and ``torque_in`` [N m],
optional ``omega`` [rad/s] (the first sample is taken at rest otherwise). Element level (a damper on a bench): ``t``, ``x``, optional ``v``, ``force``, ``current``.
Other names and units map with ``--columns theta=angle_deg:deg,current=I_mA:mA``.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np

from models.errors import InputDataError
from models.identification.data import ElementTest, SystemTest

UNITS = {"": 1.0, "s": 1.0, "ms": 1e-3, "rad": 1.0, "deg": np.pi / 180.0, "a": 1.0, "ma": 1e-3, "m": 1.0,
         "mm": 1e-3, "n": 1.0, "nm": 1.0, "kn": 1e3, "m/s": 1.0, "mm/s": 1e-3, "rad/s": 1.0, "deg/s": np.pi / 180}

SYSTEM_COLUMNS = ("t", "theta", "current", "current_meas", "torque_in", "omega")
ELEMENT_COLUMNS = ("t", "x", "v", "force", "current")


def parse_column_map(spec: str | None) -> dict[str, tuple[str, float]]:
    """``theta=angle_deg:deg,current=I:mA`` -> {"theta": ("angle_deg", pi/180), "current": ("I", 1e-3)}."""
    out: dict[str, tuple[str, float]] = {}
    if not spec:
        return out
    for item in spec.split(","):
        target, eq, source = item.partition("=")
        if not eq or not target.strip() or not source.strip():
            raise InputDataError(f"--columns item {item!r}: expected NAME=COLUMN[:UNIT]")
        col, _, unit = source.partition(":")
        if unit.lower() not in UNITS:
            raise InputDataError(f"--columns {target}: unknown unit {unit!r}; known: {', '.join(u for u in UNITS if u)}")
        out[target.strip()] = (col.strip(), UNITS[unit.lower()])
    return out


def _columns_from_csv(path: Path) -> dict[str, np.ndarray]:
    try:
        with open(path, newline="") as f:
            reader = csv.reader(f)
            header = next(reader)
            rows = list(reader)
    except StopIteration:
        raise InputDataError(f"{path}: empty file") from None
    header = [h.strip() for h in header]
    data = {h: [] for h in header}
    for r, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise InputDataError(f"{path}: row {r - 1} has {len(row)} fields, the header has {len(header)}")
        for h, v in zip(header, row):
            try:
                data[h].append(float(v))
            except ValueError:
                raise InputDataError(f"{path}: column {h!r}, row {r - 1}: {v!r} is not a number") from None
    return {h: np.array(v) for h, v in data.items()}


def _columns_from_mat(path: Path) -> dict[str, np.ndarray]:
    import scipy.io

    try:
        m = scipy.io.loadmat(path)
    except Exception as exc:  # noqa: BLE001 - scipy raises several kinds for a bad file
        raise InputDataError(f"{path}: not a readable .mat file ({exc})") from None
    return {k: np.asarray(v, dtype=float).ravel() for k, v in m.items()
            if not k.startswith("__") and isinstance(v, np.ndarray) and v.dtype.kind in "fiu"}


def _pick(path: Path, cols: dict, mapping: dict, name: str, required: bool):
    source, scale = mapping.get(name, (name, 1.0))
    if source not in cols:
        if required:
            raise InputDataError(f"{path}: missing column {source!r} (for {name}); columns are "
                                 f"{', '.join(sorted(cols))}; map another with --columns {name}=COLUMN[:UNIT]")
        return None
    return cols[source] * scale


_UTFSM = re.compile(r"(\d+(?:x\d+)?)mm(\d+(?:x\d+)?)Hz(\d+(?:x\d+)?)A\.txt$")


def _utfsm_number(s: str) -> float:
    return float(s.replace("x", "."))


def load_element_test(path: Path, mapping: dict | None = None) -> ElementTest:
    """A damper bench test: the UTFSM format (``<amp>mm<freq>Hz<current>A.txt``: t [s], x [mm],
    dx [mm/s], F [N]) or a CSV/.mat with element columns. SI units inside (m, m/s, N)."""
    path = Path(path)
    m = _UTFSM.search(path.name)
    if m and path.suffix == ".txt":
        try:
            arr = np.loadtxt(path)
        except ValueError as exc:
            raise InputDataError(f"{path}: not a whitespace-separated table of numbers ({exc})") from None
        if arr.ndim != 2 or arr.shape[1] != 4:
            raise InputDataError(f"{path}: expected 4 columns (t, x, dx, F), found {arr.shape}")
        i = _utfsm_number(m.group(3))
        return ElementTest(path.stem, arr[:, 0], arr[:, 1] * 1e-3, arr[:, 3], np.full(arr.shape[0], i),
                           v=arr[:, 2] * 1e-3)
    cols = _read_table(path)
    mapping = mapping or {}
    cur = _pick(path, cols, mapping, "current", True)
    return ElementTest(path.stem, _pick(path, cols, mapping, "t", True), _pick(path, cols, mapping, "x", True),
                       _pick(path, cols, mapping, "force", True), cur, v=_pick(path, cols, mapping, "v", False))


def _read_table(path: Path) -> dict[str, np.ndarray]:
    if not path.is_file():
        raise InputDataError(f"{path}: no such file")
    if path.suffix.lower() == ".csv":
        return _columns_from_csv(path)
    if path.suffix.lower() == ".mat":
        return _columns_from_mat(path)
    raise InputDataError(f"{path}: unknown format (expected .mcap, .csv, .mat or a UTFSM .txt)")


def load_system_test(path: Path, mapping: dict | None = None) -> SystemTest:
    """A rig test from an MCAP run log, a CSV or a .mat file."""
    path = Path(path)
    if path.suffix == ".mcap":
        return _from_log(path)
    cols = _read_table(path)
    mapping = mapping or {}
    t = _pick(path, cols, mapping, "t", True)
    omega = _pick(path, cols, mapping, "omega", False)
    theta = _pick(path, cols, mapping, "theta", True)
    current = _pick(path, cols, mapping, "current", False)
    return SystemTest(path.name, t - t[0], theta, np.zeros_like(theta) if current is None else current,
                      torque_in_nm=_pick(path, cols, mapping, "torque_in", False),
                      omega0_rad_s=float(omega[0]) if omega is not None else 0.0,
                      meta={"source": str(path)})


def _from_log(path: Path) -> SystemTest:
    from rig.recording.reader import read_log
    from rig.resimulate import torque_of

    log = read_log(path)
    if log.ticks < 10:
        raise InputDataError(f"{path}: {log.ticks} ticks; too short to fit")
    st = log.state
    t = st["t_s"] - st["t_s"][0]
    torque = torque_of(log)(t)
    meta = {"source": str(path), "log_metadata": log.metadata}
    sim = log.metadata.get("model", {}).get("sim_options")
    if sim:
        meta["sim_options"] = json.loads(sim)
    return SystemTest(path.stem, t, st["theta_rad"], np.nan_to_num(st["current_cmd_a"]),
                      torque_in_nm=torque if np.any(torque) else None, meta=meta)
