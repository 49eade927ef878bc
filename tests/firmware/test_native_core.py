"""The firmware's portable core (C, built for this machine) against the host's Python codec.

Every vector here comes from the Python side: the COBS vectors of the host's own tests, frames made with the
host's encoder, and the core's output read back with the host's streaming decoder. A C core that misread
docs/protocol.md differently from the host fails here.
"""

from __future__ import annotations

import importlib.util
import random
from pathlib import Path

import pytest
from firmware_build import BUILD, make, run_driver, wire

from sas_rig.rig.protocol import serial_frames as sf
from sas_rig.rig.protocol.cobs import cobs_decode, cobs_encode
from sas_rig.rig.protocol.crc import crc16_ccitt
from sas_rig.rig.protocol.errors import FrameError, FrameErrorReason
from sas_rig.rig.protocol.flags import FaultCode, StatusFlag

REASONS = list(FrameErrorReason)  # the C enum sas_rx_error is generated in this order


def _python_cobs_vectors():
    path = Path(__file__).resolve().parents[1] / "rig" / "protocol" / "test_cobs_crc.py"
    spec = importlib.util.spec_from_file_location("host_cobs_vectors", path)
    module = importlib.util.module_from_spec(spec)
    import sys

    sys.path.insert(0, str(path.parent))  # it imports crc_reference beside it
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(path.parent))
    return module.VECTORS


@pytest.fixture(scope="module")
def core() -> Path:
    make("native")
    return BUILD / "native" / "test_core"


def hello(seq=1):
    return "rx " + wire(sf.hello_frame(seq))


def command(ma, seq=2):
    return "rx " + wire(sf.command_frame(seq, ma))


def heartbeat(seq=3):
    return "rx " + wire(sf.heartbeat_frame(seq))


# ------------------------------------------------------------------ COBS and CRC


def test_cobs_on_the_host_tests_vectors(core):
    vectors = _python_cobs_vectors()
    script = [f"cobs_encode {d.hex()}" for d, _ in vectors] + [f"cobs_decode {e.hex()}" for _, e in vectors]
    answers = run_driver(core, script).answers
    n = len(vectors)
    assert [bytes.fromhex(a) for a in answers[:n]] == [e for _, e in vectors]
    assert [bytes.fromhex(a) for a in answers[n:]] == [d for d, _ in vectors]


def test_cobs_random_packets_match_the_host_both_ways(core):
    rng = random.Random(5)
    packets = []
    for _ in range(300):
        n = rng.choice([0, 1, 2, 10, 253, 254, 255, 300, 600])
        zero_rate = rng.choice([0.0, 0.01, 0.3, 0.9])
        packets.append(bytes(0 if rng.random() < zero_rate else rng.randrange(1, 256) for _ in range(n)))
    script = [f"cobs_encode {p.hex()}" for p in packets] + [f"cobs_decode {cobs_encode(p).hex()}" for p in packets]
    answers = run_driver(core, script).answers
    assert [bytes.fromhex(a) for a in answers[:300]] == [cobs_encode(p) for p in packets]
    assert [bytes.fromhex(a) for a in answers[300:]] == packets


@pytest.mark.parametrize("encoded", ["", "00", "02110001", "0311", "051122", "0211ff01"])
def test_cobs_rejects_what_the_host_rejects(core, encoded):
    with pytest.raises(FrameError):
        cobs_decode(bytes.fromhex(encoded))
    assert run_driver(core, [f"cobs_decode {encoded}"]).answers == ["error"]


def test_crc16_check_value_and_random_data(core):
    rng = random.Random(7)
    data = [b"123456789", b""] + [rng.randbytes(rng.randrange(1, 40)) for _ in range(200)]
    answers = run_driver(core, [f"crc {d.hex()}" for d in data]).answers
    assert answers[0] == "29b1"
    assert [int(a, 16) for a in answers] == [crc16_ccitt(d) for d in data]


# ------------------------------------------------------------------ frames


