"""Output-error fits of damper elements to bench data (force from imposed motion and current), and the
element-level diagnosis.

The model force is the element's force (Bouc-Wen, Dahl or LuGre simulated under the measured velocity;
Bingham is memoryless and fitted by linear least squares) plus, as candidate extensions, a force offset,
the inertia of the moving parts (m a) and a quadratic current dependence of c(i) and alpha(i). Each test's
residual is divided by its own force spread, so a 0 A test counts as much as a 1 A one; the first
``burn_in`` of each test is left out while the hysteresis state forgets its unknown start.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from models.element_sim import simulate_element
from models.elements import BoucWenDamper, DahlDamper, LuGreDamper
from models.errors import ParameterError
from models.friction import BinghamDamper
from models.identification.data import ElementTest
from models.plant import PlantExtensions

#: (name, transform, lower, upper) of the free parameters per model, in SI (N, m, s, A).
FREE = {
    "bouc-wen": (("c1", "log", 1.0, 1e6), ("c2", "log", 1.0, 1e6), ("alpha1", "log", 1e-2, 1e6),
                 ("alpha2", "log", 1e-2, 1e6), ("beta", "lin", -1e6, 1e6), ("gamma", "lin", -1e6, 1e6)),
    "dahl": (("rho", "log", 1.0, 1e7), ("k_x", "log", 1.0, 1e6), ("k_wa", "log", 1e-2, 1e6),
             ("k_wb", "log", 1e-2, 1e6)),
    "lugre": (("sigma0", "log", 1e2, 1e10), ("f_coulomb", "log", 1e-2, 1e6), ("v_stribeck", "log", 1e-5, 1.0),
              ("c1", "log", 1.0, 1e6), ("c2", "log", 1.0, 1e6), ("alpha2", "log", 1e-3, 1e3)),
}
EXTRA = {"force_offset_n": ("lin", -1e4, 1e4, 10.0), "mass_kg": ("lin", -1e3, 1e4, 1.0),
         "alpha_quadratic": ("lin", -1e6, 1e6, 100.0), "c_quadratic": ("lin", -1e6, 1e6, 100.0)}


def start_damper(model: str, tests: Sequence[ElementTest]):
    """Starting values scaled to the data: friction level and viscous slope from the 0 A and top currents."""
    f0 = max(np.percentile(np.abs(t.force), 90) for t in tests if t.current_a[0] == min(x.current_a[0] for x in tests))
    ftop = max(np.percentile(np.abs(t.force), 90) for t in tests)
    vmax = max(np.max(np.abs(t.velocity)) for t in tests)
    imax = max(float(t.current_a.max()) for t in tests) or 1.0
    fric0 = 0.6 * f0
    fric1 = 0.6 * (ftop - f0) / imax
    c0 = 0.4 * f0 / vmax
    c1 = 0.4 * (ftop - f0) / vmax / imax
    delta = 1e4  # 1/m: the Bouc-Wen z scale is fixed (exact redundancy); transition over about 0.1 mm
    if model == "bouc-wen":
        return BoucWenDamper(c1=c0, c2=max(c1, 1.0), alpha1=fric0, alpha2=max(fric1, 1e-2), gamma=delta / 2,
                             beta=delta / 2, delta=delta, n=1.0)
    if model == "dahl":
        return DahlDamper(rho=delta, k_wa=fric0, k_wb=max(fric1, 1e-2), k_x=c0)
    if model == "lugre":
        return LuGreDamper(sigma0=fric0 * delta, sigma1=0.0, f_coulomb=fric0, f_static=fric0 * 1.2,
                           v_stribeck=0.1 * vmax, c1=c0, c2=max(c1, 1.0), alpha1=1.0,
                           alpha2=max(fric1 / fric0, 1e-3))
    raise ParameterError(f"element model {model!r}: expected bouc-wen, dahl, lugre or bingham")


@dataclass
class ElementModel:
    """A damper element plus the extensions the element diagnosis may add."""

    damper: object
    force_offset_n: float = 0.0
    mass_kg: float = 0.0
    alpha_quadratic: float = 0.0
    c_quadratic: float = 0.0

    def predict(self, test: ElementTest, substeps: int) -> np.ndarray:
        v = test.velocity
        extra = self.force_offset_n + self.mass_kg * np.gradient(v, test.t_s)
        if isinstance(self.damper, BinghamDamper):
            i = test.current_a
            f = self.damper.force(v, i) + (self.c_quadratic * v + self.alpha_quadratic * np.sign(v)) * i * i
            return f + extra
        ext = PlantExtensions(alpha_quadratic=self.alpha_quadratic, c_quadratic=self.c_quadratic)
        tr = simulate_element(self.damper, v, n_samples=test.t_s.size, dt_s=test.dt_s, current_a=test.current_a,
                              substeps=substeps, velocity_interp="linear", check=False, extensions=ext)
        return tr.torque + extra


def nrmse(pred: np.ndarray, meas: np.ndarray) -> float:
    """RMSE over the measured force's standard deviation."""
    r = pred - meas
    return float(np.sqrt(np.mean(np.where(np.isfinite(r), r, 1e9) ** 2)) / np.std(meas))


