"""The rig bridge's behaviour, independent of the transport: watchdog, current limit, fault injection.

A real bridge is a microcontroller that reads the encoders, drives the current amplifier and talks to the
host. This class does the same with :class:`sas_rig.models.rig_model.RigModel` as the rig. The serial and CAN
emulators wrap it with their frame codecs.

Two ways to keep time:

* ``lockstep``: the rig advances one period per command received (deterministic: a run through the bridge
  integrates exactly what the ``sim`` backend integrates);
* real time: the runner calls :meth:`BridgeDevice.step` every period of the wall clock, and the watchdog
  drops the output to 0 A when no valid command or heartbeat came for ``watchdog_timeout_s``.

Like the rig, whose arm is held at its release angle until the experiment starts, the emulated arm is held
there until the host's first command: the samples show it at rest at the release angle, the plant does not
move, and the drum's torque profile starts with the release. A HELLO (a new host session) puts the arm back
there, as the operator does between runs. The watchdog is armed by the first command: before it the output
is off anyway, and a host that takes a while to start must not find a tripped bridge.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from sas_rig.control.backend import SampleFlag
from sas_rig.models.rig_model import RigModel, RigModelConfig
from sas_rig.models.validation import require_range

FAULT_NONE, FAULT_WATCHDOG, FAULT_SENSOR_STUCK = 0, 1, 2


@dataclass(frozen=True)
class FaultInjection:
    """Faults the emulator injects on request, so tests and users can see what the controller does.

    Parameters
    ----------
    drop_fraction, corrupt_fraction : float
        Fraction of outgoing frames dropped, or sent with one byte flipped.
    stall_after_s, stall_for_s : float
        From ``stall_after_s`` (rig time) the bridge sends nothing for ``stall_for_s``.
    disconnect_after_s : float
        The link goes away at this rig time (inf: never).
    stuck_after_s : float
        The arm encoder value freezes from this rig time on (inf: never); the bridge flags SENSOR_FAULT and
        reports the fault SENSOR_STUCK.
    repeat_after_s : float
        From this rig time on the bridge's acquisition hangs while its link goes on: it keeps sending its
        last sample, with the same sequence number and device time (inf: never). Only the device's own
        counter and clock show it: the host must find the samples stale.
    seed : int
        Seed of the random choices.
    """

    drop_fraction: float = 0.0
    corrupt_fraction: float = 0.0
    stall_after_s: float = math.inf
    stall_for_s: float = 0.0
    disconnect_after_s: float = math.inf
    stuck_after_s: float = math.inf
    repeat_after_s: float = math.inf
    seed: int = 0

    def __post_init__(self):
        require_range("FaultInjection", "drop_fraction", self.drop_fraction, 0.0, 1.0)
        require_range("FaultInjection", "corrupt_fraction", self.corrupt_fraction, 0.0, 1.0)
        for name in ("stall_after_s", "disconnect_after_s", "stuck_after_s", "repeat_after_s"):
            value = getattr(self, name)
            if not (value == math.inf or 0.0 <= value <= 1e6):  # NaN fails both
                from sas_rig.models.errors import ParameterError

                raise ParameterError(f"FaultInjection.{name} = {value!r}: expected a time of 0 to 1e6 s")
        require_range("FaultInjection", "stall_for_s", self.stall_for_s, 0.0, 1e6)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed < 1 << 32:
            from sas_rig.models.errors import ParameterError

            raise ParameterError(f"FaultInjection.seed = {self.seed!r}: expected 0 to 4294967295")

    @classmethod
    def parse(cls, spec: str) -> FaultInjection:
        """From ``"drop=0.01,corrupt=0.01,stall=2:0.5,disconnect=3,stuck=1,repeat=2,seed=4"`` (times in
        seconds)."""
        from sas_rig.control.errors import ConfigError
        from sas_rig.models.validation import parse_number

        values: dict = {}
        items = [s.strip() for s in spec.split(",")] if spec.strip() else []
        if any(not item for item in items):
            raise ConfigError(f"fault spec {spec!r}: an empty item (two commas, or one at an end)")
        seen: set[str] = set()
        for item in items:
            key, _, val = item.partition("=")
            if key in seen:
                raise ConfigError(f"fault spec {spec!r}: {key} is given twice; give each fault once")
            seen.add(key)

            def num(text: str, item: str = item) -> float:
                return parse_number(text, f"fault spec item {item!r}", ConfigError)

            try:
                if key == "drop":
                    values["drop_fraction"] = num(val)
                elif key == "corrupt":
                    values["corrupt_fraction"] = num(val)
                elif key == "stall":
                    at, _, dur = val.partition(":")
                    values["stall_after_s"], values["stall_for_s"] = num(at), num(dur or "1")
                elif key == "disconnect":
                    values["disconnect_after_s"] = num(val)
                elif key == "stuck":
                    values["stuck_after_s"] = num(val)
                elif key == "repeat":
                    values["repeat_after_s"] = num(val)
                elif key == "seed":
                    seed = num(val)
                    if seed != int(seed):
                        raise ValueError(val)
                    values["seed"] = int(seed)
                else:
                    raise KeyError(key)
            except ConfigError:
                raise
            except (ValueError, KeyError):
                raise ConfigError(f"fault spec item {item!r}: expected drop=F, corrupt=F, stall=T:D, "
                                  f"disconnect=T, stuck=T, repeat=T or seed=N") from None
        return cls(**values)


@dataclass(frozen=True)
class EmulatorOptions:
    """Settings of an emulated bridge: the ``[emulator]`` table of a config file, ``--faults`` and
    ``--watchdog-ms``."""

    faults: str = ""
    watchdog_ms: float = 50.0

    def __post_init__(self):
        from sas_rig.control.errors import ConfigError

        if not isinstance(self.faults, str):
            raise ConfigError(f"faults = {self.faults!r}: expected a fault spec such as drop=0.01,stuck=1")
        FaultInjection.parse(self.faults)
        ok = isinstance(self.watchdog_ms, (int, float)) and not isinstance(self.watchdog_ms, bool) and \
            math.isfinite(self.watchdog_ms) and 1.0 <= self.watchdog_ms <= 10_000.0
        if not ok:
            raise ConfigError(f"watchdog_ms = {self.watchdog_ms!r}: expected 1 to 10000 ms")


@dataclass(frozen=True, slots=True)
class DeviceSample:
    """One sample as the bridge sends it."""

    seq: int
    device_time_us: int
    arm_count: int
    drum_count: int
    current_meas_ma: int
    status: int


class BridgeDevice:
    """Device-side state machine of the rig bridge. Times are rig (virtual) seconds."""

    firmware_version = 1

    def __init__(self, config: RigModelConfig, *, watchdog_timeout_s: float = 0.05,
                 faults: FaultInjection | None = None):
        require_range("BridgeDevice", "watchdog_timeout_s", watchdog_timeout_s, 1e-3, 10.0)
        self.rig = RigModel(config)
        self.config = config
        self.watchdog_timeout_s = watchdog_timeout_s
        self.faults = faults or FaultInjection()
        self._rng = random.Random(self.faults.seed)
        self.current_cmd_a = 0.0
        self.last_valid_s = 0.0
        self.watchdog_tripped = False
        self.released = False  # the arm is held at its release angle until the host's first command
        self.ticks = 0  # periods of the bridge's own clock (the rig's only move once the arm is released)
        self.seq = 0
        self._stuck_count: int | None = None
        self._repeated: DeviceSample | None = None
        self.trips = 0
        self.trips_at_0_a = 0  # of those, trips that found the output already at 0 A
        self.frames_damaged = 0  # frames the injected faults dropped or corrupted

    # ------------------------------------------------------------------ host -> device
    def hold(self) -> None:
        """Put the arm back at its release angle, at rest, and hold it there until the next command (a new
        host session: the output off, the watchdog disarmed, the drum's torque profile back at its start)."""
        self.rig.reset()
        self.released = False
        self.current_cmd_a = 0.0
        self.watchdog_tripped = False

    def on_command(self, current_a: float, now_s: float) -> None:
        """A valid current command: resets the watchdog and, after a trip, re-enables the output; the first
        one releases the arm."""
        self.released = True
        self.current_cmd_a = current_a if math.isfinite(current_a) else 0.0
        self.last_valid_s = now_s
        if self.watchdog_tripped:
            self.watchdog_tripped = False

    def on_heartbeat(self, now_s: float) -> None:
        """Keeps the watchdog alive without changing the current."""
        self.last_valid_s = now_s

    # ------------------------------------------------------------------ device time
    @property
    def now_s(self) -> float:
        """The bridge's clock (its periods since it started): the watchdog, the injected faults and the
        samples' time stamps run on it. In lockstep it is the rig's time."""
        return self.ticks * self.config.dt_s

    @property
    def applied_current_a(self) -> float:
        """What the amplifier is told to drive: 0 once the watchdog tripped, else the clamped command."""
        if self.watchdog_tripped:
            return 0.0
        return min(max(self.current_cmd_a, 0.0), self.config.current_limit_a)

    def check_watchdog(self, now_s: float) -> bool:
        """Trip the watchdog when the last valid command is too old; returns True on a new trip."""
        if self.released and not self.watchdog_tripped and now_s - self.last_valid_s > self.watchdog_timeout_s:
            if self.applied_current_a == 0.0:
                self.trips_at_0_a += 1  # nothing to cut: the host's silence after its last (0 A) command
            self.watchdog_tripped = True
            self.trips += 1
            return True
        return False

    def step(self) -> None:
        """Advance the bridge's clock one period, and the rig with the applied current once the arm is
        released (until then it stays at rest at the release angle)."""
        self.ticks += 1
        if self.released:
            self.rig.step(self.applied_current_a)

    def sample(self, device_time_s: float | None = None) -> DeviceSample:
        """The current sensor values as the bridge reports them, stamped with ``device_time_s`` (the
        bridge's own clock; the rig's time by default, as in lockstep)."""
        if self._repeated is not None:
            return self._repeated
        r = self.rig.read()
        status = 0
        arm = r.arm_count
        if self.now_s >= self.faults.stuck_after_s:
            if self._stuck_count is None:
                self._stuck_count = arm
            arm = self._stuck_count
            status |= SampleFlag.SENSOR_FAULT
        if self.watchdog_tripped:
            status |= SampleFlag.WATCHDOG_TRIPPED
        if r.current_limited or self.current_cmd_a > self.config.current_limit_a:
            status |= SampleFlag.CURRENT_LIMITED
        if self.applied_current_a > 0:
            status |= SampleFlag.OUTPUT_ENABLED
        self.seq = (self.seq + 1) & 0xFFFF
        meas_ma = int(round(r.current_meas_a * 1000)) if math.isfinite(r.current_meas_a) else 0
        t = self.now_s if device_time_s is None else device_time_s
        out = DeviceSample(self.seq, int(round(t * 1e6)) & 0xFFFFFFFF, arm, r.drum_count, meas_ma, int(status))
        if self.now_s >= self.faults.repeat_after_s:
            self._repeated = out  # the acquisition hangs here: this sample is sent from now on
        return out

    @property
    def fault(self) -> int:
        """The fault the bridge reports now: a stuck sensor before a tripped watchdog (which a command
        re-arms), 0 when none."""
        if self._stuck_count is not None:
            return FAULT_SENSOR_STUCK
        if self.watchdog_tripped:
            return FAULT_WATCHDOG
        return FAULT_NONE

    def fault_starts(self) -> int | None:
        """A fault code that becomes active at the current rig time (sent before the sample that shows
        it), else None."""
        if self.now_s >= self.faults.stuck_after_s and self._stuck_count is None:
            return FAULT_SENSOR_STUCK
        return None

    # ------------------------------------------------------------------ injected faults
    def stalled(self) -> bool:
        """True while an injected stall is on: the bridge sends nothing."""
        f = self.faults
        return f.stall_after_s <= self.now_s < f.stall_after_s + f.stall_for_s

    def disconnected(self) -> bool:
        """True once an injected disconnect has happened."""
        return self.now_s >= self.faults.disconnect_after_s

    def mangle(self, wire: bytes) -> bytes | None:
        """Apply drop and corrupt faults to one outgoing frame (None: dropped)."""
        f = self.faults
        if f.drop_fraction and self._rng.random() < f.drop_fraction:
            self.frames_damaged += 1
            return None
        if f.corrupt_fraction and self._rng.random() < f.corrupt_fraction and len(wire) > 2:
            self.frames_damaged += 1
            b = bytearray(wire)
            k = self._rng.randrange(len(b) - 1)  # keep the delimiter
            b[k] ^= 1 << self._rng.randrange(8)
            if b[k] == 0:
                b[k] = 0x55
            return bytes(b)
        return wire
