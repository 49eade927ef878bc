"""``rig run --schedule file:PATH``: a recorded current (a table or a run log) played back on the loop."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sas_rig.rig.cli import main
from sas_rig.rig.recording.reader import read_log

PERIOD_S = 1e-3


def run(capsys, *argv) -> tuple[int, dict | None, str]:
    code = main(["run", "--json", "--log-dir", "logs", *argv])
    out = capsys.readouterr()
    return code, (json.loads(out.out.splitlines()[-1]) if out.out.strip() else None), out.err


def commanded(log: str) -> tuple[np.ndarray, np.ndarray]:
    """Tick times and commanded currents of a run log, the closing row left out."""
    st = read_log(log).state
    keep = np.isfinite(st["theta_rad"])
    return st["t_s"][keep], st["current_cmd_a"][keep]


def held(rows: list[tuple[float, float]], tick: int, i_max_a: float = 1.0) -> float:
    """The table's current at tick ``tick`` under a zero-order hold, worked out with integers: a row acts
    from the first tick at or after its time, the later of two rows at one time wins, nothing after the last
    row's time (0 A), and the supervisor's clamp to [0, i_max] on top."""
    value = 0.0
    for t, i in rows:
        if math.ceil(round(t / PERIOD_S, 6)) <= tick:
            value = i
    if tick > round(rows[-1][0] / PERIOD_S, 6):
        value = 0.0
    return min(max(value, 0.0), i_max_a)


#: Steps off and on the tick grid, a time given twice (the later row wins), 1.5 A beyond the 1 A limit.
ROWS = [(0.0, 0.0), (0.1, 0.2), (0.2504, 0.7), (0.5, 0.1), (0.5, 0.45), (0.77, 1.5), (0.8123, 1.0), (0.9, 0.3)]


def test_a_table_of_steps_commands_exactly_its_currents_at_its_times(capsys, tmp_path):
    path = tmp_path / "steps.csv"
    path.write_text("t,current\n" + "".join(f"{t!r},{i!r}\n" for t, i in ROWS))
    code, s, _ = run(capsys, "--schedule", f"file:{path}", "--duration", "1.2")
    assert code == 0 and s["ticks"] == 1201
    t, cmd = commanded(s["log"])
    np.testing.assert_array_equal(np.round(t / PERIOD_S), np.arange(1201))
    expected = np.array([held(ROWS, k) for k in range(1201)])
    np.testing.assert_array_equal(cmd, expected)
    assert s["clamped_ticks"] == 43  # the ticks 0.770 to 0.812 s, where the table asks 1.5 A
    assert f"file:{path}" in s["controller"] and "table, 8 rows" in s["controller"]
    events = read_log(s["log"]).events
    assert any(e["kind"] == "controller" and "recording ended at 0.9 s" in e["detail"] for e in events)


def test_mapped_columns_in_ms_and_mA_give_the_same_run(capsys, tmp_path):
    path = tmp_path / "daq.csv"  # the time does not start at 0: a recording counts from its first row
    path.write_text("time_ms;I_mA\n" + "".join(f"{1000 * t + 2500!r};{1000 * i!r}\n" for t, i in ROWS))
    code, s, _ = run(capsys, "--schedule", f"file:{path},t=time_ms:ms,current=I_mA:mA", "--duration", "1.2")
    assert code == 0
    np.testing.assert_allclose(commanded(s["log"])[1], [held(ROWS, k) for k in range(1201)], rtol=0, atol=1e-12)


def test_a_previous_runs_log_reproduces_its_commanded_currents(capsys):
    code, a, _ = run(capsys, "--schedule", "step:0@0,0.6@0.3,1@0.7105,0.2@1.2", "--duration", "1.5", "--name", "a")
    assert code == 0
    code, b, _ = run(capsys, "--schedule", f"file:{a['log']}", "--duration", "2", "--name", "b")
    assert code == 0 and b["ticks"] == 2001
    (ta, ia), (tb, ib) = commanded(a["log"]), commanded(b["log"])
    np.testing.assert_array_equal(tb[:ta.size], ta)
    np.testing.assert_array_equal(ib[:ia.size], ia)  # every tick of A, as A commanded it
    assert ia[[0, 299, 300, 710, 711, 1199, 1200]].tolist() == [0, 0, 0.6, 0.6, 1, 1, 0.2]  # A did its steps
    assert not ib[ia.size:].any()  # A's log ends with its closing row's 0 A: so does the playback
    assert a["log"] in b["controller"] and "run log" in b["controller"]


def test_a_log_played_at_half_the_rate_takes_every_other_row(capsys):
    code, a, _ = run(capsys, "--schedule", "prbs:0,1,0.01,3", "--duration", "1", "--name", "a")
    code, b, _ = run(capsys, "--schedule", f"file:{a['log']}", "--duration", "1", "--rate", "500", "--name", "b")
    assert code == 0 and b["ticks"] == 501
    np.testing.assert_array_equal(commanded(b["log"])[1], commanded(a["log"])[1][::2])


def _table(tmp_path, name: str, text: str) -> str:
    (tmp_path / name).write_text(text)
    return name


@pytest.mark.parametrize("spec, code, words", [
    ("file:missing.csv", 4, ["missing.csv", "no such file"]),
    ("file:{noc}", 4, ["noc.csv", "no current column 'current'", "columns are t, amps", "current=COLUMN"]),
    ("file:{back}", 4, ["back.csv", "column 't', row 3", "0.4 s comes before row 2's 0.5 s"]),
    ("file:{nan}", 4, ["nan.csv", "column 'current', row 2", "'inf' is not a finite number"]),
    ("file:{big}", 4, ["big.csv", "row 3", "300 A is beyond the plausible 10 A", "file:big.csv,current=current:mA"]),
    ("file:{noc},current=amps:V", 3, ["noc.csv", "volts"]),
    ("file:{noc},theta=amps", 3, ["noc.csv", "theta", "only t and current"]),
    ("file:", 3, ["expected file:PATH"]),
    ("file:.", 4, ["a folder"]),
])
def test_bad_schedule_files_are_refused_in_one_line_naming_file_row_and_value(capsys, tmp_path, spec, code, words):
    names = {"noc": _table(tmp_path, "noc.csv", "t,amps\n0,0\n1,1\n"),
             "back": _table(tmp_path, "back.csv", "t,current\n0,0\n0.5,0.3\n0.4,0.8\n"),
             "nan": _table(tmp_path, "nan.csv", "t,current\n0,0\n0.5,inf\n"),
             "big": _table(tmp_path, "big.csv", "t,current\n0,0\n0.5,0.4\n1,300\n")}
    got, s, err = run(capsys, "--schedule", spec.format(**names), "--duration", "0.1")
    assert got == code and s is None
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    for w in words:
        assert w in err


def test_a_run_log_takes_no_column_map(capsys):
    code, a, _ = run(capsys, "--duration", "0.05")
    got, _, err = run(capsys, "--schedule", f"file:{a['log']},t=x", "--duration", "0.1")
    assert got == 3 and "a run log's are its own" in err


def test_the_summary_says_what_a_clamped_tick_was_held_to(capsys, tmp_path):
    from sas_rig.rig.cli import main

    assert main(["run", "--schedule", "const:5", "--i-max-a", "0.8", "--duration", "0.2", "--log-dir",
                 str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "clamped ticks 201 (commands outside 0 to 0.8 A, the --i-max-a limit, held to it)" in out
    # virtual time has no lateness or compute time to measure: said, not printed as zeros
    assert "timing: none to measure in virtual time" in out and "lateness p50" not in out
    log = next(tmp_path.glob("*.mcap"))
    assert main(["log", "info", str(log)]) == 0
    info = capsys.readouterr().out
    assert "timing: none to measure in virtual time" in info and "lateness p50" not in info
    assert "arm angle RMS" in info and "missed deadlines 0" in info
    assert main(["run", "--schedule", "const:0.5", "--duration", "0.2", "--log-dir", str(tmp_path), "--json"]) == 0
    s = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert s["clamped_ticks"] == 0 and s["i_max_a"] == 1.0
