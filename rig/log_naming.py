"""Where a run's log goes: ``<log dir>/<UTC time>_<backend>_<name>.mcap``, never an existing file."""

from __future__ import annotations

import re
from datetime import datetime, timezone
from pathlib import Path

from control.errors import ConfigError


def log_path(log_dir: Path, backend: str, name: str, when: datetime | None = None) -> Path:
    """A new log path; a suffix ``-2``, ``-3`` ... keeps two runs in the same second apart."""
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}", name):
        raise ConfigError(f"--name {name!r}: use 1 to 64 letters, digits, '_', '-' or '.'")
    when = when or datetime.now(timezone.utc)
    stamp = when.strftime("%Y%m%dT%H%M%SZ")
    log_dir = Path(log_dir)
    log_dir.mkdir(parents=True, exist_ok=True)
    path = log_dir / f"{stamp}_{backend}_{name}.mcap"
    k = 2
    while path.exists():
        path = log_dir / f"{stamp}_{backend}_{name}-{k}.mcap"
        k += 1
    return path
