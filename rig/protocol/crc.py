"""CRC-16/CCITT-FALSE, the checksum of every serial frame.

Parameters of the algorithm (the Rocksoft model): width 16, poly 0x1021, init 0xFFFF, no input or output
reflection, xorout 0x0000, check value 0x29B1. It is what most microcontroller CRC units and libraries
call "CRC-16-CCITT", so the firmware can use its hardware CRC peripheral.
"""

from __future__ import annotations

__all__ = ["crc16_ccitt"]

_POLY = 0x1021


def _make_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ _POLY) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


# One table lookup per byte instead of eight shifts: about 8x faster in pure Python.
_TABLE = _make_table()


def crc16_ccitt(data: bytes, initial: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE of ``data``.

    Parameters
    ----------
    data : bytes
        Bytes to checksum (any bytes-like object).
    initial : int, optional
        Start value, 0xFFFF for the standard CRC; pass a previous result to continue over a second chunk.

    Returns
    -------
    int
        The CRC, 0..0xFFFF.

    Examples
    --------
    >>> hex(crc16_ccitt(b"123456789"))
    '0x29b1'
    >>> crc16_ccitt(b"6789", initial=crc16_ccitt(b"12345")) == crc16_ccitt(b"123456789")
    True
    """
    crc = initial & 0xFFFF
    table = _TABLE
    for byte in data:
        crc = ((crc << 8) & 0xFFFF) ^ table[(crc >> 8) ^ byte]
    return crc
