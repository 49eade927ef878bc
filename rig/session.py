"""One run of the loop, wired together: backend (and emulator), recorder, real-time settings, metadata.

The order matters for safety and for the log: the recorder starts first (so the log exists even if the
backend cannot open), the backend closes (0 A) before the recorder finishes, and the recorder always gets
the stop event.
"""

from __future__ import annotations

import dataclasses
import json
import platform
import socket
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from control.clock import VirtualClock, WallClock
from control.controller import Controller
from control.loop import RunResult, run_loop
from control.pacing import Pacer
from control.realtime import RealtimeStatus, realtime
from control.supervisor import SafetyLimits, Supervisor
from rig import __version__
from rig.backends.registry import create_backend
from rig.log_naming import log_path
from rig.recording.log_format import LOG_FORMAT_VERSION
from rig.recording.recorder import RecorderClient
from rig.viewing.feed import ViewerClient


@dataclass(frozen=True)
class RunRequest:
    """Everything a run needs, resolved from flags and the config file."""

    backend: str
    options: Any
    sim_options: Any
    controller: Controller
    controller_spec: str
    limits: SafetyLimits
    duration_s: float
    rate_hz: float
    clock: str  # "wall" or "virtual"
    realtime: bool
    name: str
    log_dir: Path
    emulate: bool = False
    faults: str = ""
    view: str | None = None  # spawn, connect[=URL] or save=FILE.rrd


@dataclass(frozen=True)
class RunOutcome:
    result: RunResult
    log: Path
    realtime: RealtimeStatus
    rows_logged: int
    rows_not_viewed: int = 0


def _jsonable(obj) -> str:
    if dataclasses.is_dataclass(obj):
        return json.dumps(dataclasses.asdict(obj), default=str)
    return json.dumps(obj, default=str)


def run_session(req: RunRequest) -> RunOutcome:
    """Run the loop as ``req`` says and leave a complete log; returns how it ended."""
    period = 1.0 / req.rate_hz
    clock = VirtualClock() if req.clock == "virtual" else WallClock()
    path = log_path(req.log_dir, req.backend, req.name)
    recorder = RecorderClient(path, virtual_time=req.clock == "virtual", start_unix_ns=time.time_ns())
    # In virtual time nothing is real time, so the view may as well see every row (lossless).
    viewer = ViewerClient(req.view, lossy=req.clock == "wall") if req.view else None
    feeds = [recorder] + ([viewer] if viewer else [])

    def publish(row):
        for feed in feeds:
            feed.row(row)

    def on_event(t_s, kind, detail):
        for feed in feeds:
            feed.event(t_s, kind, detail)

    rt_status = RealtimeStatus()
    emulator = None
    result = None
    try:
        recorder.metadata("run", {
            "log_format_version": LOG_FORMAT_VERSION, "backend": req.backend, "emulated": req.emulate,
            "controller": req.controller_spec, "duration_s": req.duration_s, "rate_hz": req.rate_hz,
            "clock": req.clock, "name": req.name, "faults": req.faults, "safety": _jsonable(req.limits),
            "start_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        })
        recorder.metadata("backend", {"name": req.backend, "options": _jsonable(req.options)})
        if req.backend == "sim" or req.emulate:
            rig_cfg = req.sim_options.rig_config(period)
            recorder.metadata("model", {"sim_options": _jsonable(req.sim_options),
                                        "plant": _jsonable(rig_cfg.plant), "torque": repr(rig_cfg.torque)})
        recorder.metadata("software", {"sas_rig": __version__, "python": sys.version.split()[0],
                                       "platform": platform.platform()})
        recorder.metadata("host", {"hostname": socket.gethostname(), "machine": platform.machine()})

        options = req.options
        if req.emulate:
            emulator, options = _start_emulator(req, options, period)
        backend = create_backend(req.backend, options, period, clock)
        on_event(0.0, "start", f"{req.backend} backend, {req.controller_spec}, {req.rate_hz:g} Hz, {req.clock} clock")
        with backend:
            with realtime(req.realtime) as rt_status:
                result = run_loop(backend, req.controller, Supervisor(req.limits, period), Pacer(period, clock),
                                  req.duration_s, publish=publish, on_event=on_event)
        recorder.metadata("result", {"stop_reason": result.reason.name.lower(), "detail": result.detail,
                                     "ticks": result.ticks, "timing": json.dumps(result.timing.to_dict()),
                                     "realtime": json.dumps(rt_status.to_dict())})
    except BaseException as exc:
        if result is None:
            on_event(0.0, "fault", f"run failed to start: {exc}")
        raise
    finally:
        if emulator is not None:
            emulator.stop()
        if viewer is not None:
            viewer.close()
        recorder.close()
    return RunOutcome(result, path, rt_status, recorder.rows_sent, viewer.rows_dropped if viewer else 0)


def _start_emulator(req: RunRequest, options, period: float):
    from control.errors import ConfigError
    from rig.emulator.bridge import FaultInjection
    from rig.emulator.launch import start_can_emulator, start_serial_emulator

    faults = FaultInjection.parse(req.faults)
    lockstep = req.clock == "virtual"
    if req.backend == "serial" and not lockstep:
        # real time: the bridge in its own process, as a real one would be (a thread would share the GIL)
        from rig.emulator.launch import EmulatorProcess

        emulator = EmulatorProcess(req.sim_options, period, faults=req.faults)
        options = dataclasses.replace(options, port=emulator.path)
    elif req.backend == "serial":
        path, emulator = start_serial_emulator(req.sim_options, period, lockstep=lockstep, faults=faults)
        options = dataclasses.replace(options, port=path)
    elif req.backend == "can":
        emulator = start_can_emulator(req.sim_options, period, interface=options.interface,
                                      channel=options.channel, lockstep=lockstep, faults=faults)
    else:
        raise ConfigError("--emulate goes with --backend serial or can")
    if lockstep:  # rig time only moves with commands; a long round trip is not a fault
        options = dataclasses.replace(options, timeout_ms=max(options.timeout_ms, 1000.0))
    return emulator, options