class ElementFit:
    """Fit an element model (with optional extensions) to bench tests; learned results end in ``_``."""

    def __init__(self, model: str, extras: Sequence[str] = (), *, start: ElementModel | None = None,
                 burn_in: float = 0.15, max_nfev: int = 200, progress=None):
        if model not in FREE and model != "bingham":
            raise ParameterError(f"element model {model!r}: expected {', '.join(FREE)} or bingham")
        unknown = [e for e in extras if e not in EXTRA]
        if unknown:
            raise ParameterError(f"unknown extension {unknown[0]!r}; known: {', '.join(EXTRA)}")
        self.model = model
        self.extras = tuple(extras)
        self.start = start
        self.burn_in = burn_in
        self.max_nfev = max_nfev
        self.progress = progress

    def _substeps(self, test: ElementTest) -> int:
        return max(2, int(math.ceil(test.dt_s / 2.5e-4)))

    def fit(self, tests: Sequence[ElementTest]) -> ElementFit:
        self.tests_ = list(tests)
        if self.model == "bingham":
            self.model_ = self._fit_bingham(tests)
        else:
            self.model_ = self._fit_memory(tests)
        self.nrmse_train_ = {t.name: self.score(t) for t in tests}
        return self

    def score(self, test: ElementTest) -> float:
        keep = slice(int(self.burn_in * test.t_s.size), None)
        return nrmse(self.model_.predict(test, self._substeps(test))[keep], test.force[keep])

    def _fit_bingham(self, tests):
        # F = (fc0 + fc1 i) sgn v + (c0 + c1 i) v + f0 (+ extensions) is linear in its parameters
        rows, rhs, w = [], [], []
        for t in tests:
            v, i, s = t.velocity, t.current_a, np.sign(t.velocity)
            cols = [s, s * i, v, v * i, np.ones_like(v)]
            if "mass_kg" in self.extras:
                cols.append(np.gradient(v, t.t_s))
            if "alpha_quadratic" in self.extras:
                cols.append(s * i * i)
            if "c_quadratic" in self.extras:
                cols.append(v * i * i)
            scale = 1.0 / np.std(t.force)
            rows.append(np.column_stack(cols) * scale)
            rhs.append(t.force * scale)
        coef, *_ = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)
        k = 5
        extra = {}
        for name in ("mass_kg", "alpha_quadratic", "c_quadratic"):
            if name in self.extras:
                extra[name] = float(coef[k])
                k += 1
        damper = BinghamDamper(f_c0=max(float(coef[0]), 0.0), f_c1=float(coef[1]), c0=float(coef[2]),
                               c1=float(coef[3]), f0=float(coef[4]))
        return ElementModel(damper, **extra)

    def _fit_memory(self, tests):
        base = self.start or ElementModel(start_damper(self.model, tests))
        spec = FREE[self.model]
        names = [s[0] for s in spec] + list(self.extras)

        def to_z(name, value):
            if name in EXTRA:
                return value / EXTRA[name][3]
            kind = dict((s[0], s[1]) for s in spec)[name]
            return math.log(max(value, 1e-12)) if kind == "log" else value / 1000.0

        def from_z(name, z):
            if name in EXTRA:
                return z * EXTRA[name][3]
            kind = dict((s[0], s[1]) for s in spec)[name]
            return math.exp(z) if kind == "log" else z * 1000.0

        def bounds(name):
            if name in EXTRA:
                _, lo, hi, sc = EXTRA[name]
                return lo / sc, hi / sc
            _, kind, lo, hi = next(s for s in spec if s[0] == name)
            return (math.log(lo), math.log(hi)) if kind == "log" else (lo / 1000.0, hi / 1000.0)

        def build(z):
            vals = {n: from_z(n, zi) for n, zi in zip(names, z)}
            d_vals = {n: v for n, v in vals.items() if n not in EXTRA}
            try:
                damper = dataclasses.replace(base.damper, **d_vals)
            except ValueError:
                return None
            return ElementModel(damper, **{n: vals.get(n, getattr(base, n)) for n in EXTRA})

        count = [0]

        def residuals(z):
            count[0] += 1
            if self.progress and count[0] % 20 == 0:
                self.progress(f"{self.model} element fit: {count[0]} evaluations (at most about "
                              f"{self.max_nfev * (len(z) + 1)})")
            m = build(z)
            parts = []
            for t in tests:
                keep = slice(int(self.burn_in * t.t_s.size), None)
                if m is None:
                    parts.append(np.full(t.t_s.size - keep.start, 10.0))
                    continue
                r = (m.predict(t, self._substeps(t)) - t.force)[keep] / np.std(t.force)
                parts.append(np.where(np.isfinite(r), r, 10.0))
            return np.concatenate(parts)

        z0 = []
        for n in names:
            v = getattr(base.damper, n) if n not in EXTRA else getattr(base, n)
            z0.append(to_z(n, v))
        lo, hi = zip(*(bounds(n) for n in names))
        z0 = np.clip(z0, np.array(lo) + 1e-9, np.array(hi) - 1e-9)
        res = least_squares(residuals, z0, bounds=(lo, hi), x_scale="jac", diff_step=1e-4, max_nfev=self.max_nfev)
        self.success_ = bool(res.success)
        return build(res.x)

    def params(self) -> dict:
        d = dataclasses.asdict(self.model_.damper)
        for n in EXTRA:
            if n in self.extras:
                d[n] = getattr(self.model_, n)
        return d


