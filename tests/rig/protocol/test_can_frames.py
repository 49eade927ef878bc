"""CAN codec of the rig bridge: the DBC, the CRC, byte layouts, round trips and a virtual bus."""

from __future__ import annotations

import itertools
import math
import uuid
from pathlib import Path

import can
import cantools
import pytest
from hypothesis import given
from hypothesis import strategies as st

import rig.protocol
from models.errors import RigError
from rig.protocol.can_frames import (
    CanFrameError, CanFrameErrorReason, CommandFrame, CounterTracker, HeartbeatFrame, SampleAuxFrame,
    SampleFrame, StatusFrame, crc8_sae_j1850, decode_message, encode_command, encode_frame,
    encode_heartbeat, encode_sample, encode_sample_aux, encode_status,
)
from rig.protocol.flags import FaultCode, StatusFlag

DBC_PATH = Path(rig.protocol.__file__).with_name("sas_rig.dbc")
EXPECTED_IDS = {"SAS_COMMAND": 0x100, "SAS_HEARTBEAT": 0x101, "SAS_SAMPLE": 0x200,
                "SAS_SAMPLE_AUX": 0x201, "SAS_STATUS": 0x210}


def reference_crc8(data: bytes) -> int:
    """Bit-by-bit CRC-8/SAE-J1850, written from the definition, independent of the codec's table."""
    crc = 0xFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def with_crc(frame_id: int, seven: bytes) -> bytes:
    return seven + bytes([reference_crc8(seven + bytes([frame_id & 0xFF]))])


# ------------------------------------------------------------------------------------------------ DBC
def test_dbc_has_exactly_the_five_messages_of_8_bytes_with_their_ids():
    db = cantools.database.load_file(DBC_PATH, strict=True)
    assert {m.name: m.frame_id for m in db.messages} == EXPECTED_IDS
    for message in db.messages:
        assert message.length == 8
        assert not message.is_extended_frame
        assert all(s.byte_order == "little_endian" for s in message.signals)
        assert all(s.comment for s in message.signals), message.name
        assert message.cycle_time is not None


def test_dbc_signal_widths_scaling_and_fault_table():
    db = cantools.database.load_file(DBC_PATH)
    cmd = db.get_message_by_name("SAS_COMMAND").get_signal_by_name("CurrentCmd")
    assert (cmd.length, cmd.is_signed, cmd.scale, cmd.unit) == (16, False, 0.001, "A")
    sample = db.get_message_by_name("SAS_SAMPLE")
    assert (sample.get_signal_by_name("ArmCount").length, sample.get_signal_by_name("ArmCount").is_signed) \
        == (24, True)
    assert sample.get_signal_by_name("CurrentMeas").is_signed
    assert db.get_message_by_name("SAS_SAMPLE_AUX").get_signal_by_name("DeviceTime").unit == "us"
    assert db.get_message_by_name("SAS_STATUS").get_signal_by_name("WatchdogTimeout").unit == "ms"
    fault = db.get_message_by_name("SAS_STATUS").get_signal_by_name("Fault")
    assert {int(k): str(v) for k, v in fault.choices.items()} == {
        0: "NONE", 1: "WATCHDOG", 2: "SENSOR_STUCK", 3: "OVERCURRENT", 4: "AMPLIFIER", 5: "BAD_COMMAND"}
    assert db.get_message_by_name("SAS_COMMAND").cycle_time == 1
    assert db.get_message_by_name("SAS_STATUS").cycle_time == 100


def test_commands_win_arbitration_over_samples():
    assert max(EXPECTED_IDS["SAS_COMMAND"], EXPECTED_IDS["SAS_HEARTBEAT"]) < min(
        EXPECTED_IDS["SAS_SAMPLE"], EXPECTED_IDS["SAS_SAMPLE_AUX"], EXPECTED_IDS["SAS_STATUS"])


# ------------------------------------------------------------------------------------------------ CRC
def test_crc8_check_value():
    assert crc8_sae_j1850(b"123456789") == 0x4B


@pytest.mark.parametrize(("data", "crc"), [
    # AUTOSAR SWS CRC Library, CRC8 (SAE-J1850) test vectors.
    (bytes([0x00, 0x00, 0x00, 0x00]), 0x59),
    (bytes([0xF2, 0x01, 0x83]), 0x37),
    (bytes([0x0F, 0xAA, 0x00, 0x55]), 0x79),
    (bytes([0x00, 0xFF, 0x55, 0x11]), 0xB8),
    (bytes([0x33, 0x22, 0x55, 0xAA, 0xBB, 0xCC, 0xDD, 0xEE, 0xFF]), 0xCB),
    (bytes([0x92, 0x6B, 0x55]), 0x8C),
    (bytes([0xFF, 0xFF, 0xFF, 0xFF]), 0x74),
])
def test_crc8_autosar_vectors(data, crc):
    assert crc8_sae_j1850(data) == crc
    assert reference_crc8(data) == crc


