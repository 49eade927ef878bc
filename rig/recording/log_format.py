"""The run log's format (``docs/log-format.md``): topics, JSON schemas, and the row packing on the pipe.

One MCAP message per tick on ``/sas/state`` (JSON, so Foxglove plots every field by path without
plugins), events on ``/sas/events``, and the run's configuration in metadata records. The loop packs rows
into fixed-size binary records for the pipe to the recorder (a struct pack costs about a microsecond; JSON
encoding is left to the recorder's process).
"""

from __future__ import annotations

import json
import math
import struct

LOG_FORMAT_VERSION = 1
STATE_TOPIC = "/sas/state"
EVENT_TOPIC = "/sas/events"
PROFILE = ""  # plain JSON messages, no ROS or Protobuf profile

#: Field order of a state row; the JSON message uses the same names.
STATE_FIELDS = (
    ("tick", "integer", "tick index since the start of the run"),
    ("t_s", "number", "nominal time of the tick since the start [s]"),
    ("theta_rad", "number", "arm angle from the encoder [rad]"),
    ("omega_est_rad_s", "number", "estimated arm angular velocity [rad/s]"),
    ("current_cmd_a", "number", "coil current commanded this tick, after the clamp [A]"),
    ("current_meas_a", "number", "measured coil current [A] (null when the rig has no current sensor)"),
    ("torque_request_nm", "number", "damper torque the control law asked for [N m] (null for open loop)"),
    ("damper_torque_nm", "number", "damper torque at the sample instant [N m], known in simulation (null on a rig)"),
    ("lateness_us", "number", "wake-up time minus deadline [us] (null on the closing row)"),
    ("compute_us", "number", "time from wake-up to command sent [us] (null on the closing row)"),
    ("flags", "integer", "sample status bits (protocol status byte; 256 stale, 512 missed samples, 1024 the "
                         "closing row)"),
    ("seq", "integer", "sample sequence number from the device"),
)

STATE_SCHEMA = {
    "$id": f"sas_rig.State/v{LOG_FORMAT_VERSION}",
    "title": "sas_rig.State",
    "description": "One control tick of the SAS rig loop",
    "type": "object",
    "properties": {name: {"type": [kind, "null"] if kind == "number" else kind, "description": desc}
                   for name, kind, desc in STATE_FIELDS},
    "required": [name for name, _, _ in STATE_FIELDS],
}
STATE_SCHEMA["properties"]["stop_reason"] = {
    "type": "string", "description": "on the closing row only: why the run stopped (the stop event's reason)"}

#: ``flags`` bit of the closing row (control.backend.SampleFlag.FINAL): after the stop, the 0 A command at
#: the next tick, with no sample (theta_rad and the other measurements null).
FINAL_FLAG = 1 << 10
#: Metadata record with the UTC time of the first tick (wall-clock runs): message times count from there.
TIMEBASE_METADATA = "timebase"

EVENT_SCHEMA = {
    "$id": f"sas_rig.Event/v{LOG_FORMAT_VERSION}",
    "title": "sas_rig.Event",
    "description": "Something that happened during a run: start, stop (with reason), fault, schedule step",
    "type": "object",
    "properties": {
        "t_s": {"type": "number", "description": "time since the start of the run [s]"},
        "kind": {"type": "string", "description": "start, stop, fault or controller"},
        "detail": {"type": "string", "description": "human-readable detail"},
    },
    "required": ["t_s", "kind", "detail"],
}

#: Packed rows are also stored as MCAP attachments of this name prefix and media type, every
#: ROWS_PER_ATTACHMENT rows, so a reader can load a whole log with one numpy call (see ROW_DTYPE).
ROWS_ATTACHMENT_PREFIX = f"sas_rig.rows/v{LOG_FORMAT_VERSION}/"
ROWS_MEDIA_TYPE = "application/x-sas-rig-rows"
ROWS_PER_ATTACHMENT = 5000

# Pipe records: a type byte and a length, then the payload.
REC_ROWS, REC_EVENT, REC_METADATA, REC_FINISH = 1, 2, 3, 4
RECORD_HEADER = struct.Struct("<BI")
# tick, t, theta, omega, i_cmd, i_meas, torque_req, damper_torque, lateness, compute, flags, seq
ROW = struct.Struct("<I9dII")
ROW_DTYPE = [("tick", "<u4"), ("t_s", "<f8"), ("theta_rad", "<f8"), ("omega_est_rad_s", "<f8"),
             ("current_cmd_a", "<f8"), ("current_meas_a", "<f8"), ("torque_request_nm", "<f8"),
             ("damper_torque_nm", "<f8"), ("lateness_s", "<f8"), ("compute_s", "<f8"), ("flags", "<u4"),
             ("seq", "<u4")]


def row_to_json(values: tuple, stop_reason: str | None = None) -> bytes:
    """JSON bytes of one unpacked row (NaN becomes null, times in microseconds); the closing row also
    carries ``stop_reason``."""
    tick, t, th, om, ic, im, tq, td, late, comp, flags, seq = values
    msg = {
        "tick": tick, "t_s": round(t, 9), "theta_rad": _num(th), "omega_est_rad_s": _num(om),
        "current_cmd_a": _num(ic), "current_meas_a": _num(im), "torque_request_nm": _num(tq),
        "damper_torque_nm": _num(td),
        "lateness_us": _num(round(late * 1e6, 3)), "compute_us": _num(round(comp * 1e6, 3)), "flags": flags,
        "seq": seq,
    }
    if stop_reason is not None:
        msg["stop_reason"] = stop_reason
    return json.dumps(msg, separators=(",", ":")).encode()


def row_log_time_ns(values: tuple, base_ns: int) -> int:
    """A row's MCAP log time: ``base_ns`` (the first tick's UTC, or 0 in virtual time) plus the tick's
    nominal time plus its lateness, i.e. when the tick really ran (the closing row: its nominal time)."""
    t, late = values[1], values[8]
    return base_ns + round((t + (late if math.isfinite(late) else 0.0)) * 1e9)


def _num(x: float):
    return None if not math.isfinite(x) else x