def _random_payload(cls, rng):
    values = []
    for code in cls.STRUCT.format[1:]:
        lo, hi = {"B": (0, 255), "H": (0, 65535), "I": (0, 2**32 - 1), "h": (-32768, 32767),
                  "i": (-2**31, 2**31 - 1)}[code]
        values.append(rng.choice([lo, hi, 0, rng.randint(lo, hi)]))
    return cls(*values)


def test_every_frame_type_encodes_to_the_hosts_bytes(core):
    rng = random.Random(11)
    frames = []
    for cls in sf.PAYLOAD_TYPES.values():
        for _ in range(40):
            frames.append(sf.make_frame(_random_payload(cls, rng), rng.randrange(65536),
                                        rng.choice([0, 2**32 - 1, rng.randrange(2**32)])))
    script = [f"encode {f.type.value} {f.seq} {f.device_time_us} {f.payload.pack().hex() or '-'}" for f in frames]
    answers = run_driver(core, script).answers
    assert [bytes.fromhex(a) for a in answers] == [sf.encode_frame(f) for f in frames]


def test_every_frame_type_decodes_to_the_hosts_fields(core):
    rng = random.Random(12)
    frames = [sf.make_frame(_random_payload(cls, rng), rng.randrange(65536), rng.randrange(2**32))
              for cls in sf.PAYLOAD_TYPES.values() for _ in range(30)]
    answers = run_driver(core, [f"decode {sf.encode_frame(f)[:-1].hex()}" for f in frames]).answers
    for frame, answer in zip(frames, answers, strict=True):
        ok, type_, seq, time_us, *payload = answer.split()
        assert ok == "ok"
        assert (int(type_), int(seq), int(time_us)) == (frame.type, frame.seq, frame.device_time_us)
        assert bytes.fromhex(payload[0] if payload else "") == frame.payload.pack()


def _segment(body: bytes) -> str:
    return cobs_encode(body).hex()


def _body(version, type_, payload, seq=5, time_us=6):
    head = sf.HEADER.pack(version, type_, seq, time_us) + payload
    return head + sf.CRC.pack(crc16_ccitt(head))


@pytest.mark.parametrize("body, reason", [
    (_body(1, 0x03, b"\x10\x00")[:-1] + b"\x77", FrameErrorReason.BAD_CRC),
    (_body(2, 0x03, b"\x10\x00"), FrameErrorReason.BAD_VERSION),
    (_body(1, 0x07, b""), FrameErrorReason.UNKNOWN_TYPE),
    (_body(1, 0x03, b"\x10"), FrameErrorReason.BAD_LENGTH),
    (_body(1, 0x82, bytes(11)), FrameErrorReason.BAD_LENGTH),
    (b"\x01\x03\x00\x00\x00\x00\x00\x00\x00", FrameErrorReason.TOO_SHORT),
])
def test_rejections_name_the_hosts_reason(core, body, reason):
    with pytest.raises(FrameError) as info:
        sf.decode_body(body)
    assert info.value.reason is reason  # the host agrees on the reason
    (answer,) = run_driver(core, [f"decode {_segment(body)}"]).answers
    word, code, _ = answer.split()
    assert word == "error" and REASONS[int(code)] is reason


# ------------------------------------------------------------------ the bridge's behaviour


def test_boot_is_zero_amps_with_the_output_off_and_hello_reports_the_rig(core):
    out = run_driver(core, ["state", hello(), "state"])
    assert out.amp[0] == (0, False, 0)  # the very first thing the core tells the amplifier
    assert out.states[0]["enabled"] == 0 and out.states[0]["applied"] == 0
    reply, status = out.frames()
    assert reply.type is sf.FrameType.HELLO_REPLY
    assert reply.payload == sf.HelloReplyPayload(protocol_version=sf.PROTOCOL_VERSION, firmware_version=0x0100,
                                                 encoder_counts_per_rev=4096, drum_counts_per_rev=4096,
                                                 current_limit_ma=1000, watchdog_timeout_ms=50)
    assert status.type is sf.FrameType.STATUS and status.payload.current_cmd_ma == 0
    assert not status.payload.flags & StatusFlag.OUTPUT_ENABLED


