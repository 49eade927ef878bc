"""The emulated bridge tells a watchdog trip that cut a current from one that found the output already at 0 A
(the host's silence after its last command): a clean run's summary then does not read like a fault."""

from __future__ import annotations

from sas_rig.rig.backends.sim import SimOptions
from sas_rig.rig.emulator.bridge import BridgeDevice


def _device():
    return BridgeDevice(SimOptions().rig_config(1e-3), watchdog_timeout_s=0.05)


def test_a_trip_that_cuts_a_current_is_not_counted_as_one_at_0_a():
    dev = _device()
    dev.on_command(0.5, 0.0)
    assert dev.check_watchdog(0.049) is False
    assert dev.check_watchdog(0.051) is True and dev.applied_current_a == 0.0
    assert (dev.trips, dev.trips_at_0_a) == (1, 0)


def test_a_trip_after_a_0_a_command_is_counted_as_one_at_0_a():
    dev = _device()
    dev.on_command(0.5, 0.0)
    dev.on_command(0.0, 0.5)  # the host's last command, then silence
    assert dev.check_watchdog(0.6) is True
    assert (dev.trips, dev.trips_at_0_a) == (1, 1)
    dev.on_command(1.0, 0.7)  # re-armed at 1 A, then the host stalls: a real cut
    assert dev.check_watchdog(0.8) is True
    assert (dev.trips, dev.trips_at_0_a) == (2, 1)
