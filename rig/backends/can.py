"""The CAN backend: a rig bridge on a CAN bus (any python-can interface) speaking ``docs/protocol.md``."""

from __future__ import annotations

import math
import time

import can

from sas_rig.control.backend import Sample, SampleFlag
from sas_rig.control.clock import Clock
from sas_rig.control.errors import BackendError, PortError
from sas_rig.rig.backends.bridge import BridgeBackend, DeviceClock
from sas_rig.rig.backends.options import CanOptions
from sas_rig.rig.protocol import can_frames as cf
from sas_rig.rig.protocol.rolling_counter import CounterTracker



class CanBackend(BridgeBackend):
    """Host side of the CAN protocol.

    ``open()`` sends a heartbeat and waits for SAS_STATUS, which carries the encoder resolution.
    ``read()`` pairs SAS_SAMPLE with the SAS_SAMPLE_AUX of the same counter and returns the newest pair;
    gaps in the rolling counter are flagged MISSED.
    """

    name = "can"

    def __init__(self, options: CanOptions, period_s: float, clock: Clock | None = None,
                 bus: can.BusABC | None = None):
        self.options = options
        self.period_s = period_s
        self._now = clock.now if clock is not None else time.perf_counter
        self._bus = bus
        self._owns_bus = bus is None
        self._opened = False
        self._counter = 0
        self._tracker = CounterTracker()
        self._seq = 0
        self.status: cf.StatusFrame | None = None
        self.rejected = 0
        self._init_accounting()
        self._clock = DeviceClock(wrap_s=2**24 * 1e-6)  # SAS_SAMPLE_AUX carries 24 bits of microseconds
        self._pending_sample: cf.SampleFrame | None = None
        self._last_pair: tuple[int, int] | None = None
        self._early: list = []  # sample pairs that arrived with the handshake

    @property
    def where(self) -> str:
        return f"CAN {self.options.interface}:{self.options.channel}"

    def open(self) -> None:
        if self._opened:
            return
        if self._bus is None:
            try:
                self._bus = can.Bus(interface=self.options.interface, channel=self.options.channel,
                                    bitrate=self.options.bitrate)
            except (can.CanError, OSError, ValueError, ImportError) as exc:
                raise PortError(f"{self.where}: cannot open ({str(exc).splitlines()[0] if str(exc) else exc!r})") from None
        self._opened = True
        try:
            self._send(cf.encode_heartbeat(self._next_counter()))
            deadline = time.perf_counter() + self.options.handshake_ms * 1e-3
            while self.status is None and time.perf_counter() < deadline:
                self._early.extend(self._receive(0.05))
            if self.status is None:
                # python-can's virtual buses meet only inside one process: no bridge elsewhere can be on one
                hint = ("; the virtual interface reaches only a bridge in this process (rig run --emulate); a rig's "
                        "bridge is on your adapter: --interface socketcan --channel can0, or pcan, kvaser, ..."
                        if self.options.interface == "virtual" else "")
                raise BackendError(f"{self.where}: no SAS_STATUS from a rig bridge within "
                                   f"{self.options.handshake_ms:g} ms{hint}")
        except BaseException:
            self._release()
            raise

    def close(self) -> None:
        if not self._opened:
            return
        try:
            self._send(cf.encode_command(0.0, self._next_counter(), enable=False))  # 0 A before letting go
        except BackendError:
            pass
        self._release()

    def _release(self) -> None:
        if self._owns_bus and self._bus is not None:
            self._bus.shutdown()
            self._bus = None
        self._opened = False

    def command(self, current_a: float) -> None:
        self._send(cf.encode_command(min(max(current_a, 0.0), 65.535), self._next_counter()))

    def _receive_samples(self, timeout_s: float):
        if self._early:
            early, self._early = self._early, []
            return early
        return self._receive(timeout_s)

    def _frames_rejected(self) -> dict[str, int]:
        return {"checksum_or_counter": self.rejected} if self.rejected else {}

    def _to_sample(self, pair: tuple[cf.SampleFrame, cf.SampleAuxFrame], skipped: int) -> Sample:
        s, aux = pair
        status = self.status
        assert status is not None  # open() waits for the first STATUS frame
        flags = self._account(SampleFlag(int(s.status)), skipped)
        counts = status.encoder_counts_per_rev
        fault = int(status.fault)
        t = self._clock.host_time(aux.device_time_us * 1e-6, self._now())
        return Sample(t_s=t, theta_rad=2 * math.pi * s.arm_count / counts, current_a=s.current_meas_a,
                      seq=self._seq, device_time_s=aux.device_time_us * 1e-6,
                      drum_rad=2 * math.pi * aux.drum_count / counts, flags=flags, fault=fault)

    def _count_pair(self, aux: cf.SampleAuxFrame) -> None:
        """Sequence accounting of one received sample pair (the 4-bit counter; a pair with the same counter
        and device time as the last is the same sample again, not 15 lost)."""
        key = (aux.counter, aux.device_time_us)
        if key == self._last_pair:
            return
        self._last_pair = key
        step = self._tracker.update(aux.counter)
        self._link_gap(step.missed)
        self._seq += 1 + step.missed

    def _next_counter(self) -> int:
        self._counter = (self._counter + 1) & 0xF
        return self._counter

    def _send(self, msg: can.Message) -> None:
        if self._bus is None:
            raise BackendError(f"{self.where}: not open")
        try:
            self._bus.send(msg)
        except (can.CanError, OSError) as exc:
            raise BackendError(f"{self.where}: send failed ({exc})") from None

    def _receive(self, timeout_s: float) -> list[tuple[cf.SampleFrame, cf.SampleAuxFrame]]:
        """Complete (sample, aux) pairs from what arrives within ``timeout_s``."""
        if self._bus is None:
            raise BackendError(f"{self.where}: not open")
        pairs = []
        try:
            msg = self._bus.recv(timeout_s)
            while msg is not None:
                try:
                    frame = cf.decode_message(msg)
                except cf.FrameError:
                    self.rejected += 1
                    frame = None
                if isinstance(frame, cf.SampleFrame):
                    self._pending_sample = frame
                elif isinstance(frame, cf.SampleAuxFrame):
                    if self._pending_sample is not None and self._pending_sample.counter == frame.counter:
                        pairs.append((self._pending_sample, frame))
                        self._count_pair(frame)
                    self._pending_sample = None
                elif isinstance(frame, cf.StatusFrame):
                    self.status = frame
                    self._fault_seen(int(frame.fault))
                msg = self._bus.recv(0.0)
        except (can.CanError, OSError) as exc:
            raise BackendError(f"{self.where}: receive failed ({exc})") from None
        return pairs
