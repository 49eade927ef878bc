"""What the serial and CAN backends share: reading the newest sample of a rig bridge, and re-arming a
bridge whose watchdog tripped while the host was starting up."""

from __future__ import annotations

import time

from control.backend import BackendBase, Sample, SampleFlag
from control.errors import SensorTimeout


class BridgeBackend(BackendBase):
    """Base of the backends that talk to a rig bridge. Subclasses provide ``_receive_samples(timeout_s)``
    (the decoded samples that arrive within the timeout, oldest first), ``_to_sample(item, skipped)``,
    ``command(current_a)``, ``where`` (for messages) and ``options.timeout_ms``."""

    _armed = False

    def read(self) -> Sample:
        sample = self._read_newest()
        if not self._armed:
            # A bridge whose watchdog tripped while the host was starting up reports it in its first
            # samples; one command re-arms it (in lockstep nothing trips and no extra command is sent).
            self._armed = True
            for _ in range(5):
                if not sample.flags & SampleFlag.WATCHDOG_TRIPPED:
                    break
                self.command(0.0)
                sample = self._read_newest()
        return sample

    def _read_newest(self) -> Sample:
        """The newest sample: wait for one, then drain what is already there (older ones count as skipped)."""
        deadline = time.perf_counter() + self.options.timeout_ms * 1e-3
        newest = None
        skipped = 0
        while True:
            timeout = 0.0 if newest is not None else max(deadline - time.perf_counter(), 0.0)
            items = self._receive_samples(timeout)
            for item in items:
                if newest is not None:
                    skipped += 1
                newest = item
            if newest is not None and not items:
                return self._to_sample(newest, skipped)
            if newest is None and time.perf_counter() >= deadline:
                raise SensorTimeout(f"{self.where}: no sample for {self.options.timeout_ms:g} ms")