@given(st.binary(max_size=64))
def test_crc8_matches_bitwise_definition(data):
    assert crc8_sae_j1850(data) == reference_crc8(data)


# --------------------------------------------------------------------------------------- byte layouts
def test_command_layout_by_hand():
    msg = encode_command(0.5, counter=3)
    assert msg.arbitration_id == 0x100 and not msg.is_extended_id and msg.dlc == 8
    # 500 mA = 0x01F4 little-endian, Enable in byte 2 bit 0, counter in byte 6, CRC over 7 bytes + 0x00.
    assert bytes(msg.data) == with_crc(0x100, bytes([0xF4, 0x01, 0x01, 0, 0, 0, 0x03]))
    assert bytes(msg.data)[7] == 0x13


def test_disabled_command_and_heartbeat_layout_by_hand():
    assert bytes(encode_command(0.5, counter=3, enable=False).data) == \
        with_crc(0x100, bytes([0xF4, 0x01, 0x00, 0, 0, 0, 0x03]))
    assert bytes(encode_heartbeat(9).data) == with_crc(0x101, bytes([0, 0, 0, 0, 0, 0, 0x09]))


def test_sample_layout_by_hand():
    msg = encode_sample(-2, -0.001, StatusFlag.CURRENT_LIMITED | StatusFlag.OUTPUT_ENABLED, 15)
    # -2 in 24-bit two's complement, -1 mA in 16 bits, flags 0x02 | 0x10.
    assert bytes(msg.data) == with_crc(0x200, bytes([0xFE, 0xFF, 0xFF, 0xFF, 0xFF, 0x12, 0x0F]))


def test_sample_aux_layout_by_hand():
    msg = encode_sample_aux(0x123456, 0xABCDEF, 7)
    assert bytes(msg.data) == with_crc(0x201, bytes([0x56, 0x34, 0x12, 0xEF, 0xCD, 0xAB, 0x07]))


def test_status_layout_by_hand():
    msg = encode_status(StatusFlag.WATCHDOG_TRIPPED, FaultCode.WATCHDOG, 1.0, 4096, 50, 5)
    # 1000 mA = 0x03E8, 4096 = 0x1000, 50 ms = 0x32, counter 5 low nibble and fault 1 high nibble of byte 6.
    assert bytes(msg.data) == with_crc(0x210, bytes([0x01, 0xE8, 0x03, 0x00, 0x10, 0x32, 0x15]))


def test_current_rounds_to_the_nearest_milliamp():
    assert bytes(encode_command(0.0014, 0).data)[:2] == bytes([0x01, 0x00])
    assert bytes(encode_command(0.0016, 0).data)[:2] == bytes([0x02, 0x00])
    assert decode_message(encode_command(0.0016, 0)).current_a == 0.002


# ---------------------------------------------------------------------------------------- round trips
mA = st.integers(0, 65535)
counters = st.integers(0, 15)
counts24 = st.integers(-(2 ** 23), 2 ** 23 - 1)
status_bytes = st.integers(0, 255).map(StatusFlag)

amps = mA.map(lambda m: m / 1000)
signed_amps = st.integers(-32768, 32767).map(lambda m: m / 1000)

frames = st.one_of(
    st.builds(CommandFrame, current_a=amps, enable=st.booleans(), counter=counters),
    st.builds(HeartbeatFrame, counter=counters),
    st.builds(SampleFrame, arm_count=counts24, current_meas_a=signed_amps, status=status_bytes,
              counter=counters),
    st.builds(SampleAuxFrame, drum_count=counts24, device_time_us=st.integers(0, 2 ** 24 - 1),
              counter=counters),
    st.builds(StatusFrame, status=status_bytes, fault=st.sampled_from(FaultCode), current_cmd_a=amps,
              encoder_counts_per_rev=st.integers(1, 65535), watchdog_timeout_ms=st.integers(1, 255),
              counter=counters),
)


@given(mA, counters, st.booleans())
def test_command_round_trip(milliamps, counter, enable):
    frame = decode_message(encode_command(milliamps / 1000, counter, enable))
    assert frame == CommandFrame(current_a=milliamps / 1000, enable=enable, counter=counter)


@given(counters)
def test_heartbeat_round_trip(counter):
    assert decode_message(encode_heartbeat(counter)) == HeartbeatFrame(counter)


