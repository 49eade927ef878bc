"""A Ctrl-C at a given point of ``rig sweep``, raised where Python runs it inside a weakref callback (its
interrupter then prints "Exception ignored ... KeyboardInterrupt" and drops it): the sweep still ends in
one line and exit 130 and writes no table it was not asked to finish. Before, the Ctrl-C was dropped and
the study ran on to exit 0 (at the scatter of the shared context and at the table's write: checked on the
old code); the points are Dask's real calls, wrapped, in a child process with Python's own SIGINT handler."""

from __future__ import annotations

import subprocess
import sys

import pytest

from sas_rig.rig.emulator.launch import default_sigint

pytest.importorskip("distributed")

SPEC = """
[study]
seed = 3
settle_s = 0.5
rows_per_task = 2

[plant]
model = "bouc-wen"

[excitation]
torque = ["sine:2,1.66"]
durations_s = [10.0]

[[law]]
spec = "damping:{gain}"
gains = [1, 2, 3, 4]
"""

#: The child: the sweep's own main, with one Dask or table call wrapped to send SIGINT from a weakref
#: callback the first time it is called (the workers it spawns import this file too: hence the guard).
CHILD = '''
import signal, sys, weakref
import distributed
import sas_rig.rig.sweep.table as table
from sas_rig.rig.cli import main

POINT = sys.argv[1]
fired = []


def wrap(owner, name, point):
    original = getattr(owner, name)

    def wrapped(*args, **kwargs):
        if point == POINT and not fired:
            fired.append(1)

            class Thing:
                pass
            thing = Thing()
            ref = weakref.ref(thing, lambda _: signal.raise_signal(signal.SIGINT))
            del thing
        return original(*args, **kwargs)
    setattr(owner, name, wrapped)


wrap(distributed.Client, "scatter", "scatter")
wrap(distributed.as_completed, "next_batch", "tasks")
wrap(table, "write_table", "write")

if __name__ == "__main__":
    code = main(["sweep", sys.argv[2], "-o", sys.argv[3], "--no-plot", *sys.argv[4:]])
    print("fired" if fired else "not fired", code)
'''


@pytest.mark.slow
@pytest.mark.parametrize("point, extra", [("scatter", []), ("tasks", []), ("write", []), ("write", ["--serial"])])
def test_a_ctrl_c_python_would_drop_still_ends_the_sweep(tmp_path, point, extra):
    (tmp_path / "spec.toml").write_text(SPEC)
    (tmp_path / "child.py").write_text(CHILD)
    out = tmp_path / "table.csv"
    done = subprocess.run([sys.executable, str(tmp_path / "child.py"), point, str(tmp_path / "spec.toml"), str(out),
                           *extra], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          preexec_fn=default_sigint)
    assert done.stdout.strip().splitlines()[-1] == "fired 130", done.stdout + done.stderr
    assert done.stderr.strip().splitlines() == ["rig sweep: interrupted"], done.stderr
    if point != "write":  # interrupted before its table: none is written
        assert not out.exists()