def test_samples_carry_the_encoders_the_time_and_their_own_counter(core):
    out = run_driver(core, ["arm -123456", "drum 77", "meas -5", "time 1000", "tick", "arm 2147483647",
                            "advance 1000", "tick", hello(), "advance 1000", "tick"])
    samples = [f for f in out.frames() if f.type is sf.FrameType.SAMPLE]
    assert [(s.payload.arm_count, s.payload.drum_count, s.payload.current_meas_ma) for s in samples] == [
        (-123456, 77, -5), (2**31 - 1, 77, -5), (2**31 - 1, 77, -5)]
    assert [s.device_time_us for s in samples] == [1000, 2000, 3000]
    # the HELLO_REPLY and STATUS between them do not make a gap in the samples' counter
    assert [s.seq for s in samples] == [1, 2, 3]


def test_commands_are_clamped_to_the_limit_and_flagged(core):
    out = run_driver(core, [hello(), command(500), "tick", command(5000, seq=3), "tick", "state", "counters"])
    assert [(ma, en) for ma, en, _ in out.amp[1:]] == [(500, True), (1000, True)]
    samples = [f for f in out.frames() if f.type is sf.FrameType.SAMPLE]
    assert not samples[0].payload.flags & StatusFlag.CURRENT_LIMITED
    assert samples[1].payload.flags & StatusFlag.CURRENT_LIMITED
    assert samples[1].payload.flags & StatusFlag.OUTPUT_ENABLED
    assert out.states[-1]["applied"] == 1000 and out.counters[-1]["commands_clamped"] == 1


def test_watchdog_trips_after_the_timeout_with_a_fault_and_only_a_command_re_enables(core):
    script = ["time 0", hello(), command(700), "ticks 50 1000", "state", "ticks 1 1000", "state",
              heartbeat(), "ticks 1 1000", "state", command(300, seq=9), "state", "counters"]
    out = run_driver(core, script)
    before, after, after_heartbeat, after_command = out.states
    assert before["enabled"] == 1 and before["tripped"] == 0  # 50 ms of silence is still within the timeout
    assert after["tripped"] == 1 and after["applied"] == 0 and after["enabled"] == 0
    assert after_heartbeat["tripped"] == 1 and after_heartbeat["enabled"] == 0
    assert after_command["tripped"] == 0 and after_command["applied"] == 300
    assert out.amp[-2:] == [(0, False, 51000), (300, True, 52000)]
    frames = out.frames()
    faults = [f for f in frames if f.type is sf.FrameType.FAULT]
    assert [(f.payload.fault_code, f.payload.detail, f.device_time_us) for f in faults] == [
        (FaultCode.WATCHDOG, 51, 51000)]
    tripped = [f for f in frames if f.type is sf.FrameType.SAMPLE and f.payload.flags & StatusFlag.WATCHDOG_TRIPPED]
    assert tripped[0].device_time_us == 51000
    statuses = [f for f in frames if f.type is sf.FrameType.STATUS and f.device_time_us == 51000]
    assert statuses and statuses[0].payload.fault_code is FaultCode.WATCHDOG
    assert out.counters[-1]["watchdog_trips"] == 1


def test_no_watchdog_before_the_first_command_of_a_session(core):
    out = run_driver(core, [hello(), "ticks 500 1000", "state", command(100), "ticks 40 1000", hello(seq=5),
                            "ticks 500 1000", "state"])
    assert all(s["tripped"] == 0 for s in out.states)
    assert not [f for f in out.frames() if f.type is sf.FrameType.FAULT]


def _bad(type_, payload=b"", version=1):
    return "rx " + (cobs_encode(_body(version, type_, payload)) + b"\x00").hex()


@pytest.mark.parametrize("bad, detail", [
    (_bad(0x07), 0x07), (_bad(0x82, bytes(12)), 0x82), (_bad(0x03, b"\x10"), 0x03), (_bad(0x03, b"\x10\x00", 2), 0x03),
])
def test_good_crc_but_not_a_host_frame_is_answered_bad_command_and_changes_nothing(core, bad, detail):
    out = run_driver(core, [hello(), command(200), "time 40000", bad, "time 60000", "tick", "state", "counters"])
    faults = [f for f in out.frames() if f.type is sf.FrameType.FAULT]
    assert (faults[0].payload.fault_code, faults[0].payload.detail) == (FaultCode.BAD_COMMAND, detail)
    assert faults[0].device_time_us == 40000
    # it did not feed the watchdog: 60 ms after the last valid COMMAND the output is off
    assert out.states[-1]["tripped"] == 1 and out.states[-1]["applied"] == 0
    assert out.counters[-1]["bad_commands"] == 1
    assert [ma for ma, _, _ in out.amp] == [0, 200, 0]


