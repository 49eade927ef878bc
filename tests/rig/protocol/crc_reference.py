"""CRC-8/SAE-J1850 bit by bit, written from the algorithm's definition (poly 0x1D, init 0xFF, xorout 0xFF,
not reflected) and independent of the codec's table: the tests' yardstick for CAN checksums."""

from __future__ import annotations


def reference_crc8(data: bytes) -> int:
    """CRC-8/SAE-J1850 of ``data``, one bit at a time."""
    crc = 0xFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF
