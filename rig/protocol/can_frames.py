"""CAN frame codec of the rig bridge, protocol version 1 (pure functions, no bus I/O).

The frames are described by ``sas_rig.dbc`` beside this module and packed by cantools. On top of the DBC
this module adds what a DBC cannot say: the checksum, the rolling counter rules and typed frames.

Every frame is a classic CAN frame with an 11-bit ID and 8 data bytes. Byte 6 bits 0-3 hold a 4-bit
rolling counter and byte 7 a checksum: CRC-8/SAE-J1850 (width 8, poly 0x1D, init 0xFF, xorout 0xFF, no
reflection; check value 0x4B) over data bytes 0-6 followed by the low byte of the arbitration ID, so a
payload that lands under the wrong ID fails the check. See ``docs/protocol.md`` for the layout.

Examples
--------
>>> msg = encode_command(0.5, counter=3)
>>> hex(msg.arbitration_id), msg.data[:2].hex()
('0x100', 'f401')
>>> decode_message(msg)
CommandFrame(current_a=0.5, enable=True, counter=3)
"""

from __future__ import annotations

import enum
import functools
import math
import operator
from dataclasses import dataclass
from importlib import resources
from typing import Any

import can
import cantools
from cantools.database import Database
from cantools.database.can import Message as DbcMessage

from models.errors import RigError
from rig.protocol.flags import FaultCode, StatusFlag

__all__ = [
    "CHECKSUM_BYTE", "COUNTER_MODULUS", "DBC_RESOURCE", "PROTOCOL_VERSION",
    "SAS_COMMAND_ID", "SAS_HEARTBEAT_ID", "SAS_SAMPLE_ID", "SAS_SAMPLE_AUX_ID", "SAS_STATUS_ID",
    "CanFrame", "CanFrameError", "CanFrameErrorReason", "CommandFrame", "CounterStep", "CounterTracker",
    "FaultCode", "HeartbeatFrame", "SampleAuxFrame", "SampleFrame", "StatusFlag", "StatusFrame",
    "crc8_sae_j1850", "decode_message", "encode_command", "encode_frame", "encode_heartbeat",
    "encode_sample", "encode_sample_aux", "encode_status", "frame_checksum", "load_database",
]

PROTOCOL_VERSION = 1
DBC_RESOURCE = "sas_rig.dbc"

SAS_COMMAND_ID = 0x100
SAS_HEARTBEAT_ID = 0x101
SAS_SAMPLE_ID = 0x200
SAS_SAMPLE_AUX_ID = 0x201
SAS_STATUS_ID = 0x210

#: Index of the checksum byte in every frame (the CRC covers the other seven).
CHECKSUM_BYTE = 7
#: The rolling counter is 4 bits wide.
COUNTER_MODULUS = 16
_FRAME_LENGTH = 8
# Current signals carry 1 mA per bit; dividing the raw value by 1000 gives the float nearest the mA
# value, where cantools' raw * 0.001 can be one ulp off (9 * 0.001 != 0.009).
_MA_PER_A = 1000


# --------------------------------------------------------------------------------------------- errors
class CanFrameErrorReason(enum.Enum):
    """Why a CAN frame was rejected or could not be built."""

    BAD_CHECKSUM = "bad_checksum"
    BAD_LENGTH = "bad_length"
    DECODE = "decode"
    OUT_OF_RANGE = "out_of_range"


class CanFrameError(RigError, ValueError):
    """A CAN frame of this protocol is malformed, or a value does not fit its signal.

    Parameters
    ----------
    reason : CanFrameErrorReason
        The class of defect, also available as the ``reason`` attribute.
    detail : str
        A human-readable description naming the message, signal, value and range.
    """

    exit_code = 4  # bad input data, as InputDataError

    def __init__(self, reason: CanFrameErrorReason, detail: str = "") -> None:
        # Both go to args so that the exception pickles and copies faithfully.
        super().__init__(reason, detail)
        self.reason = reason
        self.detail = detail

    def __str__(self) -> str:
        return f"{self.reason.value}: {self.detail}" if self.detail else self.reason.value


# ------------------------------------------------------------------------------------------------ CRC
_CRC8_POLY = 0x1D


def _make_nibble_table() -> tuple[int, ...]:
    table = []
    for nibble in range(16):
        crc = nibble << 4
        for _ in range(4):
            crc = ((crc << 1) ^ _CRC8_POLY) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


# Sixteen entries, two lookups per byte: small enough to copy into the bridge firmware verbatim.
_CRC8_TABLE = _make_nibble_table()


def crc8_sae_j1850(data: bytes) -> int:
    """CRC-8/SAE-J1850 of ``data`` (poly 0x1D, init 0xFF, xorout 0xFF, not reflected).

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
    table = _CRC8_TABLE
    for byte in data:
        crc ^= byte
        crc = ((crc << 4) & 0xFF) ^ table[crc >> 4]
        crc = ((crc << 4) & 0xFF) ^ table[crc >> 4]
    return crc ^ 0xFF


def frame_checksum(frame_id: int, data: bytes) -> int:
    """The checksum byte a frame of this protocol must carry.

    Parameters
    ----------
    frame_id : int
        The 11-bit arbitration ID; its low byte is checksummed after the data.
    data : bytes
        The 8 data bytes; the checksum byte itself (index :data:`CHECKSUM_BYTE`) is skipped.

    Returns
    -------
    int
        CRC-8/SAE-J1850 over the other 7 data bytes followed by ``frame_id & 0xFF``.

    Examples
    --------
    >>> frame_checksum(0x101, bytes(8)) == crc8_sae_j1850(bytes(7) + b"\\x01")
    True
    """
    covered = bytes(data[:CHECKSUM_BYTE]) + bytes(data[CHECKSUM_BYTE + 1:]) + bytes([frame_id & 0xFF])
    return crc8_sae_j1850(covered)


# ------------------------------------------------------------------------------------------------ DBC
@functools.cache
def load_database() -> Database:
    """The protocol's DBC, parsed by cantools (loaded once, from the package data).

    Returns
    -------
    cantools.database.Database
        The five messages SAS_COMMAND, SAS_HEARTBEAT, SAS_SAMPLE, SAS_SAMPLE_AUX and SAS_STATUS.
    """
    text = resources.files(__package__).joinpath(DBC_RESOURCE).read_text(encoding="utf-8")
    db = cantools.database.load_string(text, database_format="dbc", strict=True)
    version = db.dbc.attributes["ProtocolVersion"].value if db.dbc is not None else None
    if version != PROTOCOL_VERSION:
        raise RuntimeError(f"{DBC_RESOURCE} is protocol version {version}, the codec {PROTOCOL_VERSION}")
    for message in db.messages:
        # The codec relies on these; a DBC edited against them must fail loudly, not corrupt frames.
        checksum = message.get_signal_by_name("Checksum")
        counter = message.get_signal_by_name("Counter")
        if (message.length != _FRAME_LENGTH or message.is_extended_frame
                or (checksum.start, checksum.length) != (8 * CHECKSUM_BYTE, 8) or counter.length != 4):
            raise RuntimeError(f"{DBC_RESOURCE}: message {message.name} breaks the codec's layout rules")
    return db


def _message(frame_id: int) -> DbcMessage:
    return load_database().get_message_by_frame_id(frame_id)


# --------------------------------------------------------------------------------------------- frames
@dataclass(frozen=True)
class CommandFrame:
    """SAS_COMMAND: the current the host commands (``enable`` False forces 0 A)."""

    current_a: float
    enable: bool
    counter: int


@dataclass(frozen=True)
class HeartbeatFrame:
    """SAS_HEARTBEAT: keeps the bridge watchdog alive, the last command stays in force."""

    counter: int


@dataclass(frozen=True)
class SampleFrame:
    """SAS_SAMPLE: arm encoder counts, measured coil current and status of one control tick."""

    arm_count: int
    current_meas_a: float
    status: StatusFlag
    counter: int


@dataclass(frozen=True)
class SampleAuxFrame:
    """SAS_SAMPLE_AUX: drum encoder counts and bridge time of the SAS_SAMPLE with the same counter."""

    drum_count: int
    device_time_us: int
    counter: int


@dataclass(frozen=True)
class StatusFrame:
    """SAS_STATUS: flags, latched fault, applied current, encoder scaling and watchdog timeout."""

    status: StatusFlag
    fault: FaultCode | int
    """The latched fault; a plain int for a code this host does not define."""
    current_cmd_a: float
    encoder_counts_per_rev: int
    watchdog_timeout_ms: int
    counter: int


CanFrame = CommandFrame | HeartbeatFrame | SampleFrame | SampleAuxFrame | StatusFrame


# ------------------------------------------------------------------------------------------- encoding
def _integer(message: str, signal: str, value: Any) -> int:
    try:
        return operator.index(value)
    except TypeError:
        raise CanFrameError(CanFrameErrorReason.OUT_OF_RANGE,
                            f"{message}.{signal} must be an integer, got {value!r}") from None


def _finite(message: str, signal: str, value: Any) -> float:
    number = float(value)
    if not math.isfinite(number):
        raise CanFrameError(CanFrameErrorReason.OUT_OF_RANGE,
                            f"{message}.{signal} must be a finite number, got {value!r}")
    return number


def _range_detail(message: DbcMessage, values: dict[str, float | int]) -> str | None:
    for name, value in values.items():
        signal = message.get_signal_by_name(name)
        # cantools tolerates a millionth of a bit beyond the limits; so must this search for the culprit.
        slack = abs(signal.scale) * 1e-6
        if not signal.minimum - slack <= value <= signal.maximum + slack:
            unit = f" {signal.unit}" if signal.unit else ""
            return (f"{message.name}.{name} = {value!r}{unit} is outside its range "
                    f"{signal.minimum}..{signal.maximum}{unit}")
    return None


def _build(frame_id: int, values: dict[str, float | int]) -> can.Message:
    message = _message(frame_id)
    try:
        data = bytearray(message.encode({**values, "Checksum": 0}, scaling=True, strict=True))
    except cantools.database.EncodeError as exc:
        detail = _range_detail(message, values) or f"{message.name}: {exc}"
        raise CanFrameError(CanFrameErrorReason.OUT_OF_RANGE, detail) from exc
    data[CHECKSUM_BYTE] = frame_checksum(frame_id, data)
    return can.Message(arbitration_id=frame_id, data=data, is_extended_id=False, dlc=_FRAME_LENGTH)


def encode_command(current_a: float, counter: int, enable: bool = True) -> can.Message:
    """Build a SAS_COMMAND frame.

    Parameters
    ----------
    current_a : float
        Commanded coil current in amperes, 0..65.535, rounded to 1 mA.
    counter : int
        Rolling counter, 0..15, one step per command sent.
    enable : bool, optional
        False forces 0 A at the bridge whatever ``current_a`` says.

    Returns
    -------
    can.Message
        An 8-byte standard-ID frame with ID 0x100.

    Raises
    ------
    CanFrameError
        With reason OUT_OF_RANGE when a value does not fit its signal.
    """
    name = "SAS_COMMAND"
    return _build(SAS_COMMAND_ID, {"CurrentCmd": _finite(name, "CurrentCmd", current_a),
                                   "Enable": int(bool(enable)),
                                   "Counter": _integer(name, "Counter", counter)})


def encode_heartbeat(counter: int) -> can.Message:
    """Build a SAS_HEARTBEAT frame (ID 0x101); ``counter`` is 0..15. Raises CanFrameError out of range."""
    return _build(SAS_HEARTBEAT_ID, {"Counter": _integer("SAS_HEARTBEAT", "Counter", counter)})


def encode_sample(arm_count: int, current_meas_a: float, status: StatusFlag | int,
                  counter: int) -> can.Message:
    """Build a SAS_SAMPLE frame (ID 0x200).

    Parameters
    ----------
    arm_count : int
        Arm encoder counts, -2**23..2**23 - 1.
    current_meas_a : float
        Measured coil current in amperes, -32.768..32.767, rounded to 1 mA.
    status : StatusFlag or int
        Status flags, 0..255.
    counter : int
        Rolling counter, 0..15; the matching SAS_SAMPLE_AUX carries the same value.

    Returns
    -------
    can.Message

    Raises
    ------
    CanFrameError
        With reason OUT_OF_RANGE when a value does not fit its signal.
    """
    name = "SAS_SAMPLE"
    return _build(SAS_SAMPLE_ID, {"ArmCount": _integer(name, "ArmCount", arm_count),
                                  "CurrentMeas": _finite(name, "CurrentMeas", current_meas_a),
                                  "Status": _integer(name, "Status", status),
                                  "Counter": _integer(name, "Counter", counter)})


def encode_sample_aux(drum_count: int, device_time_us: int, counter: int) -> can.Message:
    """Build a SAS_SAMPLE_AUX frame (ID 0x201).

    Parameters
    ----------
    drum_count : int
        Drum encoder counts, -2**23..2**23 - 1.
    device_time_us : int
        Bridge clock in microseconds, already reduced modulo 2**24 (0..16777215).
    counter : int
        The counter of the SAS_SAMPLE this frame belongs to, 0..15.

    Returns
    -------
    can.Message

    Raises
    ------
    CanFrameError
        With reason OUT_OF_RANGE when a value does not fit its signal.
    """
    name = "SAS_SAMPLE_AUX"
    return _build(SAS_SAMPLE_AUX_ID, {"DrumCount": _integer(name, "DrumCount", drum_count),
                                      "DeviceTime": _integer(name, "DeviceTime", device_time_us),
                                      "Counter": _integer(name, "Counter", counter)})


def encode_status(status: StatusFlag | int, fault: FaultCode | int, current_cmd_a: float,
                  encoder_counts_per_rev: int, watchdog_timeout_ms: int, counter: int) -> can.Message:
    """Build a SAS_STATUS frame (ID 0x210).

    Parameters
    ----------
    status : StatusFlag or int
        Status flags, 0..255.
    fault : FaultCode or int
        Fault code, 0..15 (0 NONE .. 5 BAD_COMMAND are defined).
    current_cmd_a : float
        The current the bridge applies, amperes, 0..65.535, rounded to 1 mA.
    encoder_counts_per_rev : int
        Encoder counts per revolution, 1..65535.
    watchdog_timeout_ms : int
        Watchdog timeout in milliseconds, 1..255.
    counter : int
        Rolling counter, 0..15.

    Returns
    -------
    can.Message

    Raises
    ------
    CanFrameError
        With reason OUT_OF_RANGE when a value does not fit its signal.
    """
    name = "SAS_STATUS"
    return _build(SAS_STATUS_ID, {
        "Status": _integer(name, "Status", status),
        "Fault": _integer(name, "Fault", fault),
        "CurrentCmdEcho": _finite(name, "CurrentCmdEcho", current_cmd_a),
        "EncoderCountsPerRev": _integer(name, "EncoderCountsPerRev", encoder_counts_per_rev),
        "WatchdogTimeout": _integer(name, "WatchdogTimeout", watchdog_timeout_ms),
        "Counter": _integer(name, "Counter", counter)})


def encode_frame(frame: CanFrame) -> can.Message:
    """Build the CAN message of a decoded frame (the inverse of :func:`decode_message`).

    Parameters
    ----------
    frame : CanFrame
        Any of the five frame dataclasses.

    Returns
    -------
    can.Message

    Examples
    --------
    >>> decode_message(encode_frame(HeartbeatFrame(counter=7)))
    HeartbeatFrame(counter=7)
    """
    match frame:
        case CommandFrame():
            return encode_command(frame.current_a, frame.counter, frame.enable)
        case HeartbeatFrame():
            return encode_heartbeat(frame.counter)
        case SampleFrame():
            return encode_sample(frame.arm_count, frame.current_meas_a, frame.status, frame.counter)
        case SampleAuxFrame():
            return encode_sample_aux(frame.drum_count, frame.device_time_us, frame.counter)
        case StatusFrame():
            return encode_status(frame.status, frame.fault, frame.current_cmd_a,
                                 frame.encoder_counts_per_rev, frame.watchdog_timeout_ms, frame.counter)
    raise TypeError(f"not a CAN frame of this protocol: {frame!r}")


# ------------------------------------------------------------------------------------------- decoding
def _command(raw: dict[str, int]) -> CommandFrame:
    return CommandFrame(raw["CurrentCmd"] / _MA_PER_A, bool(raw["Enable"]), raw["Counter"])


def _heartbeat(raw: dict[str, int]) -> HeartbeatFrame:
    return HeartbeatFrame(raw["Counter"])


def _sample(raw: dict[str, int]) -> SampleFrame:
    return SampleFrame(raw["ArmCount"], raw["CurrentMeas"] / _MA_PER_A, StatusFlag(raw["Status"]),
                       raw["Counter"])


def _sample_aux(raw: dict[str, int]) -> SampleAuxFrame:
    return SampleAuxFrame(raw["DrumCount"], raw["DeviceTime"], raw["Counter"])


def _status(raw: dict[str, int]) -> StatusFrame:
    code = raw["Fault"]
    # A newer bridge may report a code this host does not know: keep it as a number rather than drop a
    # frame that announces a fault (as the serial decoder does).
    fault = FaultCode(code) if code in FaultCode._value2member_map_ else code
    return StatusFrame(StatusFlag(raw["Status"]), fault, raw["CurrentCmdEcho"] / _MA_PER_A,
                       raw["EncoderCountsPerRev"], raw["WatchdogTimeout"], raw["Counter"])


_BUILDERS = {SAS_COMMAND_ID: _command, SAS_HEARTBEAT_ID: _heartbeat, SAS_SAMPLE_ID: _sample,
             SAS_SAMPLE_AUX_ID: _sample_aux, SAS_STATUS_ID: _status}


def decode_message(msg: can.Message) -> CanFrame | None:
    """Decode a received CAN message of this protocol.

    Parameters
    ----------
    msg : can.Message
        Any message from the bus.

    Returns
    -------
    CanFrame or None
        The typed frame, or None for a message that is not ours (another ID, an extended ID, an error
        frame). Status bits beyond the five defined flags are kept in the ``StatusFlag`` value, and
        an undefined fault code is kept as an int.

    Raises
    ------
    CanFrameError
        For one of our IDs with bad content: reason BAD_LENGTH (not 8 data bytes), BAD_CHECKSUM, or
        DECODE (a remote frame, or content cantools cannot unpack).
    """
    if msg.is_extended_id or msg.is_error_frame:
        return None
    build = _BUILDERS.get(msg.arbitration_id)
    if build is None:
        return None
    message = _message(msg.arbitration_id)
    if msg.is_remote_frame:
        raise CanFrameError(CanFrameErrorReason.DECODE, f"{message.name}: remote frames are not used")
    data = bytes(msg.data)
    if len(data) != _FRAME_LENGTH:
        raise CanFrameError(CanFrameErrorReason.BAD_LENGTH,
                            f"{message.name}: {len(data)} data bytes, expected {_FRAME_LENGTH}")
    expected = frame_checksum(msg.arbitration_id, data)
    if data[CHECKSUM_BYTE] != expected:
        raise CanFrameError(CanFrameErrorReason.BAD_CHECKSUM,
                            f"{message.name}: checksum 0x{data[CHECKSUM_BYTE]:02X}, "
                            f"expected 0x{expected:02X}")
    try:
        raw = message.decode(data, decode_choices=False, scaling=False)
    except cantools.database.DecodeError as exc:
        raise CanFrameError(CanFrameErrorReason.DECODE, f"{message.name}: {exc}") from exc
    return build(raw)


# ------------------------------------------------------------------------------------ rolling counter
@dataclass(frozen=True)
class CounterStep:
    """What one counter value says about the frames before it."""

    missed: int
    """Frames lost between the previous value and this one."""
    duplicate: bool
    """The value repeats the previous one (the frame should be dropped)."""


class CounterTracker:
    """Follows the 4-bit rolling counter of one message and counts lost and repeated frames.

    A step of 1 (15 -> 0 included) is in order, a step of k > 1 means k - 1 frames were lost, and a step
    of 0 is a duplicate. A 4-bit counter cannot tell 15 lost frames from a duplicate, nor 16 lost frames
    from none: the host's own timeout must catch gaps that long.

    Attributes
    ----------
    received : int
        Values fed to :meth:`update`.
    missed : int
        Total frames lost.
    duplicates : int
        Total duplicates.

    Examples
    --------
    >>> tracker = CounterTracker()
    >>> [tracker.update(c).missed for c in (14, 15, 0, 3)]
    [0, 0, 0, 2]
    >>> tracker.missed, tracker.duplicates
    (2, 0)
    """

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Forget the history (the next value starts a new sequence)."""
        self.last: int | None = None
        self.received = 0
        self.missed = 0
        self.duplicates = 0

    def update(self, counter: int) -> CounterStep:
        """Account for the counter of the next received frame.

        Parameters
        ----------
        counter : int
            The frame's rolling counter, 0..15.

        Returns
        -------
        CounterStep
            Frames missed just before this one, and whether it is a duplicate.
        """
        counter = operator.index(counter)
        if not 0 <= counter < COUNTER_MODULUS:
            raise CanFrameError(CanFrameErrorReason.OUT_OF_RANGE,
                                f"rolling counter {counter} is outside 0..{COUNTER_MODULUS - 1}")
        self.received += 1
        previous, self.last = self.last, counter
        if previous is None:
            return CounterStep(missed=0, duplicate=False)
        step = (counter - previous) % COUNTER_MODULUS
        if step == 0:
            self.duplicates += 1
            return CounterStep(missed=0, duplicate=True)
        self.missed += step - 1
        return CounterStep(missed=step - 1, duplicate=False)
