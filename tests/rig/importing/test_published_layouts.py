"""Bench files as other labs publish them: US units, a command voltage, trailing delimiters, a sample rate
written once in an unused column, text columns; loaded into SI with the voltage kept as volts, and the
columns that are read still refused with their file, column, row and line."""

from __future__ import annotations

import numpy as np
import pytest

from sas_rig.models.errors import InputDataError
from sas_rig.rig.cli import main
from sas_rig.rig.importing.columns import parse_column_map
from sas_rig.rig.importing.measured import ImportOptions, load_test

# The definitions, not the importer's table: 1 in = 2.54 cm, 1 lbf = 0.45359237 kg x 9.80665 m/s^2.
INCH_M = 2.54 / 100
LBF_N = 0.45359237 * 9.80665
KIP_N = 1000 * LBF_N


def _truth(rate_hz: float, n: int, seed: int = 0):
    """A damper's motion and force in SI (the values every file below must load back to)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate_hz
    x = 0.02 * np.sin(2 * np.pi * 1.3 * t) + 0.004 * np.sin(2 * np.pi * 4.1 * t)
    v = np.gradient(x, t)
    force = 800 * np.tanh(v / 0.02) + 3000 * v + rng.normal(0, 5, n)
    return t, x, v, force


def _load(path, columns: str, **options):
    return load_test(path, ImportOptions(columns=parse_column_map(columns), **options))


def _lines(header: str, rows, end: str = "") -> str:
    return header + "\n" + "".join(",".join(f"{c:.10g}" if isinstance(c, float) else str(c) for c in r) + end + "\n"
                                   for r in rows)


def test_a_shaking_table_in_cm_and_lbf_at_100_hz_with_trailing_commas_and_a_voltage(tmp_path):
    t, x, v, force = _truth(100.0, 400)
    volts = np.repeat([0.0, 2.5, 5.0, 7.5], 100)  # four command voltages, one after the other
    rows = zip(x * 100, force / LBF_N, volts)
    path = tmp_path / "shake_table.csv"
    path.write_text(_lines("Disp (cm),Force (lbf),Command (V),", rows, end=","))  # a comma after every line
    test = _load(path, "x=Disp (cm):cm,force=Force (lbf):lbf,current=Command (V):V", rate_hz=100.0)
    assert test.x == pytest.approx(x, rel=1e-8, abs=1e-12)
    assert test.force == pytest.approx(force, rel=1e-8)
    assert test.meta["command_unit"] == "V"
    assert np.array_equal(test.current_a, volts)  # volts, not converted to anything
    assert test.dt_s == pytest.approx(0.01)


def test_inches_kip_and_inches_per_second(tmp_path):
    t, x, v, force = _truth(500.0, 1000, seed=1)
    path = tmp_path / "us_units.csv"
    path.write_text(_lines("time,pos_in,vel_ips,load_kip,I", zip(t, x / INCH_M, v / INCH_M, force / KIP_N,
                                                                  np.full(t.size, 0.25))))
    test = _load(path, "t=time,x=pos_in:in,v=vel_ips:in/s,force=load_kip:kip,current=I:A")
    assert test.x == pytest.approx(x, rel=1e-8, abs=1e-12)
    assert test.v == pytest.approx(v, rel=1e-8, abs=1e-12)
    assert test.force == pytest.approx(force, rel=1e-8)
    assert test.meta["command_unit"] == "A" and np.all(test.current_a == 0.25)


def test_a_rate_written_once_in_an_unused_column_and_a_text_column_do_not_refuse_the_file(tmp_path):
    t, x, v, force = _truth(3000.0, 3000, seed=2)
    u = np.random.default_rng(3).uniform(0, 10, t.size)  # a white-noise test's random command voltage
    body = [f"{a * 1e3:.6f},{b:.3f},{c:.4f},{'3000' if k == 0 else ''},{'ok' if k % 7 else 'clipped'}"
            for k, (a, b, c) in enumerate(zip(x, force, u))]
    path = tmp_path / "white_noise.csv"
    path.write_text("x_mm,F_N,U_V,fs_Hz,note\n" + "\n".join(body) + "\n")
    test = _load(path, "x=x_mm:mm,force=F_N,current=U_V:V", rate_hz=3000.0)
    assert test.x == pytest.approx(x, abs=1e-9)
    assert test.current_a == pytest.approx(u, abs=1e-4) and test.meta["command_unit"] == "V"
    # the same rows without the empty trailing cells (rows shorter than the header) load too
    short = tmp_path / "white_noise_short.csv"
    short.write_text("x_mm,F_N,U_V,fs_Hz\n" + "\n".join(ln.rsplit(",", 1)[0].rstrip(",") for ln in body) + "\n")
    assert _load(short, "x=x_mm:mm,force=F_N,current=U_V:V", rate_hz=3000.0).force == pytest.approx(force, abs=1e-3)
    # a column that is read is still checked cell by cell, with its row and line
    with pytest.raises(InputDataError, match=r"white_noise.csv: column 'note', row 1 \(line 2\): 'clipped' is not a "
                                             r"number"):
        _load(path, "x=x_mm:mm,force=note,current=U_V:V", rate_hz=3000.0)
    with pytest.raises(InputDataError, match=r"column 'fs_Hz', row 2 \(line 3\): an empty cell"):
        _load(path, "x=x_mm:mm,force=F_N,current=U_V:V,t=fs_Hz")
    with pytest.raises(InputDataError, match=r"row 2 \(line 3\) has 3 fields, the header has 4"):
        _load(short, "x=x_mm:mm,force=F_N,current=fs_Hz:V", rate_hz=3000.0)


@pytest.mark.parametrize("layout", ["header only", "rows only", "both", "semicolons", "no header"])
def test_trailing_delimiters_are_no_column(tmp_path, layout):
    t, x, v, force = _truth(1000.0, 200, seed=4)
    sep = ";" if layout == "semicolons" else ","
    head = sep.join(["t", "x", "force", "current"]) + (sep if layout != "rows only" else "")
    rows = [sep.join(f"{c:.10g}" for c in (a, b, c, 0.5)) + (sep if layout != "header only" else "")
            for a, b, c in zip(t, x, force)]
    path = tmp_path / "bench.csv"
    path.write_text(("" if layout == "no header" else head + "\n") + "\n".join(rows) + "\n")
    columns = "t=1,x=2,force=3,current=4" if layout == "no header" else ""
    test = _load(path, columns)
    assert test.force == pytest.approx(force, rel=1e-9) and test.x == pytest.approx(x, rel=1e-9, abs=1e-15)


def test_a_value_under_an_unnamed_column_of_a_ragged_table_is_named_not_a_traceback(tmp_path):
    # rows of different widths (a cut last row): the row holding the value has the field, a later row not
    path = tmp_path / "ragged.csv"
    path.write_text("t,,theta\n0.0,0.0,\n0\n")
    with pytest.raises(InputDataError, match=r"column 2 has no name \(row 1, line 2, holds '0.0'\)"):
        load_test(path)


def test_only_empty_columns_may_be_unnamed_or_beyond_the_header(tmp_path):
    rows = [f"{k * 1e-3},,{0.01 * np.sin(k / 10):.6f},{k % 5},0.5" for k in range(100)]
    path = tmp_path / "gap.csv"
    path.write_text("t,,x,force,current\n" + "\n".join(rows) + "\n")  # an empty unnamed column between two
    assert load_test(path).x.size == 100
    path.write_text("t,,x,force,current\n" + "\n".join(r.replace(",,", ",9,", 1) if k == 3 else r
                                                       for k, r in enumerate(rows)) + "\n")
    with pytest.raises(InputDataError, match=r"header line 1: column 2 has no name \(row 4, line 5, holds '9'\)"):
        load_test(path)
    path.write_text("t,x,force,current\n" + "\n".join(r.replace(",,", ",") + (",7" if k == 2 else ",")
                                                      for k, r in enumerate(rows)) + "\n")
    with pytest.raises(InputDataError, match=r"row 3 \(line 4\) has 5 fields, the header has 4"):
        load_test(path)


def test_units_must_fit_their_signal():
    with pytest.raises(InputDataError, match="--columns force: 'cm' is a length unit and force is a force or torque"):
        parse_column_map("force=F:cm")
    with pytest.raises(InputDataError, match="--columns x: 'lbf' is a force unit and x is a length or angle"):
        parse_column_map("x=pos:lbf")
    with pytest.raises(InputDataError, match="--columns current: 'in/s' is a speed unit and current is a current or "
                                             "voltage"):
        parse_column_map("current=U:in/s")
    with pytest.raises(InputDataError, match="--columns t: unknown unit 'min'"):
        parse_column_map("t=time:min")
    assert parse_column_map("current=U:mV")["current"].scale == pytest.approx(1e-3)


def _command_file(tmp_path, value: float):
    t, x, v, force = _truth(1000.0, 300, seed=5)
    path = tmp_path / "band.csv"
    path.write_text(_lines("t,x,force,U", zip(t, x, force, np.full(t.size, value))))
    return path


def test_a_24_v_band_tension_is_a_voltage_not_a_current(tmp_path, capsys):
    path = _command_file(tmp_path, 24.0)
    test = _load(path, "current=U:V")
    assert np.all(test.current_a == 24.0) and test.meta["command_unit"] == "V"
    # read as amperes it is refused, and the line says how to read it as volts
    assert main(["fit", str(path), "--columns", "current=U", "--model", "bingham"]) == 4
    err = capsys.readouterr().err.strip()
    assert "24 A is beyond the plausible 10 A" in err and "or, for a command voltage, current=U:V" in err
    assert len(err.splitlines()) == 1


def test_a_voltage_has_its_own_range(tmp_path):
    with pytest.raises(InputDataError, match=r"240 V is beyond the plausible 60 V; is it in mV\? \(map it with "
                                             r"--columns current=U:mV\)"):
        _load(_command_file(tmp_path, 240.0), "current=U:V")
    assert _load(_command_file(tmp_path, 2400.0), "current=U:mV").current_a == pytest.approx(2.4)


def test_a_constant_voltage_for_a_file_without_a_command_column(tmp_path, capsys):
    t, x, v, force = _truth(1000.0, 300, seed=6)
    path = tmp_path / "friction.csv"
    path.write_text(_lines("t,x,force", zip(t, x, force)))
    test = load_test(path, ImportOptions(command_v=12.0))
    assert np.all(test.current_a == 12.0) and test.meta["command_unit"] == "V"
    assert main(["fit", str(path), "--command", "70:V"]) == 4
    assert "--command '70:V': expected 0 to 60 V; is it in mV?" in capsys.readouterr().err
    with pytest.raises(InputDataError, match="a rig test's command is the coil current in A"):
        path.write_text(_lines("t,theta", ((k * 1e-3, 0.01) for k in range(50))))
        load_test(path, ImportOptions(command_v=12.0))


def test_a_signal_mapped_twice_is_refused_not_the_last_one_taken():
    with pytest.raises(InputDataError, match=r"--columns theta: mapped twice \('t' and 't:rad'\)"):
        parse_column_map("theta=t:deg,theta=t:rad")


def _european(delim: str, rows, header: str | None) -> str:
    """Rows as a European spreadsheet exports them: a decimal comma, the fields apart by ``delim``."""
    body = "".join(delim.join(f"{c:.10g}".replace(".", ",") for c in r) + "\n" for r in rows)
    return (header + "\n" if header else "") + body


@pytest.mark.parametrize("delim", [";", "\t", " "])
def test_a_decimal_comma_beside_a_semicolon_tab_or_space_is_read_and_said(tmp_path, delim):
    t, x, _, force = _truth(500.0, 600)
    header = delim.join(["Zeit [s]", "Weg [mm]", "Kraft [kN]"]) if delim != " " else "Zeit Weg Kraft"
    path = tmp_path / "messung.csv"
    path.write_text(_european(delim, zip(t, x * 1e3, force / 1e3), header))
    names = header.split(delim)
    test = _load(path, f"t={names[0]}:s,x={names[1]}:mm,force={names[2]}:kN", current_a=0.5)
    np.testing.assert_allclose(test.x, x, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(test.force, force, rtol=1e-9, atol=1e-9)
    assert any("read with a decimal comma" in n and repr(names[2]) in n for n in test.meta["notes"])


def test_a_headerless_tab_file_with_decimal_commas_has_no_header(tmp_path):
    t, x, _, force = _truth(500.0, 300)
    path = tmp_path / "raw.txt"
    path.write_text(_european("\t", zip(t, x, force), None))
    test = _load(path, "t=1,x=2,force=3", current_a=0.0)
    assert test.x.size == 300  # the first row is data, not a header
    np.testing.assert_allclose(test.force, force, rtol=1e-9, atol=1e-9)


def test_a_comma_that_could_group_thousands_is_refused_with_both_readings(tmp_path):
    path = tmp_path / "counts.csv"
    path.write_text("t;x;force\n" + "".join(f"{k * 0.001:.3f};0,001;{1 + k % 3},{250 + k:03d}\n".replace(".", ",")
                                           for k in range(50)))
    with pytest.raises(InputDataError, match=r"column 'force': '1,250' could be 1\.250 \(a decimal comma\) or 1250 "
                                             r"\(a thousands separator\)"):
        _load(path, "", current_a=0.0)


def test_in_a_comma_separated_file_a_comma_still_separates(tmp_path):
    path = tmp_path / "plain.csv"
    path.write_text("t,x,force\n" + "".join(f"{k * 0.002:g},{k * 0.001:g},{k + 1.5:g}\n" for k in range(12)))
    test = _load(path, "", current_a=0.0)
    np.testing.assert_array_equal(test.force, np.arange(12) + 1.5)
    assert not any("decimal comma" in n for n in test.meta["notes"])


@pytest.mark.parametrize("header, expected", [
    ("Time [s],Disp [mm],Force [kN],Current [A]", "'t=Time [s]:s,x=Disp [mm]:mm,force=Force [kN]:kN,current=Current [A]:A'"),
    ("time_ms,angle_deg,coil_mA", "'t=time_ms:ms,theta=angle_deg:deg,current=coil_mA:mA'"),
    ("Zeit (s),Weg (mm),Kraft (N)", "'t=Zeit (s):s,x=Weg (mm):mm,force=Kraft (N):N'"),
    ("Time [s],Velocity [in/s],Load [lbf]", "'t=Time [s]:s,v=Velocity [in/s]:in/s,force=Load [lbf]:lbf'"),
    ("time [s],position [furlong],force [N]", "'t=time [s]:s,x=position [furlong],force=force [N]:N'"),  # unit left out
])
def test_a_table_whose_names_are_not_the_signals_gets_a_mapping_to_paste(tmp_path, capsys, header, expected):
    path = tmp_path / "lab.csv"
    width = header.count(",") + 1
    path.write_text(_lines(header, [(k * 0.002, *[0.001 * k] * (width - 1)) for k in range(20)]))
    assert main(["fit", str(path)]) == 4
    assert f"(from the names, perhaps: --columns {expected})" in capsys.readouterr().err


@pytest.mark.parametrize("level", ["element", "system"])
def test_the_suggested_mapping_pasted_loads_the_file_in_si(tmp_path, capsys, level):
    t, x, _, force = _truth(500.0, 400)
    path = tmp_path / "lab.csv"
    if level == "element":
        path.write_text(_lines("Time [s],Disp [mm],Force [kN],Current [A]", zip(t, x * 1e3, force / 1e3, [0.5] * t.size)))
    else:
        path.write_text(_lines("time_ms,angle_deg,coil_mA", zip(t * 1e3, np.rad2deg(x), [500.0] * t.size)))
    assert main(["fit", str(path)]) == 4
    mapping = capsys.readouterr().err.split("perhaps: --columns '")[1].split("'")[0]
    test = _load(path, mapping)
    np.testing.assert_allclose(test.t_s, t, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(test.current_a, 0.5)
    if level == "element":
        np.testing.assert_allclose(test.force, force, rtol=1e-8, atol=1e-6)
        np.testing.assert_allclose(test.x, x, rtol=1e-8, atol=1e-12)
    else:
        np.testing.assert_allclose(test.theta_rad, x, rtol=1e-8, atol=1e-12)


def test_names_that_say_nothing_get_no_suggestion(tmp_path, capsys):
    path = tmp_path / "anon.csv"
    path.write_text(_lines("a,b,c", [(k * 0.01, 0.1 * k, 2.0) for k in range(20)]))
    assert main(["fit", str(path)]) == 4
    assert "perhaps" not in capsys.readouterr().err
