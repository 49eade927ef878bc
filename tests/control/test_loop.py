"""The control loop on the simulated backend: every way out ends at 0 A with its own reason."""

from __future__ import annotations

import math
import os
import signal

import numpy as np
import pytest

from sas_rig.control.backend import SampleFlag
from sas_rig.control.clock import VirtualClock, WallClock
from sas_rig.control.controller import ControlOutput
from sas_rig.control.errors import SensorTimeout
from sas_rig.control.loop import BUSY_MACHINE_NOTES, run_loop
from sas_rig.control.pacing import Pacer
from sas_rig.control.schedules import ScheduleController, parse_schedule
from sas_rig.control.supervisor import SafetyLimits, StopReason, Supervisor
from sas_rig.models import SASPlant, simulate
from sas_rig.rig.backends.sim import SimBackend, SimOptions

PERIOD = 1e-3


class RecordingSim(SimBackend):
    """The real sim backend, remembering every command it was sent."""

    def __init__(self, *a, fail_after=None, **k):
        super().__init__(*a, **k)
        self.commands = []
        self.reads = 0
        self.fail_after = fail_after

    def command(self, current_a):
        self.commands.append(current_a)
        super().command(current_a)

    def read(self):
        self.reads += 1
        if self.fail_after is not None and self.reads > self.fail_after:
            raise SensorTimeout("no sample for 3 ms")
        return super().read()


class FnController:
    name = "test"

    def __init__(self, fn):
        self.fn = fn

    def reset(self):
        pass

    def compute(self, sample, t_s, omega):
        return self.fn(sample, t_s)


def run(controller, duration=0.5, options=SimOptions(), clock=None, backend=None, limits=SafetyLimits()):
    """The result, the tick rows and the backend; the closing row every run ends with is checked (the next
    tick, its nominal time, 0 A, no sample) and left out of the rows."""
    clock = clock or VirtualClock()
    backend = backend or RecordingSim(options, PERIOD, clock)
    rows = []
    with backend:
        result = run_loop(backend, controller, Supervisor(limits, PERIOD), Pacer(PERIOD, clock), duration,
                          rows.append)
    final = rows.pop()
    assert final.flags == SampleFlag.FINAL and final.current_cmd_a == 0.0
    assert math.isnan(final.theta_rad) and math.isnan(final.current_meas_a) and math.isnan(final.lateness_s)
    assert final.tick > (rows[-1].tick if rows else -1) and final.t_s == pytest.approx(final.tick * PERIOD)
    assert not any(r.flags & SampleFlag.FINAL for r in rows)
    return result, rows, backend


def test_virtual_time_run_matches_the_simulator_within_encoder_quantisation():
    sched = parse_schedule("step:0@0,1@0.8")
    result, rows, _ = run(ScheduleController(sched), duration=2.0)
    assert result.reason is StopReason.COMPLETED and len(rows) == 2001
    plant = SASPlant.paper_bouc_wen()
    cur = np.array([sched(k * PERIOD) for k in range(2001)])
    ref = simulate(plant, n_samples=2001, current_a=cur, x0=plant.initial_state(math.radians(5.0)))
    theta = np.array([r.theta_rad for r in rows])
    q = 2 * math.pi / 4096
    assert np.max(np.abs(theta - ref.theta_rad)) <= q / 2 + 1e-12


def test_same_command_twice_gives_identical_rows():
    ctl = ScheduleController(parse_schedule("prbs:0,1,0.02,5"))
    a = run(ctl, options=SimOptions(noise_deg=0.02, seed=3))[1]
    b = run(ctl, options=SimOptions(noise_deg=0.02, seed=3))[1]
    assert a == b


def test_current_is_clamped_to_the_limit():
    result, rows, backend = run(FnController(lambda s, t: ControlOutput(5.0 if t < 0.2 else -1.0)))
    assert result.reason is StopReason.COMPLETED
    assert max(backend.commands) == 1.0 and min(backend.commands) == 0.0
    assert result.clamped == len(rows)


@pytest.mark.parametrize("fn, reason", [
    (lambda s, t: ControlOutput(float("nan")) if t > 0.1 else ControlOutput(1.0), StopReason.NON_FINITE_COMMAND),
    (lambda s, t: 1 / 0 if t > 0.1 else ControlOutput(1.0), StopReason.CONTROLLER_ERROR),
])
def test_bad_controllers_stop_at_zero_current(fn, reason):
    result, rows, backend = run(FnController(fn))
    assert result.reason is reason
    assert backend.commands[-1] == 0.0 and 1.0 in backend.commands
    assert 90 <= len(rows) <= 110


def test_angle_beyond_the_limit_stops_at_zero_current():
    result, rows, backend = run(ScheduleController(parse_schedule("const:1")),
                                options=SimOptions(theta0_deg=5.0), limits=SafetyLimits(theta_limit_rad=math.radians(4)))
    assert result.reason is StopReason.ANGLE_LIMIT
    assert "5.01 deg" in result.detail  # 57 encoder counts of 360/4096 deg
    assert rows == [] and backend.commands == [0.0]


