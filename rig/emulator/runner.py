"""The emulator's main loop, the same for every transport: take host messages, tick the bridge, reply.

A transport turns bytes or CAN frames into :class:`HostMessage` values and :class:`DeviceSample` values
back into bytes or frames; this module holds the timing (lockstep or real time) and the bridge's reactions.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Protocol

from sas_rig.rig.emulator.bridge import FAULT_WATCHDOG, BridgeDevice, DeviceSample

STATUS_EVERY_S = 0.1
LOCKSTEP_RETRY_S = 1.0  # how long a lockstep bridge ticks on to get one sample through


@dataclass(frozen=True, slots=True)
class HostMessage:
    """A decoded message from the host: ``kind`` is "hello", "command" or "heartbeat"."""

    kind: str
    current_a: float = 0.0


class EmulatorTransport(Protocol):
    """The device end of one link (a pseudo-terminal, a CAN bus)."""

    def receive(self, timeout_s: float) -> list[HostMessage]: ...

    def send_hello_reply(self, device: BridgeDevice) -> None: ...

    def send_sample(self, device: BridgeDevice, sample: DeviceSample) -> None: ...

    def send_status(self, device: BridgeDevice) -> None: ...

    def send_fault(self, device: BridgeDevice, code: int) -> None: ...

    def close(self) -> None: ...


class EmulatorRunner:
    """Runs a :class:`BridgeDevice` behind a transport, in a background thread or in the foreground.

    ``lockstep``: the rig advances one period per command (deterministic; no watchdog, since rig time only
    moves when the host commands). Otherwise the rig ticks with the wall clock at ``period_s`` and the
    watchdog runs on that time.
    """

    def __init__(self, device: BridgeDevice, transport: EmulatorTransport, *, lockstep: bool, period_s: float,
                 fifo_priority: int | None = None):
        self.device = device
        self.transport = transport
        self.lockstep = lockstep
        self.period_s = period_s
        self.fifo_priority = fifo_priority
        self.realtime_note = ""  # what became of fifo_priority
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None
        self.received = 0

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> EmulatorRunner:
        """Run in a daemon thread (for ``--emulate`` and tests)."""
        self._thread = threading.Thread(target=self._run_safely, name="rig-emulator", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stop the loop and close the transport."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
        self.transport.close()

    @property
    def stats(self) -> dict:
        """What the bridge saw: host messages, watchdog trips, the last commanded current."""
        dev = self.device
        out = {"host_messages": self.received, "watchdog_trips": dev.trips, "watchdog_trips_at_0_a": dev.trips_at_0_a,
               "last_command_a": round(dev.current_cmd_a, 6), "output_a": round(dev.applied_current_a, 6),
               "frames_damaged": dev.frames_damaged}
        if self.realtime_note:
            out["realtime"] = self.realtime_note
        return out

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def _run_safely(self) -> None:
        try:
            if self.fifo_priority is not None and not self.lockstep:
                self._ask_fifo(self.fifo_priority)
            if self.lockstep:
                self._run_lockstep()
            else:
                self._run_realtime()
            if self._stop.is_set() and not self.device.disconnected():
                self._drain()
        except BaseException as exc:  # noqa: BLE001 - reported to whoever started us
            self.error = exc
        finally:
            if self.device.disconnected():
                self.transport.close()

    def _ask_fifo(self, priority: int) -> None:
        """SCHED_FIFO for this thread where permitted: a bridge is a device with its own timing, and a busy
        machine must not hold its samples up behind ordinary processes. It sleeps between ticks, so it
        never starves anything."""
        import os

        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            self.realtime_note = f"SCHED_FIFO {priority}"
        except (OSError, AttributeError) as exc:
            self.realtime_note = f"no SCHED_FIFO ({exc})"

    def _drain(self, within_s: float = 0.1) -> None:
        """Take what the host sent before it told us to stop: its last command (0 A) must be the bridge's
        last command, as on a real bridge, which would not stop just because the host is done."""
        deadline = time.perf_counter() + within_s
        while time.perf_counter() < deadline:
            messages = self.transport.receive(0.005)
            if not messages:
                return
            for msg in messages:
                self._handle(msg)

    # ------------------------------------------------------------------ host messages
    def _handle(self, msg: HostMessage) -> bool:
        """React to one host message; returns True when it was a command (lockstep steps on it)."""
        dev = self.device
        self.received += 1
        if msg.kind == "hello":
            dev.hold()  # a new session finds the arm at its release angle, as after the operator reset it
            self.transport.send_hello_reply(dev)
            self.transport.send_status(dev)
            if self.lockstep:
                self.transport.send_sample(dev, dev.sample())
        elif msg.kind == "heartbeat":
            dev.on_heartbeat(dev.now_s)
        elif msg.kind == "command":
            dev.on_command(msg.current_a, dev.now_s)
            return True
        return False

    # ------------------------------------------------------------------ timing
    def _run_lockstep(self) -> None:
        while not self._stop.is_set():
            for msg in self.transport.receive(0.05):
                if self._handle(msg):
                    if self._step_lockstep():
                        return

    def _step_lockstep(self) -> bool:
        """One period for one command; True once disconnected. A sample that an injected fault dropped or
        corrupted never reaches the host, which in lockstep would wait for it forever: the bridge ticks on
        (one more period at the same current, as a real one would 1 ms later) until a sample gets through,
        so that the host sees the sequence gap it sees on the wall clock. At most a second of rig time:
        with every frame dropped the host's sensor timeout ends the run, as on the wall clock."""
        dev = self.device
        for _ in range(max(1, round(LOCKSTEP_RETRY_S / self.period_s))):
            dev.step()
            if dev.disconnected():
                return True
            if dev.stalled() or self._send_sample():
                return False
        return False

    def _run_realtime(self) -> None:
        dev = self.device
        period = self.period_s
        status_every = max(1, int(round(STATUS_EVERY_S / period)))
        deadline = self._t0 = time.perf_counter()
        while not self._stop.is_set():
            for msg in self.transport.receive(max(0.0, deadline - time.perf_counter())):
                self._handle(msg)
            now = time.perf_counter()
            if now < deadline:
                continue
            deadline += period
            if now - deadline > 10 * period:  # fell far behind (a debugger, a stalled machine): resync
                deadline = now + period
            dev.step()
            if dev.check_watchdog(dev.now_s):
                self.transport.send_fault(dev, FAULT_WATCHDOG)
                self.transport.send_status(dev)
            if dev.disconnected():
                return
            if not dev.stalled():
                # stamped on the bridge's own clock (the wall clock since it started), as a real bridge's:
                # rig time falls behind it when this process is held up, the bridge's clock does not
                self._send_sample(time.perf_counter() - self._t0)
                if dev.ticks % status_every == 0:
                    self.transport.send_status(dev)

    def _send_sample(self, device_time_s: float | None = None) -> bool:
        """Send the sample of this period; False when an injected fault dropped or corrupted it."""
        dev = self.device
        code = dev.fault_starts()
        sample = dev.sample(device_time_s)
        if code is not None:  # the fault's name goes out before the first sample that shows it
            self.transport.send_fault(dev, code)
            self.transport.send_status(dev)
        damaged = dev.frames_damaged
        self.transport.send_sample(dev, sample)
        return dev.frames_damaged == damaged
