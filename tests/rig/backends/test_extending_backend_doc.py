"""docs/extending-backend.md's worked example is real: its toy backend module and its one registry entry,
taken from the page, give ``rig run`` a backend with its flags, help, config table and flag ownership, and
run; the page's entry point adds the same backend from another package."""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import tomllib
import types
from pathlib import Path

import numpy as np
import pytest

from sas_rig.control.errors import ConfigError
from sas_rig.rig.backends.registry import ENTRY_POINT_GROUP, REGISTRY, BackendEntry, load_registry
from sas_rig.rig.commands import run as run_cmd

DOC = Path(__file__).resolve().parents[3] / "docs" / "extending-backend.md"
MODULE = "sas_rig.rig.backends.toy"


def blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", DOC.read_text(), re.S)


def module_code() -> str:
    (code,) = [b for b in blocks("python") if b.startswith("# rig/backends/toy.py")]
    return code


def entry_expression() -> str:
    (line,) = [b for b in blocks("python") if b.lstrip().startswith("BackendEntry(")]
    return line.strip().rstrip(",")


@pytest.fixture
def toy(monkeypatch):
    """The page's module, importable under the name its entry gives, and the registry with its entry."""
    module = types.ModuleType(MODULE)
    monkeypatch.setitem(sys.modules, MODULE, module)  # before its code runs: dataclasses look it up
    exec(compile(module_code(), str(DOC), "exec"), module.__dict__)
    entry = eval(entry_expression(), {"BackendEntry": BackendEntry, "ToyOptions": module.ToyOptions})
    return REGISTRY.with_entry(entry)


def parse(registry, *argv):
    p = argparse.ArgumentParser(prog="rig run")
    run_cmd.add_arguments(p, registry)
    return p, p.parse_args(list(argv))


def test_the_entry_gives_rig_run_the_backend_its_flags_and_its_help(toy):
    p, args = parse(toy, "--backend", "toy", "--start-deg", "4")
    text = " ".join(p.format_help().split())  # argparse wraps lines where the terminal width says
    assert "toy backend options" in text and "--start-deg" in text and "--decay-per-a-s" in text
    assert "arm angle at the start [deg] (default: 3.0)" in text
    assert "toy: an arm that the coil current brings to rest" in text
    assert "[sim], [serial], [can], [toy], [emulator]" in text  # --config's tables
    req, _ = run_cmd.resolve(args, toy)
    assert req.backend == "toy" and req.options == toy["toy"].options(start_deg=4.0)
    # the built-in registry knows nothing of it
    with pytest.raises(SystemExit):
        parse(REGISTRY, "--backend", "toy")


@pytest.mark.parametrize("argv, message", [
    (["--backend", "sim", "--start-deg", "4"], "--start-deg is a toy backend option; this run uses --backend sim"),
    (["--backend", "toy", "--port", "/dev/null"], "--port is a serial backend option; this run uses --backend toy"),
    (["--backend", "toy", "--theta0-deg", "3"], "--theta0-deg sets the simulated rig; a real rig (toy, no --emulate)"),
    (["--backend", "toy", "--emulate"], "--emulate goes with --backend serial or can"),
    (["--backend", "toy", "--start-deg", "40"], "--start-deg 40.0: expected -10 to 10 deg"),
])
def test_flags_that_cannot_act_on_the_run_are_refused_naming_their_backend(toy, argv, message):
    _, args = parse(toy, *argv)
    with pytest.raises(ConfigError, match=re.escape(message)):
        run_cmd.resolve(args, toy)


def test_the_config_file_has_a_toy_table_checked_like_the_others(toy, tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text("[toy]\nstart_deg = 2.5\n")
    req, _ = run_cmd.resolve(parse(toy, "--backend", "toy", "--config", str(cfg))[1], toy)
    assert req.options.start_deg == 2.5
    cfg.write_text("[toy]\nstart = 2.5\n")
    with pytest.raises(ConfigError, match="config \\[toy\\]: unknown option 'start' for ToyOptions"):
        run_cmd.resolve(parse(toy, "--backend", "toy", "--config", str(cfg))[1], toy)
    with pytest.raises(ConfigError, match="unknown table \\[toy\\]"):  # without the entry there is no table
        run_cmd.resolve(parse(REGISTRY, "--config", str(cfg))[1], REGISTRY)


def test_a_run_on_the_toy_backend_brings_the_arm_to_rest_and_ends_at_zero_amps(toy, tmp_path):
    from sas_rig.rig.recording.reader import read_log
    from sas_rig.rig.session import run_session

    _, args = parse(toy, "--backend", "toy", "--schedule", "step:0@0,1@0.1", "--duration", "0.5", "--log-dir",
                    str(tmp_path), "--json")
    req, _ = run_cmd.resolve(args, toy)
    out = run_session(req, registry=toy)
    assert out.exit_code == 0, out.result.detail
    log = read_log(out.log)
    theta = log.state["theta_rad"][: log.ticks]
    start = math.radians(3.0)
    assert abs(theta[50] - start) < 1e-12  # no current yet: the arm stays
    # each read decays it by exp(-20 /s * period) at the current last commanded: exactly so over the rows the
    # log holds (a wall-clock run on a loaded machine may skip ticks: in one CI, 8 of the 400 at 1 A)
    cmd = log.state["current_cmd_a"][: log.ticks]
    on = int((cmd[:-1] == 1.0).sum())  # reads that followed a 1 A command
    assert theta[-1] == pytest.approx(start * math.exp(-20.0 * 1e-3 * on), rel=1e-9)
    # the step came at 0.1 s and held to the end: at least 300 of the 400 periods at 1 A (e^-6 of the start)
    t = log.state["t_s"][: log.ticks]
    assert t[np.argmax(cmd == 1.0)] == pytest.approx(0.1, abs=1.5e-3) and 300 <= on <= 400
    assert log.state["current_cmd_a"][-1] == 0.0  # the closing row: 0 A
    assert json.loads(log.metadata["backend"]["options"]) == {"start_deg": 3.0, "decay_per_a_s": 20.0}


def test_the_pages_entry_point_adds_the_backend_from_another_package(tmp_path, monkeypatch):
    (table,) = [tomllib.loads(b) for b in blocks("toml")]
    points = table["project"]["entry-points"][ENTRY_POINT_GROUP]
    (name, target), = points.items()
    package, module_name = target.split(":")[0].split(".")
    (plugin,) = [b for b in blocks("python") if "ENTRY = BackendEntry(" in b]
    (tmp_path / package).mkdir()
    (tmp_path / package / "__init__.py").write_text("")
    (tmp_path / package / f"{module_name}.py").write_text(module_code() + "\n" + plugin)
    dist = tmp_path / f"{package}-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {package}\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\n{name} = {target}\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    registry = load_registry()
    assert list(registry) == [*REGISTRY, "toy"]
    backend = registry.create("toy", registry["toy"].options(), 1e-3)
    assert type(backend).__module__ == f"{package}.{module_name}"
    with backend:
        assert backend.read().theta_rad == pytest.approx(math.radians(3.0))
