"""Element-level diagnosis: which mechanism the bench model misses, its values, and what that buys.

1. Fit the structure alone (the baseline): parameter drift is not a structural cause.
2. Sort the library: mechanisms the structure already contains, mechanisms the tests cannot show (with
   the reason), and candidates.
3. Apply what the data show directly (a form whose values can be measured rather than fitted: a velocity
   channel computed as a backward difference of the displacement) when it does not make the held-out
   error worse.
4. Screen every other candidate by a score test: one simulation per starting value, its change of the
   residual projected orthogonally to what the current model's own parameters can do (their Jacobian at
   the fit). What is left is the part of the residual only the
   candidate explains, so a mechanism the baseline would half absorb is not ranked too high, and one
   that needs the baseline to move with it is not ranked too low.
5. Fit the most promising ``shortlist``: their own parameters first (the current model frozen), then
   nested on the current model (every parameter free), and score them on the held-out tests; accept the
   best if :func:`~models.identification.element_accept.judge` says it is clearly better. Repeat, so that
   two or three mechanisms can be found together.
6. Report what the final residual still correlates with: the leads when the library is not enough.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from models.errors import InputDataError
from models.identification.element_accept import MIN_GAIN, block_length, judge
from models.identification.element_evidence import residual_correlations
from models.identification.element_fit import BURN_IN, ElementFit, _simulate_on_test, kept, rms
from models.identification.element_library import CANDIDATES, MECHANISMS, Candidate, structure
from models.identification.element_model import BenchModel

#: Optimiser budgets (cost evaluations, Jacobians not counted) of the screening and the nested fits.
SCREEN_NFEV = 8
NESTED_NFEV = 40
#: Candidates refitted nested in each round.
SHORTLIST = 3


@dataclass
class ElementDiagnosis:
    """Result of :func:`diagnose_element`; every field but the models is JSON-ready.

    Attributes
    ----------
    model : str
    baseline, extended : dict
        ``params`` (rows: name, value, unit, description), ``nrmse_train``, ``nrmse_held_out`` (per test)
        and their RMS ``nrmse_train_rms``, ``nrmse_held_out_rms``.
    findings : list of dict
        ``effect`` (the mechanism), ``form``, ``params`` (name -> value in the final model; the values
        when it was found are ``params_when_found``), ``table`` (rows with units), ``how`` (fitted or
        measured from the data), ``nrmse_before``, ``nrmse_after``, ``verdict``.
    candidates : list of dict
        Everything tried, round by round.
    untestable : list of dict
        ``effect`` and ``reason`` for every mechanism the tests cannot show.
    absorbed : list of dict
        Mechanisms the structure already contains.
    residual_correlations : list of dict
        What the final residual correlates with, strongest first.
    warnings : list of str
    seconds : float
    """

    model: str
    baseline: dict
    findings: list[dict]
    candidates: list[dict]
    extended: dict
    untestable: list[dict]
    absorbed: list[dict]
    residual_correlations: list[dict]
    warnings: list[str] = field(default_factory=list)
    seconds: float = 0.0
    baseline_model: BenchModel | None = None
    extended_model: BenchModel | None = None

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("model", "baseline", "findings", "candidates", "extended",
                                              "untestable", "absorbed", "residual_correlations", "warnings",
                                              "seconds")}


def _summary(fit: ElementFit, held) -> dict:
    h = {t.name: fit.score(t) for t in held}
    return {"params": fit.params(), "table": fit.model_.rows(), "nrmse_train": dict(fit.nrmse_train_),
            "nrmse_held_out": h, "nrmse_train_rms": rms(fit.nrmse_train_.values()),
            "nrmse_held_out_rms": rms(h.values())}


def held_residuals(model: BenchModel, held) -> dict[str, np.ndarray]:
    """Each held-out test's residual after the burn-in, over its force spread."""
    out = {}
    for t in held:
        keep = kept(t)
        f = np.asarray(t.force)[keep]
        out[t.name] = (_simulate_on_test(model, t)[keep] - f) / float(np.std(f))
    return out


def _start_points(c: Candidate) -> list[dict]:
    n = max(len(p.starts) for p in c.params)
    return [{p.name: p.starts[k % len(p.starts)] for p in c.params} for k in range(n)]


