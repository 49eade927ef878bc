"""Starting an emulator for a backend: a pty for serial, a bus for CAN, the device from sim options."""

from __future__ import annotations

import can

from control.errors import PortError
from rig.backends.sim import SimOptions
from rig.emulator.bridge import BridgeDevice, FaultInjection
from rig.emulator.can_link import CanBusTransport
from rig.emulator.runner import EmulatorRunner
from rig.emulator.serial_link import PtySerialTransport


def start_serial_emulator(sim: SimOptions, period_s: float, *, lockstep: bool, faults: FaultInjection,
                          watchdog_s: float = 0.05) -> tuple[str, EmulatorRunner]:
    """A running serial emulator on a new pseudo-terminal; returns (path to open, runner)."""
    transport = PtySerialTransport()
    device = BridgeDevice(sim.rig_config(period_s), watchdog_timeout_s=watchdog_s, faults=faults)
    return transport.path, EmulatorRunner(device, transport, lockstep=lockstep, period_s=period_s).start()


def start_can_emulator(sim: SimOptions, period_s: float, *, interface: str, channel: str, lockstep: bool,
                       faults: FaultInjection, watchdog_s: float = 0.05) -> EmulatorRunner:
    """A running CAN emulator on ``interface:channel``."""
    try:
        bus = can.Bus(interface=interface, channel=channel)
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise PortError(f"CAN {interface}:{channel}: cannot open ({exc})") from None
    device = BridgeDevice(sim.rig_config(period_s), watchdog_timeout_s=watchdog_s, faults=faults)
    return EmulatorRunner(device, CanBusTransport(bus), lockstep=lockstep, period_s=period_s).start()
