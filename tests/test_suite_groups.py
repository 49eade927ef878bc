"""The suite's one rule for running in parallel: timing-dependent modules are listed (tests/conftest.py, marker
wallclock) and run one after another in a step of their own; the list names only modules that exist, and a module
that drives the wall clock, QEMU or a real-time emulator is on it."""

from __future__ import annotations

import re
from pathlib import Path

from conftest import EVERY_CORE_MODULES, WALL_CLOCK_MODULES

ROOT = Path(__file__).resolve().parents[1]
#: What makes a module's checks depend on the machine's timing.
WALL_CLOCK_SIGNS = re.compile(r'"--clock", "wall"|WallClock\(|qemu_board|EmulatorProcess|--realtime|lockstep=False|'
                              r'signal\.SIG(INT|TERM), signal\.SIG(INT|TERM)|os\.killpg')


def test_every_listed_module_exists():
    missing = sorted(m for m in WALL_CLOCK_MODULES if not (ROOT / m).is_file())
    assert not missing, f"listed in WALL_CLOCK_MODULES but not found: {missing}"


def test_every_module_that_tests_the_parallel_paths_exists_and_keeps_every_core():
    missing = sorted(m for m in EVERY_CORE_MODULES if not (ROOT / m).is_file())
    assert not missing, f"listed in EVERY_CORE_MODULES but not found: {missing}"
    # a module that checks a map against "every core" must be on the list, or under xdist it sees one
    unlisted = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "tests").rglob("test_*.py")
                      if re.search(r"default_workers\(\)|kernel_on_threads\(", p.read_text())
                      and p.relative_to(ROOT).as_posix() not in EVERY_CORE_MODULES)
    assert not unlisted, f"modules that test the parallel paths missing from EVERY_CORE_MODULES: {unlisted}"


def test_every_module_that_drives_the_wall_clock_is_listed():
    unlisted = []
    for path in sorted((ROOT / "tests").rglob("test_*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel not in WALL_CLOCK_MODULES and rel != "tests/test_suite_groups.py" and WALL_CLOCK_SIGNS.search(path.read_text()):
            unlisted.append(rel)
    assert not unlisted, f"timing-dependent modules missing from WALL_CLOCK_MODULES in tests/conftest.py: {unlisted}"