def _base_for(c: Candidate, model: BenchModel) -> tuple[BenchModel, tuple[str, ...]] | None:
    """The model a candidate is added to, and the active forms it replaces; None when it cannot be added.

    A candidate that contains an accepted mechanism (a spring k0 (x - x0) contains an offset) replaces it,
    so an early, simpler explanation does not block the fuller one."""
    if c.key in model.active:
        return None
    replaced = []
    for a in model.candidates:
        if a.mechanism.name == c.mechanism.name and a.form.channel == c.form.channel:
            return None
        if c.mechanism.name in a.mechanism.overlaps:
            return None
        if a.mechanism.name in c.mechanism.overlaps:
            replaced.append(a.key)
    for key in replaced:
        model = model.without(key)
    return model, tuple(replaced)


def _basis(fit: ElementFit) -> np.ndarray | None:
    """Orthonormal basis of what the fit's free parameters can change in its residual."""
    if fit.jac_ is None or fit.jac_.size == 0:
        return None
    q, r = np.linalg.qr(fit.jac_)
    keep = np.abs(np.diag(r)) > 1e-10 * max(float(np.max(np.abs(np.diag(r)))), 1e-300)
    return q[:, keep]


def score_candidate(current: ElementFit, basis: np.ndarray | None, model: BenchModel) -> float:
    """Fraction of the current cost that ``model`` (the current model plus a candidate at some values) can
    remove beyond what the current parameters can: the score test of the candidate's direction."""
    r = current.residuals_
    d = current.residuals_for(model) - r
    if not np.all(np.isfinite(d)):
        return 0.0
    if basis is not None:
        d = d - basis @ (basis.T @ d)
        r = r - basis @ (basis.T @ r)
    den = float(d @ d)
    total = float(current.residuals_ @ current.residuals_)
    if den <= 0 or total <= 0:
        return 0.0
    return float((d @ r) ** 2 / den / total)


def _screen(current: ElementFit, basis, c: Candidate, base: BenchModel, train) -> tuple[float, dict | None, str]:
    """(score, starting values, how) of a candidate added to ``base``: its best start by the score test,
    or its values measured from the data."""
    if c.form.estimate is not None:
        est = c.form.estimate(train)
        if est is None:
            return 0.0, None, "nothing to measure in the data"
        return score_candidate(current, basis, base.with_candidate(c.key, est)), est, "measured from the data"
    best = (-1.0, None)
    for start in _start_points(c):
        sc = score_candidate(current, basis, base.with_candidate(c.key, start))
        if sc > best[0]:
            best = (sc, start)
    return best[0], best[1], "fitted"


def _fit_own(current: ElementFit, c: Candidate, base: BenchModel, start: dict, how: str, train,
             progress) -> ElementFit:
    """The candidate's own parameters fitted with the rest frozen (or kept, when measured)."""
    m = base.with_candidate(c.key, start)
    free = [p.name for p in c.params] if how == "fitted" else []
    return ElementFit(current.model, start=m, free=free, max_nfev=SCREEN_NFEV, progress=progress).fit(train)


#: A shortlisted candidate with fewer parameters is preferred when its held-out NRMSE is within this
#: fraction of the best one (a spring k0 (x - x0) also fits a pure offset, with a weak spring far away).
OCCAM_MARGIN = 0.02


def _simplest_good(results):
    """The candidate with the fewest parameters among those within :data:`OCCAM_MARGIN` of the best."""
    best = min(r[0] for r in results)
    good = [r for r in results if r[0] <= best * (1.0 + OCCAM_MARGIN)]
    return min(good, key=lambda r: (len(r[1].params), r[0]))