def test_a_stream_cut_anywhere_gives_the_same_result(core):
    stream = b"".join(sf.encode_frame(f) for f in (
        sf.hello_frame(1), sf.command_frame(2, 300), sf.heartbeat_frame(3), sf.command_frame(4, 2000)))
    scripts = [["rx " + stream.hex(), "tick", "state", "counters"]]
    for cut in range(1, len(stream)):
        scripts.append(["rx " + stream[:cut].hex(), "rx " + stream[cut:].hex(), "tick", "state", "counters"])
    results = [run_driver(core, s) for s in scripts[:1]]
    whole = results[0]
    assert whole.states[-1]["applied"] == 1000 and whole.counters[-1]["frames_ok"] == 4
    # one process for all the cuts: each script starts from "init"
    joined = []
    for s in scripts[1:]:
        joined += ["init", *s]
    out = run_driver(core, joined)
    assert len(out.states) == len(stream) - 1
    assert all(s == whole.states[-1] for s in out.states)
    assert all(c == whole.counters[-1] for c in out.counters)


def test_garbage_between_frames_is_counted_and_the_next_frame_is_taken(core):
    oversize = bytes(range(1, 101))  # 100 non-zero bytes: longer than any frame
    stream = (b"\x00\x00" + oversize + b"\x00" + sf.encode_frame(sf.hello_frame(1)) + b"\x13\x37\x00"
              + sf.encode_frame(sf.command_frame(2, 400)))
    out = run_driver(core, ["rx " + stream.hex(), "state", "counters"])
    counters = out.counters[-1]
    assert counters["oversize"] == 1 and counters["frames_ok"] == 2
    assert counters["bad_cobs"] + counters["too_short"] + counters["bad_crc"] == 1
    assert out.states[-1]["applied"] == 400


def test_a_full_uart_drops_whole_frames(core):
    out = run_driver(core, ["txcap 60", hello(), "tick", "tick", "tick", "counters"])
    frames = out.frames()  # nothing cut: the host's decoder rejects no byte
    assert [f.type for f in frames] == [sf.FrameType.HELLO_REPLY, sf.FrameType.STATUS]
    assert out.counters[-1]["tx_dropped"] == 3


@pytest.mark.parametrize("line, code, detail", [
    ("estop 1", FaultCode.EMERGENCY_STOP, 0),
    ("ampfault 1", FaultCode.AMPLIFIER, 0),
    ("meas 2000", FaultCode.OVERCURRENT, 2000),
])
def test_safety_inputs_force_zero_amps_until_a_hello_finds_them_clear(core, line, code, detail):
    clear = {"estop 1": "estop 0", "ampfault 1": "ampfault 0", "meas 2000": "meas 0"}[line]
    script = [hello(), command(800), "tick", line, "advance 1000", "tick", "state", command(900, seq=3),
              "state", hello(seq=4), "state", clear, "advance 1000", "tick", hello(seq=5), command(600, seq=6),
              "state", "counters"]
    if code is FaultCode.OVERCURRENT:  # the measurement is back to normal at the next tick
        script = [hello(), command(800), "tick", line, "advance 1000", "tick", "state", "meas 0",
                  command(900, seq=3), "state", hello(seq=4), command(600, seq=6), "state", "counters"]
    out = run_driver(core, script)
    held = out.states[0]
    assert held["applied"] == 0 and held["enabled"] == 0 and held["hold"] == code
    assert held["status"] & StatusFlag.AMPLIFIER_FAULT
    assert out.states[1]["applied"] == 0  # a command cannot bring the output back
    if code is not FaultCode.OVERCURRENT:
        assert out.states[2]["applied"] == 0 and out.states[2]["hold"] == code  # a HELLO while still active
    assert out.states[-1]["applied"] == 600 and out.states[-1]["hold"] == 0
    faults = [f for f in out.frames() if f.type is sf.FrameType.FAULT]
    assert (faults[0].payload.fault_code, faults[0].payload.detail) == (code, detail)
    assert (0, False) in [(ma, en) for ma, en, _ in out.amp[2:]]
    assert out.counters[-1]["commands_refused"] >= 1


