"""The checksums of the two transports: CRC-16/CCITT-FALSE for serial frames, CRC-8/SAE-J1850 for CAN.

Parameters of the algorithms (the Rocksoft model), neither reflected in or out:

* CRC-16/CCITT-FALSE: width 16, poly 0x1021, init 0xFFFF, xorout 0x0000, check value 0x29B1. It is what
  most microcontroller CRC units and libraries call "CRC-16-CCITT", so the firmware can use its hardware
  CRC peripheral.
* CRC-8/SAE-J1850: width 8, poly 0x1D, init 0xFF, xorout 0xFF, check value 0x4B; the CRC of AUTOSAR's
  end-to-end protection, which CAN tools and bridge firmware libraries implement.
"""

from __future__ import annotations

__all__ = ["crc16_ccitt", "crc8_sae_j1850"]

_POLY16 = 0x1021
_POLY8 = 0x1D


def _make_table16() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ _POLY16) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


def _make_nibble_table8() -> tuple[int, ...]:
    table = []
    for nibble in range(16):
        crc = nibble << 4
        for _ in range(4):
            crc = ((crc << 1) ^ _POLY8) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


# One table lookup per byte instead of eight shifts: about 8x faster in pure Python.
_TABLE16 = _make_table16()
# Sixteen entries, two lookups per byte: small enough to copy into the bridge firmware verbatim.
_TABLE8 = _make_nibble_table8()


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
    table = _TABLE16
    for byte in data:
        crc = ((crc << 8) & 0xFFFF) ^ table[(crc >> 8) ^ byte]
    return crc


def crc8_sae_j1850(data: bytes) -> int:
    """CRC-8/SAE-J1850 of ``data``.

    Parameters
    ----------
    data : bytes
        Bytes to checksum (any bytes-like object).

    Returns
    -------
    int
        The CRC, 0..0xFF.

    Examples
    --------
    >>> hex(crc8_sae_j1850(b"123456789"))
    '0x4b'
    """
    crc = 0xFF
    table = _TABLE8
    for byte in data:
        crc ^= byte
        crc = ((crc << 4) & 0xFF) ^ table[crc >> 4]
        crc = ((crc << 4) & 0xFF) ^ table[crc >> 4]
    return crc ^ 0xFF
