"""The mechanisms real MR dampers on benches show beside their hysteresis, each declared once.

A :class:`Mechanism` has a name (the ``effect`` of a finding), a description, its parameters as
:class:`~models.identification.params.ParamSpec` rows, a testability rule and one way of changing
the model, its *role*:

``inputs``
    changes what the element is driven by (:class:`BenchInputs`): a lag of the field behind the command,
    a delay of the motion channels;
``coefficients``
    changes the structure's own terms: bends of its affine current dependences (:func:`bent_affine`),
    shear thinning of its viscous term (:func:`sheared`);
``force``
    adds a force beside the element (a spring, the moving mass, an offset);
``output``
    filters the force the way the acquisition chain filtered the recorded one.

A mechanism with several *forms* (``measurement_filter``: a low-pass or a moving average on the force, or a
delay on the motion) is fitted one form at a time; forms on the same channel exclude each other.
Declarations are checked when they are made (here, at import) and across the library in
:mod:`models.identification.element_library`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.signal import lfilter, lfilter_zi

from models.errors import ParameterError
from models.identification.element_inputs import BenchInputs
from models.identification.params import ParamSpec

ROLES = ("inputs", "coefficients", "force", "output")


@dataclass(frozen=True)
class Form:
    """One way a mechanism can appear: the parameters it uses, the channel it acts on (forms on one channel
    exclude each other) and, when they differ from the mechanism's, its own role and ``apply``.

    ``estimate(tests) -> dict | None`` is an optional direct measurement of the form's parameters from the
    data (not a fit); when it returns values they are used as they are and only the baseline is refitted.
    """

    name: str
    params: tuple[str, ...]
    channel: str
    role: str | None = None
    apply: Callable | None = None
    estimate: Callable | None = None


@dataclass(frozen=True)
class Mechanism:
    """A candidate mechanism of the element diagnosis.

    Parameters
    ----------
    name : str
        The effect's name in findings.
    description : str
        What it is physically, one sentence.
    params : tuple of ParamSpec
        Its parameters; every one needs ``starts`` for the multi-start screening fit.
    role : str
        One of :data:`ROLES` (a form may have its own); fixes the signature of ``apply``: ``inputs``: (values, BenchInputs) ->
        BenchInputs; ``coefficients``: (values) -> {"alpha": bend, "c": bend, "v_shear": velocity}; ``force``: (values,
        BenchInputs) -> force [N]; ``output``: (values, force [N], dt_s) -> force [N]. ``values`` holds the
        active form's parameters only.
    apply : callable
        How it changes the model.
    testable : callable
        ``testable(tests) -> None | reason``: None when the tests can show the mechanism.
    forms : tuple of Form
        Ways it can appear; by default one form with every parameter.
    absorbed_by : frozenset of str
        Structures that already contain it (Spencer's accumulator spring is a ``stiffness``); it is not a
        candidate for them.
    overlaps : frozenset of str
        Mechanisms it makes redundant once accepted (a spring k0 (x - x0) contains a force offset).
    """

    name: str
    description: str
    params: tuple[ParamSpec, ...]
    role: str
    apply: Callable
    testable: Callable[[Sequence], str | None]
    forms: tuple[Form, ...] = ()
    absorbed_by: frozenset[str] = field(default_factory=frozenset)
    overlaps: frozenset[str] = field(default_factory=frozenset)

    def __post_init__(self) -> None:
        where = f"mechanism {self.name!r}"
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise ParameterError(f"{where}: the name must be an identifier")
        if not isinstance(self.description, str) or len(self.description.strip()) < 10:
            raise ParameterError(f"{where}: no description")
        if not self.params or not all(isinstance(p, ParamSpec) for p in self.params):
            raise ParameterError(f"{where}: params must be a non-empty tuple of ParamSpec")
        names = [p.name for p in self.params]
        if len(set(names)) != len(names):
            raise ParameterError(f"{where}: a parameter is declared twice ({names})")
        for p in self.params:
            if not p.starts:
                raise ParameterError(f"{where}: parameter {p.name!r} has no starting values for the screening fit")
        if self.role not in ROLES:
            raise ParameterError(f"{where}: role {self.role!r}, expected one of {', '.join(ROLES)}")
        for label in ("apply", "testable"):
            if not callable(getattr(self, label)):
                raise ParameterError(f"{where}: {label} is not callable")
        forms = self.forms or (Form(self.name, tuple(names), self.name),)
        forms = tuple(Form(f.name, tuple(f.params), f.channel, f.role or self.role, f.apply or self.apply,
                           f.estimate) for f in forms)
        object.__setattr__(self, "forms", forms)
        object.__setattr__(self, "absorbed_by", frozenset(self.absorbed_by))
        object.__setattr__(self, "overlaps", frozenset(self.overlaps))
        seen = set()
        for f in self.forms:
            if f.role not in ROLES:
                raise ParameterError(f"{where}: form {f.name!r} has role {f.role!r}, expected one of {', '.join(ROLES)}")
            if not callable(f.apply):
                raise ParameterError(f"{where}: form {f.name!r}: apply is not callable")
            if f.estimate is not None and not callable(f.estimate):
                raise ParameterError(f"{where}: form {f.name!r}: estimate is not callable")
            if f.name in seen:
                raise ParameterError(f"{where}: form {f.name!r} is declared twice")
            seen.add(f.name)
            if not f.params:
                raise ParameterError(f"{where}: form {f.name!r} has no parameters")
            unknown = [p for p in f.params if p not in names]
            if unknown:
                raise ParameterError(f"{where}: form {f.name!r} uses undeclared parameter {unknown[0]!r}")
        unused = [n for n in names if not any(n in f.params for f in self.forms)]
        if unused:
            raise ParameterError(f"{where}: parameter {unused[0]!r} is in no form")

    def spec(self, name: str) -> ParamSpec:
        return next(p for p in self.params if p.name == name)


# ------------------------------------------------------------------------------------------ testability
def switches_while_moving(test) -> bool:
    """True when the current changes while the piston moves (above 5 % of the test's top speed)."""
    i = np.asarray(test.current_a, dtype=float)
    di = np.flatnonzero(np.abs(np.diff(i)) > 1e-6)
    if di.size == 0:
        return False
    v = np.abs(np.asarray(test.velocity, dtype=float))
    return bool(np.any(v[di] > 0.05 * max(float(v.max()), 1e-12)))


def current_levels(tests) -> list[float]:
    """Distinct current levels (on a 0.01 A grid) held for at least 5 % of some test."""
    levels = set()
    for t in tests:
        i = np.round(np.asarray(t.current_a, dtype=float), 2)
        vals, counts = np.unique(i, return_counts=True)
        levels |= {float(v) for v, c in zip(vals, counts) if c >= 0.05 * i.size}
    return sorted(levels)


def _needs_switching(tests) -> str | None:
    if any(switches_while_moving(t) for t in tests):
        return None
    return ("no test changes the current while the piston moves; at constant current the field's lag "
            "leaves no mark on the force")


def peak_speeds(tests) -> list[float]:
    """Each test's peak speed (99th percentile of |v|), m/s."""
    return [float(np.percentile(np.abs(np.asarray(t.velocity, dtype=float)), 99)) for t in tests]


def _needs_speed_range(tests) -> str | None:
    speeds = peak_speeds(tests)
    if speeds and max(speeds) >= 1.3 * min(speeds):
        return None
    return ("every test reaches about the same peak speed; a viscous force that is not linear in velocity "
            "needs peak speeds at least 1.3 times apart")


def _needs_three_currents(tests) -> str | None:
    levels = current_levels(tests)
    if len(levels) >= 3:
        return None
    return (f"only {len(levels)} current level(s) {levels} A; a dependence that is not affine needs at least "
            "three (with two, any curve through them is a line)")


def _always(tests) -> str | None:
    return None


# ------------------------------------------------------------------------------------------ how they act
def _apply_lag(values, inputs: BenchInputs) -> BenchInputs:
    return inputs.replace(lag_eta=float(values["lag_eta"]))


def _apply_bend(values) -> dict[str, float]:
    return {"alpha": float(values["alpha_bend"]), "c": float(values["c_bend"])}


def _apply_shear(values) -> dict[str, float]:
    return {"v_shear": float(values["shear_velocity"])}


def _apply_velocity_lag(values, inputs: BenchInputs) -> BenchInputs:
    return inputs.replace(v=advance(inputs.v, float(values["velocity_lag"]) * inputs.dt_s, inputs.dt_s))


#: A velocity channel counts as computed from the displacement channel when, shifted by the best lag, it
#: matches the central difference of x to within this fraction of its spread.
VELOCITY_MATCH = 0.02


def velocity_channel_lag(test) -> tuple[float, float]:
    """(lag in sample periods, relative mismatch) of the test's velocity channel against the central
    difference of its displacement; a backward difference gives (0.5, ~0), a central one (0, ~0)."""
    from scipy.optimize import minimize_scalar

    x, v = np.asarray(test.x, dtype=float), np.asarray(test.velocity, dtype=float)
    dt = float(test.dt_s)
    ref = np.gradient(x, dt)[3:-3]
    spread = max(float(np.std(ref)), 1e-300)

    def mismatch(lag):
        return float(np.sqrt(np.mean((advance(v, lag * dt, dt)[3:-3] - ref) ** 2))) / spread

    res = minimize_scalar(mismatch, bounds=(-3.0, 3.0), method="bounded", options={"xatol": 1e-4})
    return float(res.x), float(res.fun)


def _estimate_velocity_lag(tests) -> dict | None:
    """The lag shared by all tests whose velocity channel is a difference of their displacement, in
    sample periods; None when some channel is an independent measurement or the lags disagree."""
    found = [velocity_channel_lag(t) for t in tests]
    if not found or any(m > VELOCITY_MATCH for _, m in found):
        return None
    lags = [lag for lag, _ in found]
    if max(lags) - min(lags) > 0.05 or abs(float(np.mean(lags))) < 0.05:
        return None
    return {"velocity_lag": float(np.mean(lags))}


def _apply_inertia(values, inputs: BenchInputs) -> np.ndarray:
    return values["mass"] * inputs.acceleration()


def _apply_offset(values, inputs: BenchInputs) -> np.ndarray:
    return np.full(inputs.n, float(values["force_offset"]))


def _apply_spring(values, inputs: BenchInputs) -> np.ndarray:
    return values["spring_k"] * (inputs.x - values["spring_x0"])


def _apply_motion_delay(values, inputs: BenchInputs) -> BenchInputs:
    d = float(values["motion_delay"])
    return inputs.replace(x=advance(inputs.x, d, inputs.dt_s), v=advance(inputs.v, d, inputs.dt_s))


def _apply_lowpass(values, force, dt_s):
    return first_order_lowpass(force, float(values["force_lowpass"]), dt_s)


def _apply_average(values, force, dt_s):
    return moving_average(force, float(values["force_average"]), dt_s)


def advance(signal: np.ndarray, delay_s: float, dt_s: float) -> np.ndarray:
    """``signal`` read ``delay_s`` later (linear between samples, held beyond the ends): the motion the
    damper saw when the recorded motion lags it by ``delay_s``.

    >>> advance(np.array([0.0, 1.0, 2.0, 3.0]), 0.5, 1.0).tolist()
    [0.5, 1.5, 2.5, 3.0]
    """
    t = dt_s * np.arange(signal.size)
    return np.interp(t + delay_s, t, signal)


def first_order_lowpass(f: np.ndarray, tau_s: float, dt_s: float) -> np.ndarray:
    """Causal first-order low-pass y' = (f - y) / tau of a signal linear between samples, exactly; starts
    settled (y_0 = f_0).

    >>> y = first_order_lowpass(np.r_[np.zeros(5), np.ones(2000)], 0.01, 1e-4)
    >>> round(float(y[5 + 100]), 4)    # tau after a step ramped over one sample: 1 - exp(-(tau + dt/2) / tau)
    0.634
    """
    f = np.asarray(f, dtype=float)
    if tau_s <= 0:
        return f
    a = float(np.exp(-dt_s / tau_s))
    b0 = 1.0 - tau_s * (1.0 - a) / dt_s
    b1 = 1.0 - a - b0
    b, den = [b0, b1], [1.0, -a]
    y, _ = lfilter(b, den, f, zi=lfilter_zi(b, den) * f[0])
    return y


def moving_average(f: np.ndarray, window_s: float, dt_s: float) -> np.ndarray:
    """Causal moving average over the last ``window_s`` seconds of a signal linear between samples,
    exactly (any window, not only whole samples); the signal is taken as constant before its start.

    >>> moving_average(np.array([0.0, 2.0, 4.0, 6.0]), 2.0, 1.0).tolist()
    [0.0, 0.5, 2.0, 4.0]
    """
    f = np.asarray(f, dtype=float)
    if window_s <= 0:
        return f
    n = f.size
    cum = np.concatenate([[0.0], np.cumsum(0.5 * dt_s * (f[1:] + f[:-1]))])
    s = np.arange(n) - window_s / dt_s          # window start in samples
    before = s < 0
    j = np.clip(np.floor(s).astype(int), 0, n - 2)
    tau = (s - j) * dt_s
    start = cum[j] + f[j] * tau + (f[j + 1] - f[j]) * tau**2 / (2.0 * dt_s)
    start = np.where(before, f[0] * s * dt_s, start)
    return (cum - start) / window_s


# ------------------------------------------------------------------------------------------ the library
CURRENT_LAG = Mechanism(
    "current_lag",
    "a first-order lag of the field behind the commanded current (coil inductance, driver, fluid), "
    "u' = -eta (u - i) as in Spencer et al. (1997)",
    (ParamSpec("lag_eta", "1/s", 2.0, 2e4, "log", starts=(30.0, 100.0, 300.0),
               description="lag rate eta (time constant 1/eta)"),),
    "inputs", _apply_lag, _needs_switching)

MEASUREMENT_FILTER = Mechanism(
    "measurement_filter",
    "the acquisition chain's mark on the record: a low-pass or moving average on the force channel, or "
    "a delay between the motion and force channels, or a velocity channel computed late (a backward "
    "difference)",
    (ParamSpec("force_lowpass", "s", 1e-4, 0.2, "log", starts=(0.002, 0.01),
               description="time constant of a first-order low-pass on the force"),
     ParamSpec("force_average", "s", 1e-4, 0.4, "log", starts=(0.005, 0.02),
               description="length of a moving average on the force"),
     ParamSpec("motion_delay", "s", -0.05, 0.05, "lin", 1e-3, starts=(0.003, -0.003, 0.01),
               description="how much the recorded motion lags the force (negative: it leads)"),
     ParamSpec("velocity_lag", "sample", -3.0, 3.0, "lin", 0.1, starts=(0.5, -0.5),
               description="how many sample periods the velocity channel lags the displacement (0.5: a "
                           "backward difference)")),
    "output", _apply_lowpass, _always,
    forms=(Form("force_lowpass", ("force_lowpass",), "force"),
           Form("force_average", ("force_average",), "force", apply=_apply_average),
           Form("motion_delay", ("motion_delay",), "motion", role="inputs", apply=_apply_motion_delay),
           Form("velocity_lag", ("velocity_lag",), "velocity", role="inputs", apply=_apply_velocity_lag,
                estimate=_estimate_velocity_lag)))

SHEAR_THINNING = Mechanism(
    "shear_thinning",
    "a viscous force that grows less than linearly with velocity (the fluid's shear thinning, as in a "
    "Herschel-Bulkley fluid): c v becomes c v / (1 + |v| / v_s)",
    (ParamSpec("shear_velocity", "m/s", 1e-3, 10.0, "log", starts=(0.1, 0.03),
               description="velocity at which the viscous force is half of c v"),),
    "coefficients", _apply_shear, _needs_speed_range)

STIFFNESS = Mechanism(
    "stiffness",
    "a spring beside the damper, k0 (x - x0): the gas accumulator or the rubber mounts",
    (ParamSpec("spring_k", "N/m", -1e6, 1e6, "lin", 1e3, starts=(1e3, -1e3),
               description="spring rate k0"),
     ParamSpec("spring_x0", "m", -0.2, 0.2, "lin", 1e-3, starts=(0.0,),
               description="displacement at which the spring force is zero")),
    "force", _apply_spring, _always, absorbed_by=frozenset({"spencer"}), overlaps=frozenset({"force_offset"}))

CURRENT_NONLINEARITY = Mechanism(
    "current_nonlinearity",
    "the friction and viscous coefficients not affine in current (magnetic saturation of the fluid "
    "and the coil): each bent at mid-current by a fraction of its full-current value",
    (ParamSpec("alpha_bend", "1", -0.9, 0.9, "lin", 0.1, starts=(0.1, -0.1),
               description="friction gain at half current above the line through 0 and full current, "
                           "as a fraction of its full-current value (> 0: saturating)"),
     ParamSpec("c_bend", "1", -0.9, 0.9, "lin", 0.1, starts=(0.1, -0.1),
               description="the same for the viscous coefficient")),
    "coefficients", _apply_bend, _needs_three_currents)

INERTIA = Mechanism(
    "inertia",
    "the moving mass between the load cell and the fluid (piston, rod, fixture): m x''",
    (ParamSpec("mass", "kg", -1e3, 1e4, "lin", 1.0, starts=(1.0,), description="moving mass"),),
    "force", _apply_inertia, _always)

FORCE_OFFSET = Mechanism(
    "force_offset",
    "a constant force: load-cell zero or the accumulator's preload",
    (ParamSpec("force_offset", "N", -1e4, 1e4, "lin", 10.0, starts=(10.0, -10.0), description="constant force"),),
    "force", _apply_offset, _always, absorbed_by=frozenset({"spencer", "bingham"}))
