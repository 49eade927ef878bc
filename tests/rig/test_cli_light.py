"""``rig --help`` and every ``rig CMD --help`` load none of the heavy libraries: help must be instant, and
a broken driver or numerical stack must not stop a user from reading how to call a command."""

from __future__ import annotations

import json
import subprocess
import sys

from sas_rig.rig.cli import COMMANDS

HEAVY = ("numba", "scipy", "can", "cantools", "serial", "rerun", "matplotlib", "dask", "distributed", "mcap",
         "pyarrow")

# One fresh interpreter asks for every help in turn and records, after each, which heavy modules are loaded.
PROBE = """
import io, json, sys
from contextlib import redirect_stdout
from sas_rig.rig.cli import main
heavy = set(sys.argv[1].split(","))
report = []
for argv in json.loads(sys.argv[2]):
    with redirect_stdout(io.StringIO()) as out:
        code = main(argv)
    report.append({"argv": argv, "code": code, "help": out.getvalue()[:40],
                   "loaded": sorted({m.split(".")[0] for m in sys.modules} & heavy)})
print(json.dumps(report))
"""


def test_help_of_every_command_loads_no_heavy_library():
    helps = [["--help"]] + [[name, "--help"] for name in COMMANDS]
    proc = subprocess.run([sys.executable, "-c", PROBE, ",".join(HEAVY), json.dumps(helps)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert [r["argv"] for r in report] == helps
    for r in report:
        assert r["code"] == 0 and r["help"].startswith("usage: rig"), r
        assert r["loaded"] == [], f"rig {' '.join(r['argv'])} imported {r['loaded']}"


def test_one_spelling_per_meaning_old_flags_are_refused_with_the_new_one(capsys):
    from sas_rig.rig.cli import main

    cases = [(["simulate", "--params", "bouc-wen", "--input", "x.csv", "-o", "y.csv"], "--params is now --plant"),
             (["diagnose", "x.csv", "--params", "dahl"], "--params is now --plant"),
             (["fit", "x.csv", "--start", "dahl"], "--start is now --plant"),
             (["plot", "a.mcap", "--params", "dahl"], "--params is now --plant"),
             (["replay", "a.mcap", "--params", "dahl"], "--params is now --plant"),
             (["replay", "a.mcap", "--save", "x.rrd"], "--save is now -o (an output file is -o in every command)"),
             (["plot", "a.mcap", "-o", "figs"], "-o is now --out-dir (-o names an output file"),
             (["experiment", "drop", "-o", "figs"], "-o is now --out-dir (-o names an output file")]
    for argv, message in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1, (argv, err)
