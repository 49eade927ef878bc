"""The fixed-rate control loop: read, compute, clamp, command, publish; 0 A on every way out.

The loop itself is small on purpose. Everything that could stall it (encoding, compression, viewing) is
behind ``publish``, which the application points at a queue feeding other processes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from sas_rig.control.backend import Backend, Sample, SampleFlag, flag_names
from sas_rig.control.controller import ControlOutput, Controller
from sas_rig.control.errors import BackendError, SensorTimeout
from sas_rig.control.estimators import VelocityEstimator
from sas_rig.control.pacing import Pacer, TimingSummary
from sas_rig.control.signals import StopSignals
from sas_rig.control.supervisor import StopReason, Supervisor


@dataclass(frozen=True, slots=True)
class TickRow:
    """Everything the loop knows about one tick; the recorder writes one of these per tick."""

    tick: int
    t_s: float
    theta_rad: float
    omega_est_rad_s: float
    current_cmd_a: float
    current_meas_a: float
    torque_request_nm: float
    damper_torque_nm: float
    lateness_s: float
    compute_s: float
    flags: int
    #: The sample's device time stamp (``Sample.device_time_s``, NaN when the backend gives none and on
    #: the closing row); before ``seq``, which stays last (the log's packing wraps it).
    device_time_s: float
    seq: int


@dataclass(frozen=True)
class RunResult:
    """How a run ended and how well it kept time."""

    reason: StopReason
    detail: str
    ticks: int
    duration_s: float
    timing: TimingSummary
    clamped: int

    @property
    def exit_code(self) -> int:
        return self.reason.exit_code


class Terminated(BaseException):
    """SIGTERM as an exception, outside the loop (the CLI's handler before and after a run). A BaseException,
    like KeyboardInterrupt, so that the loop's catch-all around the controller does not mistake it for a
    controller bug."""


def run_loop(
    backend: Backend,
    controller: Controller,
    supervisor: Supervisor,
    pacer: Pacer,
    duration_s: float,
    publish: Callable[[TickRow], None] | None = None,
    on_event: Callable[[float, str, str], None] | None = None,
    on_start: Callable[[float], None] | None = None,
    signals: StopSignals | None = None,
) -> RunResult:
    """Run ``controller`` on the (already open) ``backend`` for ``duration_s`` at the pacer's rate.

    Whatever happens (a fault, an exception, Ctrl-C, SIGTERM, a sensor timeout) the last command sent is
    0 A, the reason is returned and, through ``on_event(t_s, kind, detail)``, reported (kind "stop" for an
    orderly end, "fault" for a safety stop; controller notes come as "controller"). A failing publisher
    (the log) stops the run too: a run that is not recorded must not go on.

    A backend whose device samples on its own clock (``free_running`` true, a streaming rig bridge) sets
    the pace: the deadlines lock to its samples' arrival (:meth:`Pacer.follow`), so that a tick does not wait
    most of a period for its sample, nor use one nearly a period old.

    ``on_start(t0)`` is called once with the clock time of the first deadline (tick 0), before the first
    read. After the stop, ``publish`` gets one closing row: the next tick's number and nominal time, the
    0 A command, no sample (angle and the other measurements NaN) and the flag ``SampleFlag.FINAL``; the
    stop event follows at the same time.

    SIGINT and SIGTERM (Ctrl-C, a service manager) are noted, never raised (:mod:`sas_rig.control.signals`): the loop
    stops at its next tick, and a signal that comes while it stops changes nothing, whatever the first reason
    was. Pass ``signals`` to hold them past the loop, through the caller's own shutdown (the caller releases
    it); without it they are held until this function returns.
    """
    period = pacer.period_s
    n_ticks = int(round(duration_s / period)) + 1
    estimator = VelocityEstimator(period)
    controller.reset()
    clock = pacer.clock
    reason, detail = None, ""  # None until a stop is decided: the first reason wins
    own_signals = signals is None
    signals = (signals or StopSignals()).arm()
    last_seq = 0
    attempted = -1  # the last tick whose row went to publish (even if publishing it failed)
    lateness = behind = 0.0  # of the current tick: behind its deadline, and behind the one it was due at
    start = pacer.start()
    try:
        if on_start is not None:
            on_start(start)
        first = True
        while True:
            if not first:
                missed = pacer.missed
                lateness = pacer.wait_next()
                behind = lateness + (pacer.missed - missed) * period  # the deadlines skipped included
            first = False
            if signals.received:  # Ctrl-C or SIGTERM since the last tick
                reason, detail = signals.take()
                break
            tick = pacer.tick
            if tick >= n_ticks:  # deadlines skipped after an overrun count towards the duration
                break
            woke = pacer.woke_at
            try:
                sample: Sample = backend.read()
            except SensorTimeout as exc:
                reason, detail = StopReason.SENSOR_TIMEOUT, str(exc)
                break
            except BackendError as exc:
                reason, detail = StopReason.BACKEND_ERROR, str(exc)
                break
            got = clock.now()
            last_seq = sample.seq
            if backend.free_running:
                pacer.follow(sample.t_s)  # wake the next ticks just before their samples are due
            stop = supervisor.check_sample(sample, clock.now())
            if stop is not None:
                reason, detail = stop, _sample_detail(stop, sample, clock.now(), backend)
                break
            omega = estimator.update(sample.theta_rad)
            # Schedules see the tick's nominal time, so a run is the same whatever the jitter.
            t_run = pacer.tick * period
            try:
                out: ControlOutput = controller.compute(sample, t_run, omega)
            except Exception as exc:  # noqa: BLE001 - any controller bug must end at 0 A
                reason, detail = StopReason.CONTROLLER_ERROR, f"{type(exc).__name__}: {exc}"
                break
            if not math.isfinite(out.current_a):
                reason, detail = StopReason.NON_FINITE_COMMAND, f"controller returned {out.current_a!r}"
                break
            if out.note is not None and on_event is not None:
                on_event(t_run, "controller", out.note)
            current = supervisor.clamp(out.current_a)
            try:
                backend.command(current)
            except BackendError as exc:
                reason, detail = StopReason.BACKEND_ERROR, str(exc)
                break
            compute = clock.now() - woke
            pacer.record(lateness, compute, got - sample.t_s)
            if publish is not None:
                attempted = tick
                try:
                    publish(TickRow(tick, t_run, sample.theta_rad, omega, current, sample.current_a,
                                    out.torque_request_nm, sample.damper_torque_nm, lateness, compute,
                                    int(sample.flags), sample.device_time_s, sample.seq))
                except Exception as exc:  # noqa: BLE001 - an unlogged run must not go on commanding current
                    reason, detail = StopReason.LOG_FAILED, f"{type(exc).__name__}: {exc}"
                    break
    except KeyboardInterrupt:  # raised by code (a controller, a thread that is not the main one)
        if reason is None:
            reason, detail = StopReason.INTERRUPTED, "Ctrl-C"
    except Terminated:
        if reason is None:
            reason, detail = StopReason.TERMINATED, "SIGTERM"
    except BaseException:  # a bug on its way out: 0 A, and the signals back (a caller's gate is its own)
        _command_zero(backend)
        if own_signals:
            signals.release()
        raise
    _command_zero(backend)
    try:
        return _finish(reason or StopReason.COMPLETED, detail, backend, supervisor, pacer, publish, on_event,
                       attempted, last_seq, behind)
    finally:
        if own_signals:
            signals.release()


def _finish(reason, detail, backend, supervisor, pacer, publish, on_event, attempted, last_seq, behind) -> RunResult:
    """After the stop and the 0 A command: the closing row, the stop event, the result."""
    period = pacer.period_s
    ticks = pacer.summary().ticks
    final_tick = max(pacer.tick, attempted + 1)  # the first tick with no row: where the loop stopped
    if publish is not None:
        nan = math.nan
        try:
            publish(TickRow(final_tick, final_tick * period, nan, nan, 0.0, nan, nan, nan, nan, nan,
                            int(SampleFlag.FINAL), nan, last_seq))
        except Exception:  # noqa: BLE001 - a log that already failed is reported by the stop reason
            pass
    detail += _host_late_note(reason, behind, period, pacer)
    if on_event is not None:
        orderly = reason in (StopReason.COMPLETED, StopReason.INTERRUPTED, StopReason.TERMINATED)
        text = reason.name.lower() if detail in ("", reason.text) else f"{reason.name.lower()}: {detail}"
        on_event(final_tick * period, "stop" if orderly else "fault", text)
    return RunResult(reason, detail or reason.text, ticks, ticks * period, pacer.summary(skip_s=0.1),
                     supervisor.clamped)


#: Where the guide says what makes the host late (a page of the documentation, and its section).
BUSY_MACHINE_NOTES = '"On a busy machine" in docs/guide/running.md'

#: Stops a late host can cause: its reads or commands came too late for the device (a sample aged, the
#: bridge's watchdog tripped) or it waited past a deadline for a sample the bridge had sent.
_HOST_TIMING_STOPS = (StopReason.STALE_SAMPLE, StopReason.SENSOR_FAULT, StopReason.SENSOR_TIMEOUT)


def _host_late_note(reason: StopReason, behind_s: float, period: float, pacer: Pacer) -> str:
    """Where the host itself was late at the tick that stopped the run (a busy machine, a swapping
    process), say so and by how much: the stop is then the host's, not the device's."""
    if reason not in _HOST_TIMING_STOPS or not behind_s > period:
        return ""
    return (f" (the host itself was {1e3 * behind_s:.1f} ms late at this tick, {pacer.missed} deadline(s) missed "
            f"so far: a busy machine; see {BUSY_MACHINE_NOTES})")


def _command_zero(backend: Backend) -> None:
    try:
        backend.command(0.0)
    except Exception:  # noqa: BLE001 - the connection may be gone; close() tries again
        pass


def _sample_detail(reason: StopReason, sample: Sample, now_s: float, backend: Backend) -> str:
    if reason is StopReason.ANGLE_LIMIT:
        return f"arm angle {math.degrees(sample.theta_rad):.2f} deg beyond the limit"
    if reason is StopReason.STALE_SAMPLE:
        if sample.flags & SampleFlag.STALE:
            return f"sample {sample.seq} is stale (flagged by the backend)"
        return f"sample {sample.seq} is {1e3 * (now_s - sample.t_s):.1f} ms old"
    if not math.isfinite(sample.theta_rad):
        what = f"arm angle {sample.theta_rad!r}"
    else:
        bad = sample.flags & (SampleFlag.SENSOR_FAULT | SampleFlag.AMPLIFIER_FAULT | SampleFlag.WATCHDOG_TRIPPED)
        what = flag_names(bad).lower().replace("_", " ").replace("|", " and ")
    if sample.fault:
        what += f", device fault {backend.fault_name(sample.fault)}"
    return f"sample {sample.seq}: {what} (flags {int(sample.flags):#06x})"