@given(counts24, st.integers(-32768, 32767), st.integers(0, 255), counters)
def test_sample_round_trip(arm, milliamps, status, counter):
    frame = decode_message(encode_sample(arm, milliamps / 1000, status, counter))
    assert frame == SampleFrame(arm, milliamps / 1000, StatusFlag(status), counter)
    assert isinstance(frame.status, StatusFlag)


@given(counts24, st.integers(0, 2 ** 24 - 1), counters)
def test_sample_aux_round_trip(drum, time_us, counter):
    assert decode_message(encode_sample_aux(drum, time_us, counter)) == SampleAuxFrame(drum, time_us, counter)


@given(st.integers(0, 255), st.sampled_from(FaultCode), mA, st.integers(1, 65535), st.integers(1, 255),
       counters)
def test_status_round_trip(status, fault, milliamps, cpr, timeout, counter):
    frame = decode_message(encode_status(status, fault, milliamps / 1000, cpr, timeout, counter))
    assert frame == StatusFrame(StatusFlag(status), fault, milliamps / 1000, cpr, timeout, counter)
    assert isinstance(frame.fault, FaultCode)


@given(frames)
def test_encode_frame_inverts_decode(frame):
    msg = encode_frame(frame)
    assert msg.dlc == 8 and len(msg.data) == 8 and not msg.is_extended_id
    assert decode_message(msg) == frame