def diagnose_element(model: str, train: Sequence, held: Sequence, *, candidates: Sequence[Candidate] = CANDIDATES,
                     max_effects: int = 3, shortlist: int = SHORTLIST, min_gain: float = MIN_GAIN,
                     progress: Callable[[str], None] | None = None) -> ElementDiagnosis:
    """Fit ``model`` to ``train``, then find which mechanisms it misses, judged on ``held``.

    Parameters
    ----------
    model : str
        Element structure (``bouc-wen``, ``spencer``, ``dahl``, ``lugre``, ``bingham``).
    train, held : sequence of ElementTest
        Tests to fit on and tests to judge candidates on.
    candidates : sequence of Candidate
        The library to try (default: every form of every mechanism).
    max_effects : int
        Most mechanisms to accept.
    shortlist : int
        Candidates refitted nested per round.
    min_gain : float
        Relative held-out gain a candidate needs (see :func:`~models.identification.element_accept.judge`).
    progress : callable, optional
        Called with a short text at each step.

    Returns
    -------
    ElementDiagnosis
    """
    t_start = time.perf_counter()
    train, held = list(train), list(held)
    if not train or not held:
        raise InputDataError("diagnose_element needs training tests and held-out tests")
    st = structure(model)
    say = progress or (lambda s: None)
    say(f"{model}: fitting the baseline")
    base = ElementFit(model, progress=progress).fit(train)
    baseline = _summary(base, held)

    absorbed, untestable, tried = [], [], []
    for m in MECHANISMS:
        if not any(c.mechanism is m for c in candidates):
            continue
        if model in m.absorbed_by:
            absorbed.append({"effect": m.name, "reason": f"part of the {model} structure"})
            continue
        why = m.testable(train)
        where = "training"
        if why is None:
            why, where = m.testable(held), "held-out"
        if why is not None:
            untestable.append({"effect": m.name, "reason": f"{why} (in the {where} tests)"})
            continue
        tried.append(m)
    pool = [c for c in candidates if c.mechanism in tried]
    searched = [c for c in pool if c.form.estimate is None]

    dts = {t.name: float(t.dt_s) for t in held}
    blocks = {t.name: block_length(t) for t in held}
    current, current_held = base, baseline["nrmse_held_out"]
    current_res = held_residuals(base.model_, held)
    pinned: set[str] = set()
    findings, log = [], []
    # Round 0: what the data show directly (a velocity channel that is a backward difference of the
    # displacement is a fact of the file, measured to many digits, not a hypothesis): applied when it
    # does not make the held-out error worse, before any mechanism is searched for.
    for c in [c for c in pool if c.form.estimate is not None]:
        est = c.form.estimate(train)
        if est is None:
            log.append({"round": 0, "effect": c.mechanism.name, "form": c.form.name, "key": c.key,
                        "how": "measured from the data", "note": "nothing to measure in the data"})
            continue
        say(f"{model}: refitting with {c.key} measured from the data")
        free = [n for n in current.model_.table.names if n not in pinned]
        f = ElementFit(model, start=current.model_.with_candidate(c.key, est), free=free, max_nfev=NESTED_NFEV,
                       progress=progress).fit(train)
        h = {t.name: f.score(t) for t in held}
        before, after = rms(current_held.values()), rms(h.values())
        text = (f"measured from the data; held-out NRMSE {before:.4f} -> {after:.4f}: "
                f"{'applied' if after < before else 'not applied (no better)'}")
        log.append({"round": 0, "effect": c.mechanism.name, "form": c.form.name, "key": c.key,
                    "how": "measured from the data", "nrmse_train": rms(f.nrmse_train_.values()),
                    "nrmse_held_out": after, "params": est, "verdict": text})
        if after < before:
            findings.append({"effect": c.mechanism.name, "form": c.form.name, "key": c.key,
                             "how": "measured from the data", "params": dict(est),
                             "table": f.model_.rows(list(est)), "nrmse_before": before, "nrmse_after": after,
                             "relative_gain": 1.0 - (after / before) ** 2, "verdict": text,
                             "description": c.mechanism.description, "replaces": []})
            pinned |= set(est)
            current, current_held = f, h
            current_res = held_residuals(f.model_, held)
    for round_no in range(1, max_effects + 1):
        screened = []
        basis = _basis(current)
        for c in searched:
            placed = _base_for(c, current.model_)
            if placed is None:
                continue
            base_model, replaced = placed
            say(f"{model}, round {round_no}: screening {c.key}")
            score, start, how = _screen(current, basis, c, base_model, train)
            entry = {"round": round_no, "effect": c.mechanism.name, "form": c.form.name, "key": c.key, "how": how,
                     "score": score}
            if replaced:
                entry["replaces"] = list(replaced)
            if start is None:
                log.append({**entry, "note": how})
                continue
            screened.append((-score, c, start, how, entry, base_model, replaced))
        screened.sort(key=lambda x: x[0])
        results = []
        for rank, (_, c, start, how, entry, base_model, replaced) in enumerate(screened):
            # a form measured from the data costs no search, and one that would replace an accepted,
            # simpler mechanism cannot be ranked against the current residual: both are always refitted
            if rank < shortlist or how != "fitted" or replaced:
                say(f"{model}, round {round_no}: fitting {c.key}")
                s = _fit_own(current, c, base_model, start, how, train, progress)
                entry.update(params_screened={p.name: s.model_.values[p.name] for p in c.params})
                keep = pinned | ({p.name for p in c.params} if how != "fitted" else set())
                free = [n for n in s.model_.table.names if n not in keep]
                f = ElementFit(model, start=s.model_, free=free, max_nfev=NESTED_NFEV, progress=progress).fit(train)
                h = {t.name: f.score(t) for t in held}
                results.append((rms(h.values()), c, f, how, h, replaced))
                entry.update(nrmse_train=rms(f.nrmse_train_.values()), nrmse_held_out=rms(h.values()),
                             params={p.name: f.model_.values[p.name] for p in c.params})
            log.append(entry)
        if not results:
            break
        h_rms, c, f, how, h, replaced = _simplest_good(results)
        res = held_residuals(f.model_, held)
        verdict = judge(current_res, res, dts, blocks, min_gain=min_gain)
        log.append({"round": round_no, "effect": c.mechanism.name, "form": c.form.name, "key": c.key,
                    "verdict": verdict.text})
        if not verdict.accepted:
            break
        findings = [fd for fd in findings if fd["key"] not in replaced]
        findings.append({"effect": c.mechanism.name, "form": c.form.name, "key": c.key, "how": how,
                         "params": {p.name: f.model_.values[p.name] for p in c.params},
                         "table": f.model_.rows([p.name for p in c.params]),
                         "nrmse_before": rms(current_held.values()), "nrmse_after": h_rms,
                         "relative_gain": verdict.relative_gain, "verdict": verdict.text,
                         "description": c.mechanism.description, "replaces": list(replaced)})
        if how != "fitted":
            pinned |= {p.name for p in c.params}
        current, current_held, current_res = f, h, res
    for fd in findings:  # values in the final model (every round refits all of them)
        fd["params_when_found"] = fd["params"]
        fd["params"] = {k: current.model_.values[k] for k in fd["params"]}
        fd["table"] = current.model_.rows(list(fd["params"]))
    extended = _summary(current, held)
    say(f"{model}: residual evidence")
    corr = residual_correlations(train + held, lambda t: _simulate_on_test(current.model_, t), BURN_IN)
    warnings = []
    if not findings and corr:
        top = corr[0]
        lag = f" at a lag of {1e3 * top['lag_s']:+.0f} ms" if top["lag_s"] else ""
        warnings.append(f"no mechanism in the library clearly lowers the held-out error; the residual correlates "
                        f"most with {top['signal']}{lag} ({top['correlation']:+.2f})")
    return ElementDiagnosis(model=st.name, baseline=baseline, findings=findings, candidates=log, extended=extended,
                            untestable=untestable, absorbed=absorbed, residual_correlations=corr,
                            warnings=warnings, seconds=time.perf_counter() - t_start,
                            baseline_model=base.model_, extended_model=current.model_)


def nrmse_table(d: ElementDiagnosis) -> dict:
    """Train and held-out NRMSE before and after the diagnosis, as one flat dict."""
    return {"nrmse_train_before": d.baseline["nrmse_train_rms"], "nrmse_held_out_before": d.baseline["nrmse_held_out_rms"],
            "nrmse_train_after": d.extended["nrmse_train_rms"], "nrmse_held_out_after": d.extended["nrmse_held_out_rms"],
            "found": [f["key"] for f in d.findings]}


__all__ = ["ElementDiagnosis", "diagnose_element", "nrmse_table"]
