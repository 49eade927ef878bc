"""The rig bridge's behaviour, independent of the transport: watchdog, current limit, fault injection.

A real bridge is a microcontroller that reads the encoders, drives the current amplifier and talks to the
host. This class does the same with :class:`models.rig_model.RigModel` as the rig. The serial and CAN
emulators wrap it with their frame codecs.

Two ways to keep time:
* ``lockstep``: the rig advances one period per command received (deterministic: a run through the bridge
  integrates exactly what the ``sim`` backend integrates);
* real time: the transport calls :meth:`BridgeDevice.tick` every period of the wall clock, and the watchdog
  drops the output to 0 A when no valid command or heartbeat came for ``watchdog_timeout_s``.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from control.backend import SampleFlag
from models.rig_model import RigModel, RigModelConfig
from models.validation import require_range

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
        The arm encoder value freezes from this rig time on (inf: never); the bridge flags SENSOR_FAULT.
    seed : int
        Seed of the random choices.
    """

    drop_fraction: float = 0.0
    corrupt_fraction: float = 0.0
    stall_after_s: float = math.inf
    stall_for_s: float = 0.0
    disconnect_after_s: float = math.inf
    stuck_after_s: float = math.inf
    seed: int = 0

    def __post_init__(self):
        require_range("FaultInjection", "drop_fraction", self.drop_fraction, 0.0, 1.0)
        require_range("FaultInjection", "corrupt_fraction", self.corrupt_fraction, 0.0, 1.0)

    @classmethod
    def parse(cls, spec: str) -> FaultInjection:
        """From ``"drop=0.01,corrupt=0.01,stall=2:0.5,disconnect=3,stuck=1,seed=4"`` (times in seconds)."""
        values: dict = {}
        for item in filter(None, (s.strip() for s in spec.split(","))):
            key, _, val = item.partition("=")
            try:
                if key == "drop":
                    values["drop_fraction"] = float(val)
                elif key == "corrupt":
                    values["corrupt_fraction"] = float(val)
                elif key == "stall":
                    at, _, dur = val.partition(":")
                    values["stall_after_s"], values["stall_for_s"] = float(at), float(dur or "1")
                elif key == "disconnect":
                    values["disconnect_after_s"] = float(val)
                elif key == "stuck":
                    values["stuck_after_s"] = float(val)
                elif key == "seed":
                    values["seed"] = int(val)
                else:
                    raise KeyError(key)
            except (ValueError, KeyError):
                from control.errors import ConfigError

                raise ConfigError(f"fault spec item {item!r}: expected drop=F, corrupt=F, stall=T:D, "
                                  f"disconnect=T, stuck=T or seed=N") from None
        return cls(**values)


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
        self.fault = FAULT_NONE
        self.seq = 0
        self._stuck_count: int | None = None
        self.trips = 0

    # ------------------------------------------------------------------ host -> device
    def on_command(self, current_a: float, now_s: float) -> None:
        """A valid current command: resets the watchdog and, after a trip, re-enables the output."""
        self.current_cmd_a = current_a if math.isfinite(current_a) else 0.0
        self.last_valid_s = now_s
        if self.watchdog_tripped:
            self.watchdog_tripped = False
            self.fault = FAULT_NONE

    def on_heartbeat(self, now_s: float) -> None:
        """Keeps the watchdog alive without changing the current."""
        self.last_valid_s = now_s

    # ------------------------------------------------------------------ device time
    @property
    def now_s(self) -> float:
        """The rig's clock."""
        return self.rig.t_s

    @property
    def applied_current_a(self) -> float:
        """What the amplifier is told to drive: 0 once the watchdog tripped, else the clamped command."""
        if self.watchdog_tripped:
            return 0.0
        return min(max(self.current_cmd_a, 0.0), self.config.current_limit_a)

    def check_watchdog(self, now_s: float) -> bool:
        """Trip the watchdog when the last valid command is too old; returns True on a new trip."""
        if not self.watchdog_tripped and now_s - self.last_valid_s > self.watchdog_timeout_s:
            self.watchdog_tripped = True
            self.fault = FAULT_WATCHDOG
            self.trips += 1
            return True
        return False

    def step(self) -> None:
        """Advance the rig one period with the applied current."""
        self.rig.step(self.applied_current_a)

    def sample(self) -> DeviceSample:
        """The current sensor values as the bridge reports them."""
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
        return DeviceSample(self.seq, int(round(r.t_s * 1e6)) & 0xFFFFFFFF, arm, r.drum_count, meas_ma,
                            int(status))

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
            return None
        if f.corrupt_fraction and self._rng.random() < f.corrupt_fraction and len(wire) > 2:
            b = bytearray(wire)
            k = self._rng.randrange(len(b) - 1)  # keep the delimiter
            b[k] ^= 1 << self._rng.randrange(8)
            if b[k] == 0:
                b[k] = 0x55
            return bytes(b)
        return wire
