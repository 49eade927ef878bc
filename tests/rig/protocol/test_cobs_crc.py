"""COBS and CRC-16/CCITT-FALSE against published vectors and independent references."""

from __future__ import annotations

import binascii
import doctest

import pytest
from hypothesis import given
from hypothesis import strategies as st

from models.errors import RigError
from rig.protocol import cobs, crc
from rig.protocol.cobs import FrameError, FrameErrorReason, cobs_decode, cobs_encode
from rig.protocol.crc import crc16_ccitt

RUN_01_FE = bytes(range(0x01, 0xFF))  # 254 non-zero bytes
RUN_01_FF = bytes(range(0x01, 0x100))  # 255 non-zero bytes
RUN_02_FF = bytes(range(0x02, 0x100))  # 254
RUN_03_FF = bytes(range(0x03, 0x100))  # 253

# (decoded, encoded) from Wikipedia's COBS examples; where a packet ends in a full 254-byte run the
# encoding is the paper's (Cheshire and Baker's reference code), which adds a final 01 code.
VECTORS = [
    (b"", b"\x01"),
    (b"\x00", b"\x01\x01"),
    (b"\x00\x00", b"\x01\x01\x01"),
    (b"\x00\x11\x00", b"\x01\x02\x11\x01"),
    (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
    (b"\x11\x22\x33\x44", b"\x05\x11\x22\x33\x44"),
    (b"\x11\x00\x00\x00", b"\x02\x11\x01\x01\x01"),
    (RUN_01_FE, b"\xff" + RUN_01_FE + b"\x01"),
    (b"\x00" + RUN_01_FE, b"\x01\xff" + RUN_01_FE + b"\x01"),
    (RUN_01_FF, b"\xff" + RUN_01_FE + b"\x02\xff"),
    (RUN_02_FF + b"\x00", b"\xff" + RUN_02_FF + b"\x01\x01"),
    (RUN_03_FF + b"\x00\x01", b"\xfe" + RUN_03_FF + b"\x02\x01"),
]


@pytest.mark.parametrize("decoded, encoded", VECTORS)
def test_cobs_encode_known_vectors(decoded, encoded):
    assert cobs_encode(decoded) == encoded


@pytest.mark.parametrize("decoded, encoded", VECTORS)
def test_cobs_decode_known_vectors(decoded, encoded):
    assert cobs_decode(encoded) == decoded


@pytest.mark.parametrize("decoded, encoded", [
    (RUN_01_FE, b"\xff" + RUN_01_FE),
    (b"\x00" + RUN_01_FE, b"\x01\xff" + RUN_01_FE),
])
def test_cobs_decode_accepts_the_form_without_final_code(decoded, encoded):
    # Wikipedia's encoders drop the final 01 after a full run; firmware may use either.
    assert cobs_decode(encoded) == decoded


@pytest.mark.parametrize("encoded", [
    b"",                   # the shortest encoding is one code byte
    b"\x00",               # a delimiter inside a packet
    b"\x02\x11\x00\x01",
    b"\x03\x11",           # code points past the end
    b"\x05\x11\x22",
    b"\x02\x11\xff\x01",   # 0xFF run cut short
])
def test_cobs_decode_rejects_malformed(encoded):
    with pytest.raises(FrameError) as info:
        cobs_decode(encoded)
    assert info.value.reason is FrameErrorReason.BAD_COBS
    assert isinstance(info.value, RigError) and isinstance(info.value, ValueError)


@given(st.binary(max_size=1200))
def test_cobs_round_trip_and_no_zero(data):
    encoded = cobs_encode(data)
    assert 0 not in encoded
    assert len(data) + 1 <= len(encoded) <= len(data) + 1 + len(data) // 254
    assert cobs_decode(encoded) == data


@given(st.lists(st.sampled_from([b"\x00", b"\x01", b"\xff", bytes(300), b"\x07" * 254, b"\x08" * 253]),
                max_size=8).map(b"".join))
def test_cobs_round_trip_near_run_boundaries(data):
    assert cobs_decode(cobs_encode(data)) == data


@given(st.binary(max_size=600))
def test_cobs_decode_of_arbitrary_bytes_only_raises_frame_error(data):
    try:
        decoded = cobs_decode(data)
    except FrameError as error:
        assert error.reason is FrameErrorReason.BAD_COBS
    else:
        # Every packet spends at least its first byte on a code.
        assert isinstance(decoded, bytes) and len(decoded) <= len(data) - 1


def test_crc_check_value():
    assert crc16_ccitt(b"123456789") == 0x29B1


def test_crc_of_empty_is_init():
    assert crc16_ccitt(b"") == 0xFFFF


@given(st.binary(max_size=300))
def test_crc_matches_binascii_crc_hqx(data):
    # binascii.crc_hqx is the same non-reflected 0x1021 CRC; seeded with 0xFFFF it is CCITT-FALSE.
    assert crc16_ccitt(data) == binascii.crc_hqx(data, 0xFFFF)


@given(st.binary(max_size=100), st.binary(max_size=100))
def test_crc_continues_over_chunks(a, b):
    assert crc16_ccitt(b, initial=crc16_ccitt(a)) == crc16_ccitt(a + b)


@pytest.mark.parametrize("module", [cobs, crc])
def test_module_doctests(module):
    result = doctest.testmod(module)
    assert result.attempted > 0 and result.failed == 0
