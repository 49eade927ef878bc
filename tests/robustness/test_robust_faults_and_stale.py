"""Fault accounting and stale samples: what went wrong on the link is counted, named and logged; a sample
is judged by the device's own counter and clock, so a bridge that keeps sending its last sample is stale
(exit 21), while a wrapping or slightly slow device clock is not."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sas_rig.rig.backends.bridge import DeviceClock
from sas_rig.rig.backends.registry import REGISTRY
from sas_rig.rig.cli import main
from sas_rig.rig.recording.reader import read_log


def run_json(capsys, *argv) -> tuple[int, dict, str]:
    code = main(["run", "--json", "--log-dir", "logs", *argv])
    out = capsys.readouterr()
    return code, json.loads(out.out), out.err


# ------------------------------------------------------------------------------ the device clock
def test_fresh_samples_land_at_their_arrival_and_a_repeated_one_ages():
    c = DeviceClock(wrap_s=2**32 * 1e-6)
    rng = np.random.default_rng(1)
    ages = []
    for k in range(2000):  # 1 kHz with 50 to 500 us of link latency
        dev = k * 1e-3
        arrival = 100.0 + dev + rng.uniform(50e-6, 500e-6)
        ages.append(arrival - c.host_time(dev, arrival))
    assert max(ages) < 0.5e-3
    last_dev = 1999 * 1e-3
    aged = [arrival + j * 1e-3 - c.host_time(last_dev, arrival + j * 1e-3) for j in range(1, 6)]
    assert aged == pytest.approx([j * 1e-3 for j in range(1, 6)], abs=0.5e-3)  # the same sample: older each time
    assert c.repeats == 5


def test_a_wrapping_24_bit_device_clock_is_unwrapped():
    wrap = 2**24 * 1e-6  # the CAN SAMPLE_AUX timestamp wraps every 16.8 s
    c = DeviceClock(wrap_s=wrap)
    worst = 0.0
    for k in range(0, 40_000, 7):  # 40 s in steps of 7 ms: two wraps
        t = k * 1e-3
        arrival = 5.0 + t + 200e-6
        worst = max(worst, abs(arrival - c.host_time(t % wrap, arrival)))
    assert worst < 1e-6 and c.repeats == 0


@pytest.mark.parametrize("ppm", [-500.0, 500.0])
def test_a_device_clock_a_little_off_does_not_make_samples_stale(ppm):
    c = DeviceClock(wrap_s=2**32 * 1e-6)
    worst = 0.0
    for k in range(0, 600_000, 10):  # ten minutes
        host = k * 1e-3
        dev = host * (1 + ppm * 1e-6)
        worst = max(worst, host + 1e-4 - c.host_time(dev, host + 1e-4))
    assert worst < 1e-3  # never near the 10 ms stale limit


# ------------------------------------------------------------------------------ the whole run
@pytest.mark.parametrize("backend", REGISTRY.emulated())
def test_a_bridge_that_repeats_its_last_sample_stops_the_run_as_stale(capsys, backend):
    code, s, err = run_json(capsys, "--backend", backend, "--emulate", "--clock", "virtual", "--faults", "repeat=0.3",
                            "--schedule", "const:1")
    assert code == 21 and s["stop_reason"] == "stale_sample"
    assert 300 <= s["ticks"] <= 312  # within the 10-period limit of the hang
    assert "ms old" in s["detail"] and err.count("\n") == 1
    assert s["link"]["samples_repeated"] >= 10 and s["link"]["sequence_gaps"] == 0
    assert s["link"]["emulator"]["last_command_a"] == 0.0
    log = read_log(s["log"])
    assert log.events[-1]["detail"].startswith("stale_sample") and log.closed


def test_the_stale_limit_is_a_setting(capsys, tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[safety]\nstale_periods = 50\n")
    code, s, _ = run_json(capsys, "--backend", "serial", "--emulate", "--clock", "virtual", "--faults", "repeat=0.3",
                          "--config", str(cfg), "--duration", "1")
    assert code == 21 and 340 <= s["ticks"] <= 352


@pytest.mark.parametrize("backend", REGISTRY.emulated())
def test_a_stuck_sensor_ends_with_the_faults_name(capsys, backend):
    code, s, err = run_json(capsys, "--backend", backend, "--emulate", "--clock", "virtual", "--faults", "stuck=0.2")
    assert code == 22 and "SENSOR_STUCK" in s["detail"] and "sensor fault" in s["detail"]
    assert "fault 0" not in s["detail"] and "SENSOR_STUCK" in err
    assert s["link"]["faults"] == {"SENSOR_STUCK": 1}
    result = read_log(s["log"]).metadata["result"]
    assert json.loads(result["link"])["faults"] == {"SENSOR_STUCK": 1}


@pytest.mark.slow
def test_corrupt_frames_are_counted_in_the_summary_the_json_and_the_log(capsys):
    # the bridge in its own process on the wall clock, 3 % of its frames with one bit flipped
    code, s, _ = run_json(capsys, "--backend", "serial", "--emulate", "--faults", "corrupt=0.03,seed=5",
                          "--duration", "1.5", "--realtime", "off", "--schedule", "const:0.5")
    assert code in (0, 21), s["detail"]  # a loaded machine may delay a sample past the stale limit
    link = s["link"]
    assert link["frames_rejected"] > 5 and sum(link["frames_rejected_by_reason"].values()) == link["frames_rejected"]
    assert link["sequence_gaps"] > 0 and link["samples_lost"] >= link["sequence_gaps"]
    assert json.loads(read_log(s["log"]).metadata["result"]["link"]) == link


def test_the_text_summary_has_the_fault_accounting(capsys):
    assert main(["run", "--log-dir", "logs", "--backend", "can", "--emulate", "--clock", "virtual",
                 "--faults", "stuck=0.1"]) == 22
    text = capsys.readouterr().out
    assert "link: 0 frames rejected, 0 sequence gaps (0 samples lost)" in text and "faults: SENSOR_STUCK x1" in text
    assert "emulated bridge:" in text and "last command 0.0 A" in text


@pytest.mark.parametrize("transport", ["serial", "can"])
def test_a_tripped_watchdog_is_counted_named_and_stops_the_run(transport):
    # the host stalls for 120 ms once: the bridge's 50 ms watchdog drops it to 0 A, and the host says so
    import time

    import can

    from sas_rig.control.clock import WallClock
    from sas_rig.control.controller import ControlOutput
    from sas_rig.control.loop import run_loop
    from sas_rig.control.pacing import Pacer
    from sas_rig.control.supervisor import SafetyLimits, StopReason, Supervisor
    from sas_rig.rig.backends.can import CanBackend, CanOptions
    from sas_rig.rig.backends.serial import SerialBackend, SerialOptions
    from sas_rig.rig.backends.sim import SimOptions
    from sas_rig.rig.emulator.bridge import BridgeDevice
    from sas_rig.rig.emulator.can_link import CanBusTransport
    from sas_rig.rig.emulator.runner import EmulatorRunner
    from sas_rig.rig.emulator.serial_link import PtySerialTransport

    class StallOnce:
        name = "stall"
        stalled = False

        def reset(self):
            pass

        def compute(self, sample, t_s, omega):
            if t_s >= 0.2 and not self.stalled:
                self.stalled = True
                time.sleep(0.12)
            return ControlOutput(0.5)

    period = 1e-3
    if transport == "serial":
        link = PtySerialTransport()
        make = lambda: SerialBackend(SerialOptions(port=link.path, timeout_ms=300), period)  # noqa: E731
    else:
        link = CanBusTransport(can.Bus(interface="virtual", channel="robust-watchdog"))
        make = lambda: CanBackend(CanOptions(channel="robust-watchdog", timeout_ms=300), period)  # noqa: E731
    device = BridgeDevice(SimOptions().rig_config(period), watchdog_timeout_s=0.05)
    with EmulatorRunner(device, link, lockstep=False, period_s=period) as runner:
        backend = make()
        with backend:
            result = run_loop(backend, StallOnce(), Supervisor(SafetyLimits(stale_periods=1000), period),
                              Pacer(period, WallClock()), 2.0)
        link_stats = backend.link_stats()
    # the trip is counted and named whether or not a tripped sample reached the loop (the newest-sample read
    # may skip them all when the next command re-arms the bridge at once); if one did, the run stopped on it
    assert link_stats["watchdog_trips"] == 1 and link_stats["faults"].get("WATCHDOG") == 1
    if result.reason is not StopReason.COMPLETED:
        assert result.reason is StopReason.SENSOR_FAULT
        assert "watchdog tripped" in result.detail and "WATCHDOG" in result.detail
    assert runner.device.trips >= 1 and runner.device.applied_current_a == 0.0
    # one trip cut the 0.5 A; any other came after the host's last (0 A) command
    assert runner.device.trips - runner.device.trips_at_0_a == 1
