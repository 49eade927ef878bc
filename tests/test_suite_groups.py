"""The suite's one rule for running in parallel: timing-dependent modules are listed (tests/conftest.py) and
run one after another in one xdist group; the list names only modules that exist, and a module that drives the
wall clock, QEMU or a real-time emulator is on it."""

from __future__ import annotations

import re
from pathlib import Path

from conftest import WALL_CLOCK_MODULES

ROOT = Path(__file__).resolve().parents[1]
#: What makes a module's checks depend on the machine's timing.
WALL_CLOCK_SIGNS = re.compile(r'"--clock", "wall"|WallClock\(|qemu_board|EmulatorProcess|--realtime|lockstep=False|'
                              r'signal\.SIG(INT|TERM), signal\.SIG(INT|TERM)|os\.killpg')


def test_every_listed_module_exists():
    missing = sorted(m for m in WALL_CLOCK_MODULES if not (ROOT / m).is_file())
    assert not missing, f"listed in WALL_CLOCK_MODULES but not found: {missing}"


def test_every_module_that_drives_the_wall_clock_is_listed():
    unlisted = []
    for path in sorted((ROOT / "tests").rglob("test_*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel not in WALL_CLOCK_MODULES and rel != "tests/test_suite_groups.py" and WALL_CLOCK_SIGNS.search(path.read_text()):
            unlisted.append(rel)
    assert not unlisted, f"timing-dependent modules missing from WALL_CLOCK_MODULES in tests/conftest.py: {unlisted}"
