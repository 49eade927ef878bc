"""Status flags and fault codes of the rig bridge, shared by the serial and the CAN protocols.

The bit values and codes are part of the wire format: both transports carry them unchanged, so a host
can treat samples from either the same way.
"""

from __future__ import annotations

import enum

__all__ = ["FaultCode", "StatusFlag"]


class StatusFlag(enum.IntFlag):
    """Status bits the bridge reports with every sample (one byte on the wire; bits 5-7 reserved)."""

    WATCHDOG_TRIPPED = 1
    """No valid command or heartbeat within the watchdog timeout: the output is forced to 0 A."""
    CURRENT_LIMITED = 2
    """The commanded current was clamped to the bridge's current limit."""
    SENSOR_FAULT = 4
    """An encoder reading is implausible (stuck or jumping)."""
    AMPLIFIER_FAULT = 8
    """The current amplifier reports a fault."""
    OUTPUT_ENABLED = 16
    """The amplifier output is enabled (current may flow)."""


class FaultCode(enum.IntEnum):
    """The latched fault the bridge reports in its status message (0 when none)."""

    NONE = 0
    WATCHDOG = 1
    SENSOR_STUCK = 2
    OVERCURRENT = 3
    AMPLIFIER = 4
    BAD_COMMAND = 5