def test_sensor_timeout_stops_at_zero_current():
    clock = VirtualClock()
    backend = RecordingSim(SimOptions(), PERIOD, clock, fail_after=50)
    result, rows, _ = run(ScheduleController(parse_schedule("const:0.5")), clock=clock, backend=backend)
    assert result.reason is StopReason.SENSOR_TIMEOUT and len(rows) == 50
    assert backend.commands[-1] == 0.0


def test_stale_samples_stop_the_loop():
    # A backend whose stamps lag the loop's clock by three periods.
    clock = VirtualClock()

    class Late(RecordingSim):
        def read(self):
            s = super().read()
            from dataclasses import replace
            return replace(s, t_s=s.t_s - 3 * PERIOD) if self.reads > 20 else s

    result, rows, backend = run(ScheduleController(parse_schedule("const:1")), clock=clock,
                                backend=Late(SimOptions(), PERIOD, clock), limits=SafetyLimits(stale_periods=2))
    assert result.reason is StopReason.STALE_SAMPLE and len(rows) == 20
    assert "is 3.0 ms old" in result.detail
    assert backend.commands[-1] == 0.0


def test_ctrl_c_stops_at_zero_current():
    def fn(s, t):
        if t > 0.05:
            raise KeyboardInterrupt
        return ControlOutput(1.0)

    result, _, backend = run(FnController(fn))
    assert result.reason is StopReason.INTERRUPTED and result.exit_code == 130
    assert backend.commands[-1] == 0.0


def test_sigterm_stops_at_zero_current():
    sent = []

    def fn(s, t):
        if t > 0.05 and not sent:
            sent.append(True)
            os.kill(os.getpid(), signal.SIGTERM)
        return ControlOutput(1.0)

    result, rows, backend = run(FnController(fn), duration=2.0)
    assert result.reason is StopReason.TERMINATED and result.exit_code == 143
    assert backend.commands[-1] == 0.0 and len(rows) < 100
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # handler restored


def test_a_missed_deadline_does_not_slow_the_simulated_rig():
    # the controller stalls for 20 ms once; the rig must have moved on by 20 periods meanwhile
    import time as _time

    def fn(s, t):
        if abs(t - 0.1) < 0.5e-3:
            _time.sleep(0.02)
        return ControlOutput(0.0)

    clock = WallClock()
    backend = RecordingSim(SimOptions(), PERIOD, clock)
    with backend:
        result = run_loop(backend, FnController(fn), Supervisor(SafetyLimits(), PERIOD), Pacer(PERIOD, clock), 0.3)
        rig_ticks = backend.rig.k
    assert result.timing.missed >= 15
    assert abs(rig_ticks - 300) <= 2  # plant time kept with the wall clock, not with the number of reads


def test_wall_clock_run_keeps_the_rate():
    result, rows, _ = run(ScheduleController(parse_schedule("const:0")), duration=0.3, clock=WallClock())
    assert result.reason is StopReason.COMPLETED
    t = np.array([r.t_s for r in rows])
    # absolute deadlines: no drift, whatever the jitter
    assert t[-1] == pytest.approx(0.3, abs=0.02)
    # every deadline ran or was counted as missed (a skip at the very end may count a few past the last)
    assert 301 <= result.ticks + result.timing.missed <= 301 + max(1, result.timing.missed)


def test_a_stop_the_host_caused_by_being_late_says_so_and_by_how_much():
    # the host's controller stalls 30 ms (a busy machine); the next sample read is stale by then: the stop
    # names the host's lateness, not only the sample's age
    clock = VirtualClock()

    class Stalling(FnController):
        def compute(self, sample, t_s, omega):
            if abs(t_s - 0.05) < 0.5e-3:
                clock.wait_until(clock.now() + 0.03)
            return ControlOutput(0.0)

    class Stamped(RecordingSim):  # the samples keep the times they were taken at, as a bridge's do
        def read(self):
            from dataclasses import replace
            s = super().read()
            return replace(s, t_s=(self.reads - 1) * PERIOD)

    result, rows, backend = run(Stalling(None), clock=clock, backend=Stamped(SimOptions(), PERIOD, clock),
                                limits=SafetyLimits(stale_periods=10))
    assert result.reason is StopReason.STALE_SAMPLE
    assert "the host itself was" in result.detail and "ms late" in result.detail, result.detail
    late_ms = float(result.detail.split("the host itself was ")[1].split(" ms")[0])
    assert 25 <= late_ms <= 31, result.detail
    assert backend.commands[-1] == 0.0
    # the notes it points to (tests/test_doc_references.py holds the section to the page)
    assert f"see {BUSY_MACHINE_NOTES}" in result.detail


def test_a_stop_with_the_host_on_time_does_not_blame_it():
    clock = VirtualClock()
    backend = RecordingSim(SimOptions(), PERIOD, clock, fail_after=50)
    result, _, _ = run(ScheduleController(parse_schedule("const:0.5")), clock=clock, backend=backend)
    assert result.reason is StopReason.SENSOR_TIMEOUT and "host itself" not in result.detail
