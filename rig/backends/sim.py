"""The simulated backend: the Bouc-Wen SAS plant (or any plant) behind the same interface as the rig."""

from __future__ import annotations

import math
from dataclasses import dataclass

from control.backend import BackendBase, Sample, SampleFlag
from control.clock import Clock
from models.excitation import parse_profile
from models.rig_model import RigModel, RigModelConfig
from rig.options import OptionRangeError, finite_in, option, require
from rig.plants import load_plant


@dataclass(frozen=True)
class SimOptions:
    """Options of the simulated rig (edge units: degrees, milliseconds)."""

    plant: str = option("bouc-wen", "plant preset (bouc-wen, dahl, lugre) or a parameter file (.json)")
    theta0_deg: float = option(5.0, "initial arm angle: the arm is released from rest there")
    torque: str = option("none", "drum torque: none, sine:A,f, chirp:A,f0,f1,T[,log] or drum:A,f[,bumps]")
    encoder_counts: int = option(4096, "arm encoder counts per revolution")
    noise_deg: float = option(0.0, "encoder noise standard deviation before quantisation [deg]")
    amp_lag_ms: float = option(0.0, "first-order lag of the current amplifier [ms]")
    amp_limit_a: float = option(1.0, "the amplifier's current range is 0 to this [A]")
    seed: int = option(0, "seed of the sensor noise")

    def __post_init__(self):
        require(isinstance(self.plant, str) and self.plant != "", "plant", self.plant,
                "a preset name or a .json parameter file")
        require(finite_in(self.theta0_deg, -90.0, 90.0), "theta0_deg", self.theta0_deg, "-90 to 90 deg")
        require(isinstance(self.torque, str) and self.torque != "", "torque", self.torque, "a torque profile")
        from models.errors import ParameterError

        try:
            parse_profile(self.torque)
        except ParameterError as exc:
            raise OptionRangeError("torque", self.torque, str(exc).split(": expected ", 1)[-1]) from None
        require(isinstance(self.encoder_counts, int) and 4 <= self.encoder_counts <= 1 << 24, "encoder_counts",
                self.encoder_counts, "4 to 16777216 counts per revolution")
        require(finite_in(self.noise_deg, 0.0, 10.0), "noise_deg", self.noise_deg, "0 to 10 deg")
        require(finite_in(self.amp_lag_ms, 0.0, 1000.0), "amp_lag_ms", self.amp_lag_ms, "0 to 1000 ms")
        require(finite_in(self.amp_limit_a, 0.0, 10.0) and self.amp_limit_a > 0, "amp_limit_a", self.amp_limit_a,
                "more than 0 and at most 10 A")
        require(isinstance(self.seed, int) and 0 <= self.seed < 1 << 32, "seed", self.seed, "0 to 4294967295")

    def rig_config(self, period_s: float) -> RigModelConfig:
        """The simulated rig these options describe, ticking at ``period_s``."""
        return RigModelConfig(
            plant=load_plant(self.plant), dt_s=period_s, theta0_rad=math.radians(self.theta0_deg),
            torque=parse_profile(self.torque), encoder_counts_per_rev=self.encoder_counts,
            noise_rad=math.radians(self.noise_deg), amplifier_lag_s=self.amp_lag_ms * 1e-3,
            current_limit_a=self.amp_limit_a, seed=self.seed)


class SimBackend(BackendBase):
    """Backend on :class:`models.rig_model.RigModel`, in virtual time.

    The first ``read()`` returns the initial state; each later ``read()`` first advances the rig by one
    period with the current last commanded, so read, compute, command, read ... is a sampled control loop.
    Paced by a wall clock it is the same simulation in real time: after a missed deadline the rig advances
    by every period that passed.
    """

    name = "sim"

    def __init__(self, options: SimOptions, period_s: float, clock: Clock | None = None):
        self.options = options
        # Samples are stamped on the loop's clock (wall or virtual); without one, on the rig's own time.
        self.clock = clock
        self.period_s = period_s
        self._config = options.rig_config(period_s)
        self.rig: RigModel | None = None
        self._current = 0.0
        self._started = False

    @property
    def config(self) -> RigModelConfig:
        return self._config

    def open(self) -> None:
        if self.rig is None:
            self.rig = RigModel(self._config)
            self._current = 0.0
            self._started = False

    def close(self) -> None:
        self._current = 0.0  # 0 A first, as every backend does
        self.rig = None

    def read(self) -> Sample:
        rig = self._require_open()
        now = self.clock.now() if self.clock is not None else None
        if not self._started:
            self._t0 = now
            self._started = True
        else:
            # One period per read; on a clock, as many as have passed, so that a loop that missed a
            # deadline finds the plant where a real rig would be (with the current held meanwhile).
            steps = 1 if now is None else max(1, int(round((now - self._t0) / self.period_s)) - rig.k)
            for _ in range(steps):
                rig.step(self._current)
        r = rig.read()
        flags = SampleFlag.OUTPUT_ENABLED if self._current > 0 else SampleFlag.NONE
        if r.current_limited:
            flags |= SampleFlag.CURRENT_LIMITED
        q = self._config.encoder_quantum_rad
        t = self.clock.now() if self.clock is not None else r.t_s
        return Sample(t_s=t, theta_rad=r.arm_count * q, current_a=r.current_meas_a, seq=r.k,
                      device_time_s=r.t_s, drum_rad=2 * math.pi * r.drum_count / self._config.drum_counts_per_rev,
                      flags=flags, damper_torque_nm=rig.damper_torque_nm)

    def command(self, current_a: float) -> None:
        self._require_open()
        self._current = float(current_a)

    def _require_open(self) -> RigModel:
        if self.rig is None:
            from control.errors import BackendError

            raise BackendError("sim backend is not open")
        return self.rig