def test_a_build_for_another_rig_reports_and_enforces_its_own_constants(tmp_path):
    """rig_config.h's -D overrides (another encoder, another amplifier) reach HELLO_REPLY and the clamp."""
    import shutil
    import subprocess

    from firmware_build import FIRMWARE

    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler")
    binary = tmp_path / "test_core_other_rig"
    sources = [FIRMWARE / "core" / f for f in ("cobs.c", "crc16.c", "frames.c", "bridge.c")]
    subprocess.run([cc, "-std=c11", "-Wall", "-Wextra", "-Werror", "-O2", "-DSAS_ENCODER_COUNTS_PER_REV=2000u",
                    "-DSAS_DRUM_COUNTS_PER_REV=500u", "-DSAS_CURRENT_LIMIT_MA=800u", "-DSAS_WATCHDOG_TIMEOUT_MS=20u",
                    f"-I{FIRMWARE / 'core'}", f"-I{FIRMWARE / 'boards' / 'native'}", *map(str, sources),
                    str(FIRMWARE / "boards" / "native" / "hal_native.c"), str(FIRMWARE / "tests" / "test_core.c"),
                    "-o", str(binary)], check=True, capture_output=True, timeout=120)
    out = run_driver(binary, ["time 0", hello(), command(5000), "ticks 20 1000", "state", "ticks 1 1000", "state"])
    reply = out.frames()[0].payload
    assert (reply.encoder_counts_per_rev, reply.drum_counts_per_rev, reply.current_limit_ma,
            reply.watchdog_timeout_ms) == (2000, 500, 800, 20)
    assert out.states[0]["applied"] == 800  # clamped to this rig's limit
    assert out.states[1]["tripped"] == 1  # its 20 ms watchdog, not the default 50


def test_a_megabyte_of_random_bytes_is_rejected_as_the_host_rejects_it_and_never_moves_the_current(core):
    # The volume of the flood lives here, where the core takes it at full speed; the QEMU test sends the
    # real binary a smaller one through the emulated UART. The same stream goes through the host's own
    # streaming decoder: every reason's count must be the host's, segment for segment.
    rng = random.Random(3)
    stream = bytearray(sf.encode_frame(sf.hello_frame(1)) + sf.encode_frame(sf.command_frame(2, 250)))
    script = ["rx " + stream.hex(), "tick"]
    seq = 3
    junk = rng.randbytes(1 << 20)
    for k in range(0, len(junk), 1 << 15):
        chunk = junk[k:k + (1 << 15)] + b"\x00" + sf.encode_frame(sf.heartbeat_frame(seq))
        seq += 1
        stream += chunk
        script += ["rx " + chunk.hex(), "advance 1000", "tick"]  # heartbeats keep the watchdog fed
    tail = sf.encode_frame(sf.command_frame(seq, 5000))  # above the limit: clamped
    stream += tail
    script += ["rx " + tail.hex(), "tick", "state", "counters"]
    out = run_driver(core, script)
    host = sf.FrameDecoder()
    frames = host.feed(bytes(stream))
    counters = out.counters[-1]
    assert sum(host.errors.values()) > (1 << 20) // 300  # the flood was a flood
    for reason in REASONS:
        assert counters[reason.value] == host.errors[reason], (reason, counters[reason.value], host.errors[reason])
    assert counters["frames_ok"] == host.frames_ok == len(frames)
    # the amplifier saw only what valid COMMANDs asked for: 250 mA, then 5000 clamped to the limit
    assert {ma for ma, _, _ in out.amp} <= {0, 250, 1000} and out.amp[-1][0] == 1000
    assert counters["watchdog_trips"] == 0 and counters["commands_clamped"] == 1
    assert out.states[-1]["applied"] == 1000