@dataclass
class ElementDiagnosis:
    baseline: dict
    findings: list[dict]
    candidates: list[dict]
    extended: dict
    baseline_model: ElementModel | None = None
    extended_model: ElementModel | None = None


#: Candidate extensions at element level: name -> extension parameters.
ELEMENT_LIBRARY = {
    "inertia": ("mass_kg",),
    "force_offset": ("force_offset_n",),
    "current_nonlinearity": ("alpha_quadratic", "c_quadratic"),
}


def _rms(values) -> float:
    return float(np.sqrt(np.mean(np.square(list(values)))))


def diagnose_element(model: str, train, held, *, min_gain: float = 0.10, progress=None) -> ElementDiagnosis:
    """Baseline fit, then the element library greedily, each candidate judged on held-out NRMSE."""
    base = ElementFit(model, progress=progress).fit(train)
    base_held = {t.name: base.score(t) for t in held}
    current, current_held, extras = base, _rms(base_held.values()), ()
    findings, candidates = [], []
    levels = set().union(*({round(float(x), 3) for x in np.unique(t.current_a)} for t in train + held))
    for _round in range(2):
        results = []
        for name, params in ELEMENT_LIBRARY.items():
            if name in {f["effect"] for f in findings}:
                continue
            if name == "current_nonlinearity" and len(levels) < 3:
                continue
            start = None if model == "bingham" else current.model_
            if progress:
                progress(f"trying {name}")
            f = ElementFit(model, extras + params, start=start, max_nfev=120, progress=progress).fit(train)
            h = _rms(f.score(t) for t in held)
            results.append((h, name, f))
            candidates.append({"round": _round + 1, "effect": name, "nrmse_held_out": h,
                               "params": {p: getattr(f.model_, p) for p in params}})
        if not results:
            break
        h, name, f = min(results, key=lambda x: x[0])
        if current_held - h < min_gain * current_held:
            break
        findings.append({"effect": name, "params": {p: getattr(f.model_, p) for p in ELEMENT_LIBRARY[name]},
                         "nrmse_before": current_held, "nrmse_after": h})
        current, current_held, extras = f, h, extras + ELEMENT_LIBRARY[name]
    return ElementDiagnosis(
        baseline={"nrmse_train": base.nrmse_train_, "nrmse_held_out": base_held,
                  "nrmse_held_out_rms": _rms(base_held.values())},
        findings=findings, candidates=candidates,
        extended={"params": current.params(), "nrmse_train": current.nrmse_train_,
                  "nrmse_held_out_rms": current_held},
        baseline_model=base.model_, extended_model=current.model_)
