"""rig run --backend can with no bridge answering: python-can's default virtual interface connects only buses
in one process, so the failure says where a rig's bridge is instead (the user's adapter) or --emulate."""

from __future__ import annotations

from sas_rig.rig.cli import main


def test_no_bridge_on_the_virtual_interface_says_it_reaches_only_this_process(capsys, tmp_path):
    code = main(["run", "--backend", "can", "--channel", "nobody-listens", "--duration", "0.1",
                 "--log-dir", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 10, err
    assert "no SAS_STATUS from a rig bridge within 1000 ms" in err
    assert "reaches only a bridge in this process (rig run --emulate)" in err and "--interface socketcan" in err
    assert not list(tmp_path.glob("*.mcap"))  # no run started, so no log
