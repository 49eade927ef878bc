"""The real firmware binary in QEMU's STM32F405 machine, driven by the unchanged host.

The host is the ``rig`` command as a user runs it (``rig run --backend serial --port <QEMU's pty>``); the
board's plant fixture stands in for the rig's encoders and amplifier and logs, in the board's own time
stamps, what the amplifier was told. Nothing here talks to the Python emulator except the one test that
holds the two bridges' HELLO_REPLY side by side.
"""

from __future__ import annotations

import json
import math
import os
import random
import select
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from qemu_board import open_raw, qemu_board

from sas_rig.models.rig_model import RigModel, RigModelConfig
from sas_rig.rig.protocol import serial_frames as sf
from sas_rig.rig.protocol.cobs import cobs_encode
from sas_rig.rig.protocol.crc import crc16_ccitt
from sas_rig.rig.protocol.flags import FaultCode, StatusFlag
from sas_rig.rig.recording.reader import read_log

pytestmark = pytest.mark.slow

RIG = shutil.which("rig") or str(Path(sys.executable).with_name("rig"))
RERUN = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))


@pytest.fixture
def board():
    with qemu_board() as b:
        yield b


#: The host's settings against the emulated board. QEMU's USART takes 60 us a byte and on two shared cores
#: the emulator was seen to stall 11 ms (a stale sample at the default 10 periods) in 1 of 3 full-suite
#: runs; a real board has its own processor. The firmware's timing is checked on its own clock instead.
#: A loaded CI run was seen to take more than the default second to answer HELLO, so the handshake window
#: is 10 s here (``handshake_ms``, the option a user with a slow-booting bridge sets).
HOST_CONFIG = "[safety]\nstale_periods = 50\n\n[serial]\ntimeout_ms = 100\nhandshake_ms = 10000\n"


def host_config(folder: Path) -> str:
    path = folder / "host-vs-qemu.toml"
    if not path.exists():
        path.write_text(HOST_CONFIG)
    return str(path)


def rig_run(*argv, timeout_s=120) -> tuple[int, dict]:
    if "--port" in argv:
        argv = (*argv, "--config", host_config(Path(argv[argv.index("--log-dir") + 1]).parent))
    done = subprocess.run([RIG, "run", "--json", *argv], capture_output=True, text=True, timeout=timeout_s)
    try:
        return done.returncode, json.loads(done.stdout.strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError) as exc:
        raise AssertionError(f"rig run printed no JSON (exit {done.returncode}):\n{done.stdout}\n"
                             f"{done.stderr}") from exc