# ----------------------------------------------------------------------------------------- bad frames
@given(frames, st.integers(0, 63))
def test_any_flipped_bit_is_a_bad_checksum(frame, bit):
    msg = encode_frame(frame)
    data = bytearray(msg.data)
    data[bit // 8] ^= 1 << (bit % 8)
    bad = can.Message(arbitration_id=msg.arbitration_id, data=data, is_extended_id=False)
    with pytest.raises(CanFrameError) as info:
        decode_message(bad)
    assert info.value.reason is CanFrameErrorReason.BAD_CHECKSUM


def test_payload_under_another_id_is_a_bad_checksum():
    data = encode_command(1.0, 4).data
    with pytest.raises(CanFrameError) as info:
        decode_message(can.Message(arbitration_id=0x101, data=data, is_extended_id=False))
    assert info.value.reason is CanFrameErrorReason.BAD_CHECKSUM


@pytest.mark.parametrize("length", [0, 7])
@pytest.mark.parametrize("frame_id", sorted(EXPECTED_IDS.values()))
def test_wrong_length_is_bad_length(frame_id, length):
    with pytest.raises(CanFrameError) as info:
        decode_message(can.Message(arbitration_id=frame_id, data=bytes(length), is_extended_id=False))
    assert info.value.reason is CanFrameErrorReason.BAD_LENGTH
    assert isinstance(info.value, RigError) and isinstance(info.value, ValueError)


def test_seven_byte_command_is_bad_length():
    data = bytes(encode_command(0.5, 3).data)[:7]
    with pytest.raises(CanFrameError) as info:
        decode_message(can.Message(arbitration_id=0x100, data=data, is_extended_id=False))
    assert info.value.reason is CanFrameErrorReason.BAD_LENGTH


@pytest.mark.parametrize("frame_id", [0x000, 0x0FF, 0x102, 0x1FF, 0x202, 0x211, 0x7FF])
def test_foreign_id_returns_none(frame_id):
    assert decode_message(can.Message(arbitration_id=frame_id, data=bytes(8), is_extended_id=False)) is None


def test_extended_id_with_our_number_is_not_ours():
    data = encode_command(0.5, 3).data
    assert decode_message(can.Message(arbitration_id=0x100, data=data, is_extended_id=True)) is None


def test_undefined_fault_code_is_kept_as_a_number():
    # Fault 9 in byte 6's high nibble, counter 0, with a correct checksum: a newer bridge's code.
    data = with_crc(0x210, bytes([0x00, 0x00, 0x00, 0x00, 0x10, 0x32, 0x90]))
    frame = decode_message(can.Message(arbitration_id=0x210, data=data, is_extended_id=False))
    assert frame.fault == 9 and not isinstance(frame.fault, FaultCode)
    assert frame.encoder_counts_per_rev == 4096 and frame.watchdog_timeout_ms == 50
    assert bytes(encode_frame(frame).data) == data


def test_remote_frame_with_our_id_is_a_decode_error():
    with pytest.raises(CanFrameError) as info:
        decode_message(can.Message(arbitration_id=0x200, is_remote_frame=True, dlc=8, is_extended_id=False))
    assert info.value.reason is CanFrameErrorReason.DECODE


@pytest.mark.parametrize(("build", "signal", "value"), [
    (lambda: encode_command(65.536, 0), "CurrentCmd", "65.536"),
    (lambda: encode_command(-0.01, 0), "CurrentCmd", "-0.01"),
    (lambda: encode_command(1.0, 16), "Counter", "16"),
    (lambda: encode_heartbeat(-1), "Counter", "-1"),
    (lambda: encode_sample(2 ** 23, 0.0, 0, 0), "ArmCount", "8388608"),
    (lambda: encode_sample(0, 32.768, 0, 0), "CurrentMeas", "32.768"),
    (lambda: encode_sample(0, 0.0, 256, 0), "Status", "256"),
    (lambda: encode_sample_aux(0, 2 ** 24, 0), "DeviceTime", "16777216"),
    (lambda: encode_status(0, FaultCode.NONE, 0.0, 0, 50, 0), "EncoderCountsPerRev", "0"),
    (lambda: encode_status(0, FaultCode.NONE, 0.0, 4096, 256, 0), "WatchdogTimeout", "256"),
    (lambda: encode_status(0, 16, 0.0, 4096, 50, 0), "Fault", "16"),
])
def test_out_of_range_value_names_signal_value_and_range(build, signal, value):
    with pytest.raises(CanFrameError) as info:
        build()
    assert info.value.reason is CanFrameErrorReason.OUT_OF_RANGE
    text = str(info.value)
    assert signal in text and value in text and ".." in text


@pytest.mark.parametrize("build", [
    lambda: encode_command(math.nan, 0),
    lambda: encode_command(math.inf, 0),
    lambda: encode_command(1.0, 2.5),
])
def test_non_finite_or_non_integer_values_are_rejected(build):
    with pytest.raises(CanFrameError) as info:
        build()
    assert info.value.reason is CanFrameErrorReason.OUT_OF_RANGE


# ------------------------------------------------------------------------------------ rolling counter
def test_counter_gap_of_three_reports_two_missed():
    tracker = CounterTracker()
    steps = [tracker.update(c) for c in (5, 6, 9, 10)]
    assert [s.missed for s in steps] == [0, 0, 2, 0]
    assert tracker.missed == 2 and tracker.duplicates == 0 and tracker.received == 4


def test_counter_wrap_is_not_a_gap():
    tracker = CounterTracker()
    for c in (13, 14, 15, 0, 1):
        assert tracker.update(c).missed == 0
    assert tracker.missed == 0


def test_counter_gap_across_the_wrap_and_duplicates():
    tracker = CounterTracker()
    tracker.update(14)
    assert tracker.update(1).missed == 2  # 15 and 0 lost
    step = tracker.update(1)
    assert step.duplicate and step.missed == 0
    assert (tracker.missed, tracker.duplicates) == (2, 1)
    tracker.reset()
    assert tracker.update(7).missed == 0 and tracker.missed == 0


def test_counter_rejects_values_outside_four_bits():
    with pytest.raises(CanFrameError):
        CounterTracker().update(16)


# -------------------------------------------------------------------------------------- virtual bus
def test_frames_cross_a_virtual_bus_and_decode_identically():
    channel = f"sas-test-{uuid.uuid4().hex}"
    sent = [encode_command(0.5, 3), encode_heartbeat(4),
            encode_sample(-1234, 0.731, StatusFlag.OUTPUT_ENABLED, 5), encode_sample_aux(42, 999_999, 5),
            encode_status(StatusFlag.OUTPUT_ENABLED, FaultCode.NONE, 0.731, 4096, 50, 6)]
    host = can.Bus(interface="virtual", channel=channel)
    bridge = can.Bus(interface="virtual", channel=channel)
    try:
        for msg in sent:
            host.send(msg)
        received = [bridge.recv(timeout=1.0) for _ in sent]
        assert bridge.recv(timeout=0.01) is None
    finally:
        host.shutdown()
        bridge.shutdown()
    assert all(msg is not None for msg in received)
    assert [m.arbitration_id for m in received] == [0x100, 0x101, 0x200, 0x201, 0x210]
    assert [decode_message(m) for m in received] == [decode_message(m) for m in sent]
    assert [bytes(m.data) for m in received] == [bytes(m.data) for m in sent]


def test_many_frames_in_sequence_keep_the_counter_in_order_over_the_bus():
    channel = f"sas-test-{uuid.uuid4().hex}"
    tx = can.Bus(interface="virtual", channel=channel)
    rx = can.Bus(interface="virtual", channel=channel)
    tracker = CounterTracker()
    try:
        for k in itertools.islice(itertools.count(), 40):
            if k != 20:  # one frame lost on the way
                tx.send(encode_heartbeat(k % 16))
        while (msg := rx.recv(timeout=0.05)) is not None:
            tracker.update(decode_message(msg).counter)
    finally:
        tx.shutdown()
        rx.shutdown()
    assert (tracker.received, tracker.missed, tracker.duplicates) == (39, 1, 0)