def rerun_check(path: Path) -> None:
    out = subprocess.run([RERUN, "mcap", "check", str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr


# ------------------------------------------------------------------ a run, as a user makes it


def test_a_host_run_against_the_board_completes_at_1khz_and_matches_the_simulator(board, tmp_path):
    code, summary = rig_run("--backend", "serial", "--port", board.host_port, "--duration", "3",
                            "--log-dir", str(tmp_path / "board"))
    assert code == 0 and summary["stop_reason"] == "completed", summary
    log_path = Path(summary["log"])
    rerun_check(log_path)
    with open(log_path, "rb") as f:  # the mcap reader sees one state message per tick
        states = sum(1 for _ in make_reader(f).iter_messages(topics=["/sas/state"]))
    log = read_log(log_path)
    assert states == log.ticks + 1  # and the closing row
    n = log.ticks
    # The host loop's own accounting: a deadline it missed (a busy machine: 443 of 3000 were seen in a
    # loaded CI run) is skipped and counted, never silently stretched; the ticks it ran plus the ones it
    # skipped are the 3 s it was asked for.
    timing = summary["timing"]
    assert abs(n + timing["missed_deadlines"] - 3000) <= 1, (n, timing)
    assert n >= 1500, timing  # at least half the ticks ran, even loaded: the board kept up with the host
    # The bridge sent one sample per tick and none was lost on the link; a row after a deadline the host
    # missed holds the newest sample (the one before counts as skipped). Row 0 is the first read after the
    # handshake, which drains what queued up while the host started.
    link = summary["link"]
    assert link["samples_lost"] == 0 and link["sequence_gaps"] == 0 and link["frames_rejected"] == 0, link
    seq = log.state["seq"][1:n].astype(np.int64)
    steps = np.diff(seq)
    assert np.all(steps >= 1)
    assert int((steps - 1).sum()) <= link["samples_skipped"]
    # the samples the host skipped are the ones that queued while it was late, no more
    late_share = (timing["missed_deadlines"] + timing["overruns"]) / 3000
    assert (steps > 1).mean() < 0.1 + 2 * late_share, f"the host skipped {(steps > 1).sum()} of {steps.size} samples"
    device_t = log.state["device_time_s"][1:n]
    spacing_us = np.diff(device_t) * 1e6 / steps  # the bridge's own sample period, per sample
    # 1 % is the figure; QEMU on two shared cores loses a tick now and then (a stall of a few ms:
    # measured up to 1.1 % in an idle run, 2.3 % in the median of a starved one), which a board on its own
    # processor does not: 3 % on the median, 5 % on the mean here
    assert abs(np.median(spacing_us) - 1000.0) < 30.0 and abs(spacing_us.mean() - 1000.0) < 50.0, spacing_us.mean()

    # Plant time: the board's arm is released by the host's first COMMAND (the fixture's R line, in the
    # board's clock); a sample stamped t shows the plant (t - R) / 1 ms steps later.
    release_us = board.log.of("R")[0][1]
    steps = np.round((log.state["device_time_s"][:n] * 1e6 - release_us) / 1000).astype(int)
    theta_deg = np.degrees(log.state["theta_rad"][:n])
    moving = steps >= 0
    assert abs(theta_deg[0] - 5.0) < 0.1 and abs(theta_deg[n - 1]) < 1.0  # the drop happened

    # 1. The device side integrates the simulator's physics: the Python rig model driven, step by step,
    #    by the currents the board's amplifier was given (the fixture's A lines, in the board's clock).
    amplifier = [a for a in board.log.of("A") if a[1] >= release_us - 5000]
    model, k, current = RigModel(RigModelConfig()), 0, 0.0
    expected = [model.read().arm_count]
    for j in range(1, int(steps.max()) + 1):
        middle = release_us + (j - 0.5) * 1000
        while k < len(amplifier) and amplifier[k][1] <= middle:
            current = amplifier[k][2] / 1000 if amplifier[k][3] else 0.0
            k += 1
        model.step(current)
        expected.append(model.read().arm_count)
    expected_deg = np.degrees(np.array(expected) * 2 * math.pi / 4096)
    rms = float(np.sqrt(np.mean((theta_deg[moving] - expected_deg[steps[moving]]) ** 2)))
    assert rms < 0.05, f"board vs the rig model on the applied currents: {rms:.4f} deg RMS"

    # 2. Against `rig run --backend sim` with the same plant, aligned at the release, over the drop at 0 A
    #    (up to the first 1 A the board's amplifier got). After that the two differ by when the host's 1 A
    #    reached the board in plant time: the host's first ticks run late in wall-clock mode (5 to 12 ms of
    #    its own start-up here, 0.04 to 0.17 deg RMS over the whole run), which 1. covers with the currents
    #    the amplifier really got.
    code, sim = rig_run("--backend", "sim", "--duration", "3", "--log-dir", str(tmp_path / "sim"))
    assert code == 0
    reference = read_log(Path(sim["log"]))
    sim_deg = np.degrees(reference.state["theta_rad"][:reference.ticks])
    switch_us = min(a[1] for a in amplifier if a[2] > 0 and a[3])
    switch_step = min(round((switch_us - release_us) / 1000), 1000)  # the sim's step is at 1000
    drop = moving & (steps < switch_step)
    assert drop.sum() > 800
    rms_sim = float(np.sqrt(np.mean((theta_deg[drop] - sim_deg[steps[drop]]) ** 2)))
    assert rms_sim < 0.05, f"board vs rig run --backend sim over the 0 A drop: {rms_sim:.4f} deg RMS"


def test_the_identification_schedule_runs_against_the_board(board, tmp_path):
    # On a rig the operator holds the arm before each test and presses Enter: a real terminal plays that
    # (the board's fixture puts the arm back at its release angle at every HELLO, as the operator would).
    master, slave = os.openpty()
    try:
        os.write(master, b"\n" * 8)
        done = subprocess.run([RIG, "run", "--json", "--backend", "serial", "--port", board.host_port,
                               "--schedule", "ident", "--log-dir", str(tmp_path),
                               "--config", host_config(tmp_path)], stdin=slave,
                              capture_output=True, text=True, timeout=300)
    finally:
        os.close(master)
        os.close(slave)
    last = done.stdout.strip().splitlines()[-1]
    summary = json.loads(last[last.index("{"):])  # after the prompts, which share the line
    assert done.returncode == 0, (summary, done.stderr)
    runs = summary["runs"]
    assert len(runs) >= 5 and all(r["stop_reason"] == "completed" for r in runs), runs
    for run in runs:
        assert read_log(Path(run["log"])).ticks == run["ticks"]


# ------------------------------------------------------------------ speaking to the board directly


class RawHost:
    """A host at the byte level: what a test needs to send what ``rig`` never would."""

    def __init__(self, path: str):
        self.fd = open_raw(path)
        self.decoder = sf.FrameDecoder()
        self.frames: list[sf.Frame] = []
        self.seq = 0

    def send(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            try:
                n = os.write(self.fd, view)
            except BlockingIOError:
                self.pump(0.001)
                continue
            view = view[n:]

    def frame(self, frame: sf.Frame) -> None:
        self.send(sf.encode_frame(frame))

    def next_seq(self) -> int:
        self.seq = sf.next_seq(self.seq)
        return self.seq

    def pump(self, seconds: float) -> list[sf.Frame]:
        got = []
        deadline = time.monotonic() + seconds
        while True:
            left = deadline - time.monotonic()
            if not select.select([self.fd], [], [], max(left, 0))[0]:
                if left <= 0:
                    break
                continue
            try:
                got += self.decoder.feed(os.read(self.fd, 65536))
            except BlockingIOError:
                pass
        self.frames += got
        return got

    def hello(self) -> sf.HelloReplyPayload:
        self.frame(sf.hello_frame(self.next_seq()))
        deadline = time.monotonic() + 2
        while time.monotonic() < deadline:
            for f in self.pump(0.05):
                if f.type is sf.FrameType.HELLO_REPLY:
                    return f
        raise AssertionError("no HELLO_REPLY within 2 s")

    def close(self):
        os.close(self.fd)


def _emulator_hello_reply() -> sf.Frame:
    """`rig emulate --serial`'s answer to one HELLO."""
    proc = subprocess.Popen([RIG, "emulate", "--serial", "--run-for", "20"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        path = None
        deadline = time.monotonic() + 30
        while path is None and time.monotonic() < deadline:
            line = proc.stdout.readline()
            for word in line.split():
                if word.startswith("/dev/pts/"):
                    path = word
        assert path, "rig emulate printed no pty path"
        host = RawHost(path)
        try:
            return host.hello()
        finally:
            host.close()
    finally:
        proc.kill()
        proc.communicate(timeout=10)  # reaped, and its pipes closed


def test_hello_reply_is_the_emulators_but_for_the_firmware_version(board):
    host = RawHost(board.host_port)
    try:
        firmware = host.hello()
    finally:
        host.close()
    emulator = _emulator_hello_reply()
    a, b = firmware.payload.pack(), emulator.payload.pack()
    assert len(a) == len(b) == sf.HelloReplyPayload.STRUCT.size
    skip = range(1, 3)  # firmware_version, u16 at offset 1
    assert [x for k, x in enumerate(a) if k not in skip] == [x for k, x in enumerate(b) if k not in skip]
    assert firmware.payload.firmware_version != emulator.payload.firmware_version
    assert firmware.payload.encoder_counts_per_rev == 4096 and firmware.payload.watchdog_timeout_ms == 50


def test_the_board_boots_and_every_session_starts_at_zero_amps_with_the_output_off(board):
    host = RawHost(board.host_port)
    try:
        before = host.pump(0.2)  # the board samples from boot, before any host speaks
        host.hello()
        host.frame(sf.command_frame(host.next_seq(), 400))
        host.pump(0.05)
        host.hello()  # a new session while the output is on
        after = host.pump(0.1)
    finally:
        host.close()
    samples = [f for f in before if f.type is sf.FrameType.SAMPLE]
    assert len(samples) > 100
    assert all(not s.payload.flags & StatusFlag.OUTPUT_ENABLED and s.payload.current_meas_ma == 0 for s in samples)
    assert [(a[2], a[3]) for a in board.log.of("A")][-2:] == [(400, 1), (0, 0)]
    later = [f for f in after if f.type is sf.FrameType.SAMPLE]
    assert later and all(not s.payload.flags & StatusFlag.OUTPUT_ENABLED for s in later)


# ------------------------------------------------------------------ the watchdog


def _fixture_off_after(board, t_from_us: int):
    return board.log.wait_for(lambda line: line[0] == "A" and line[1] >= t_from_us and line[3] == 0, 15)


def test_a_killed_host_leaves_the_board_at_zero_amps_within_the_watchdog_time(board, tmp_path):
    board.fixture("hlog 1")  # the H lines: the board's time of every valid host frame
    assert board.log.wait_for(lambda x: x[0] == "I" and "hlog" in x, 5)
    proc = subprocess.Popen([RIG, "run", "--backend", "serial", "--port", board.host_port, "--duration", "30",
                             "--schedule", "const:0.8", "--log-dir", str(tmp_path), "--config", host_config(tmp_path)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        on = board.log.wait_for(lambda line: line[0] == "A" and line[2] == 800 and line[3] == 1, 30)
        assert on, "the host never brought the amplifier to 0.8 A"
        time.sleep(0.5)
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        off = _fixture_off_after(board, on[1])
    finally:
        if proc.poll() is None:
            proc.kill()
    assert off, "the amplifier stayed on after the host was killed"
    last_valid = max(line[1] for line in board.log.of("H") if line[1] <= off[1])
    reaction_ms = (off[1] - last_valid) / 1000
    assert 45.0 <= reaction_ms <= 55.0, f"0 A {reaction_ms:.2f} ms after the last valid frame"
    events = [line for line in board.log.of("E") if line[1] == off[1]]
    assert (4, FaultCode.WATCHDOG) in [(line[2], line[3]) for line in events]  # OUTPUT_OFF, reason WATCHDOG
    # nothing turned it back on
    time.sleep(0.2)
    assert not [line for line in board.log.of("A") if line[1] > off[1] and line[3] == 1]


def test_a_silent_host_gets_the_fault_frame_in_the_boards_time(board):
    host = RawHost(board.host_port)
    try:
        host.hello()
        for _ in range(20):
            host.frame(sf.command_frame(host.next_seq(), 600))
            host.pump(0.002)
        host.pump(0.3)  # silent: the watchdog trips and says so
    finally:
        host.close()
    faults = [f for f in host.frames if f.type is sf.FrameType.FAULT]
    assert [f.payload.fault_code for f in faults] == [FaultCode.WATCHDOG]
    assert 50 <= faults[0].payload.detail <= 55
    samples = [f for f in host.frames if f.type is sf.FrameType.SAMPLE]
    tripped = [s for s in samples if s.payload.flags & StatusFlag.WATCHDOG_TRIPPED]
    assert tripped and not tripped[0].payload.flags & StatusFlag.OUTPUT_ENABLED
    assert tripped[0].device_time_us >= faults[0].device_time_us
    statuses = [f for f in host.frames if f.type is sf.FrameType.STATUS and f.device_time_us >= faults[0].device_time_us]
    assert statuses and statuses[0].payload.current_cmd_ma == 0
    assert statuses[0].payload.fault_code is FaultCode.WATCHDOG


# ------------------------------------------------------------------ bad input


def _good_crc(type_: int, payload: bytes, version: int = 1) -> bytes:
    head = sf.HEADER.pack(version, type_, 1, 0) + payload
    return cobs_encode(head + sf.CRC.pack(crc16_ccitt(head))) + b"\x00"


def test_a_flood_of_bad_input_is_counted_answered_and_never_moves_the_current(board):
    rng = random.Random(3)
    host = RawHost(board.host_port)
    try:
        host.hello()
        host.frame(sf.command_frame(host.next_seq(), 250))
        host.pump(0.05)
        before = len(host.frames)
        # 128 kB of random bytes, fed with heartbeats so the output stays on. QEMU's UART takes ~60-75 us a
        # byte, so 1 MB took 65-77 s here; the megabyte goes through the same core natively, counted reason by
        # reason against the host's decoder (test_native_core.py), and this keeps the real binary's side: the
        # emulated UART, the tick going on under the flood and the answers
        junk = rng.randbytes(1 << 17)
        for k in range(0, len(junk), 4096):
            host.send(junk[k:k + 4096] + b"\x00")
            host.frame(sf.heartbeat_frame(host.next_seq()))
            host.pump(0.0)
        bad = [_good_crc(0x07, b""), _good_crc(0x82, bytes(12)), _good_crc(0x03, b"\x01"),
               _good_crc(0x03, b"\x10\x00", version=2)]
        for wire in bad:
            host.send(wire)
        host.send(bytes(range(1, 200)) + b"\x00")  # an oversized run
        host.frame(sf.command_frame(host.next_seq(), 5000))  # above the limit: clamped
        # QEMU takes ~60 us a byte and the pty holds a backlog of junk: wait for the clamped sample itself
        # (generous: a loaded machine), rather than a fixed 0.2 s that a busy CI run did not always give
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and not _limited(host.frames):
            host.pump(0.1)
        reply = host.hello()  # a new session finds it well
    finally:
        host.close()
    assert reply.payload.protocol_version == sf.PROTOCOL_VERSION
    during = host.frames[before:]
    samples = [f for f in during if f.type is sf.FrameType.SAMPLE]
    seqs = np.array([s.seq for s in samples])
    assert len(samples) > 100 and np.all(np.diff(seqs) % 65536 == 1)  # it kept sampling, none lost
    bad_command = [f for f in during if f.type is sf.FrameType.FAULT and f.payload.fault_code is FaultCode.BAD_COMMAND]
    assert [f.payload.detail for f in bad_command][-4:] == [0x07, 0x82, 0x03, 0x03]
    # every rejected segment counted: the fixture logs one BAD_FRAME event per rejection
    rejected = [line for line in board.log.of("E") if line[2] == 5]
    assert len(rejected) >= len(junk) // 300
    # the amplifier saw only what valid COMMANDs asked for: 250 mA, then 5000 clamped to 1000 mA, then 0
    assert {line[2] for line in board.log.of("A")} <= {0, 250, 1000}
    assert _limited(host.frames)


def _limited(frames) -> list:
    return [f for f in frames if f.type is sf.FrameType.SAMPLE and f.payload.flags & StatusFlag.CURRENT_LIMITED]


# ------------------------------------------------------------------ safety inputs through the fixture


@pytest.mark.parametrize("line, code", [("estop", FaultCode.EMERGENCY_STOP), ("ampfault", FaultCode.AMPLIFIER)])
def test_an_emergency_stop_or_amplifier_fault_ends_a_run_at_zero_amps(board, tmp_path, line, code):
    proc = subprocess.Popen([RIG, "run", "--json", "--backend", "serial", "--port", board.host_port,
                             "--duration", "20", "--schedule", "const:0.6", "--log-dir", str(tmp_path),
                             "--config", host_config(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        on = board.log.wait_for(lambda x: x[0] == "A" and x[2] == 600 and x[3] == 1, 30)
        assert on
        board.fixture(f"{line} 1")
        off = _fixture_off_after(board, on[1])
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert off
    summary = json.loads(out.strip().splitlines()[-1])
    assert proc.returncode != 0 and summary["stop_reason"] != "completed", summary
    assert code.name in json.dumps(summary["link"]), summary["link"]
    # held off until a HELLO finds the input clear
    host = RawHost(board.host_port)
    try:
        host.hello()
        host.frame(sf.command_frame(host.next_seq(), 300))
        host.pump(0.05)
        assert not [x for x in board.log.of("A") if x[1] > off[1] and x[3] == 1]
        board.fixture(f"{line} 0")
        time.sleep(0.05)
        host.hello()
        host.frame(sf.command_frame(host.next_seq(), 300))
        host.pump(0.05)
    finally:
        host.close()
    assert [x for x in board.log.of("A") if x[1] > off[1] and x[2] == 300 and x[3] == 1]


def test_make_qemu_prints_the_host_port_on_its_first_line():
    from firmware_build import FIRMWARE

    # -s: GNU make's own "Entering directory" line (printed for -C before any makefile is read) is off
    proc = subprocess.Popen(["make", "-s", "-C", str(FIRMWARE), "qemu"], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        first = proc.stdout.readline().decode()
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=10)
    assert first.startswith("char device redirected to /dev/pts/") and "serial0" in first, first
