"""What real dampers do at velocity reversal: a compliance in series with the damper and a backlash with
impact, each checked against scipy's solve_ivp of its own equations (written here, not the project's
kernels) and hidden in bench data that solve_ivp generates.

The data: a Bouc-Wen damper of the UTFSM damper's size (forces 100 N to 1.5 kN) under the standard
programme's sines and random motions at 0, 0.5 and 1 A, integrated by solve_ivp (LSODA, dense
output read at the samples), recorded at 100 Hz (the shaking table's rate) or 1 kHz (the friction damper's), with white force
noise, a force quantum and a load-cell offset the diagnosis is not told. The offset is a real effect of
the record: ``force_offset`` may be named beside the hidden mechanism, nothing else may.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sas_rig.models.errors import ParameterError
from sas_rig.models.identification.core.data import ElementTest
from sas_rig.models.identification.element.diagnose import diagnose_element
from sas_rig.models.identification.element.inputs import ElementInputs
from sas_rig.models.identification.element.model import ElementModel
from sas_rig.models.identification.element.structures import gamma_beta
from sas_rig.models.identification.element.synthetic import bench_programme, sine, utfsm_like_bouc_wen
from sas_rig.models.identification.mechanisms.series_compliance import needs_resolved_reversals, needs_reversals

TRUTH = utfsm_like_bouc_wen()
SERIES = {"series_stiffness": 2e6}
#: The contact: k_c = 2e7 N/m, c_c = 500 N s/m on 3 kg, ringing at sqrt(k_c / m) / (2 pi) = 411 Hz.
CONTACT = {"contact_stiffness": 2e7, "contact_damping": 500.0}
BACKLASH = {"backlash_gap": 3e-4, "backlash_mass": 3.0,
            "contact_frequency": float(np.sqrt(2e7 / 3.0) / (2 * np.pi)),
            "contact_damping_ratio": float(500.0 / (2 * np.sqrt(2e7 * 3.0)))}


# ------------------------------------------------------------------------------------------ the reference
def _parts(current: float):
    v = TRUTH.all_values()
    gamma, beta = gamma_beta(v)
    return v["c1"] + v["c2"] * current, v["alpha1"] + v["alpha2"] * current, v["delta"], gamma, beta


def _z_rate(v, z, delta, gamma, beta):
    """Bouc-Wen (n = 1) in the project's convention: gamma with |v| z, beta with v |z|."""
    return delta * v - gamma * abs(v) * z - beta * v * abs(z)


def _contact(xa, va, xp, vp):
    r, half = xa - xp, 0.5 * BACKLASH["backlash_gap"]
    pen = abs(r) - half
    if pen <= 0:
        return 0.0
    s = 1.0 if r > 0 else -1.0
    return s * max(CONTACT["contact_stiffness"] * pen + CONTACT["contact_damping"] * s * (va - vp), 0.0)


def reference(motion, current: float, effect: str | None):
    """The load cell's force as a function of time, by solve_ivp (dense output) over the motion: the plain
    element, behind a series spring (the DAE written as an ODE in the damper's displacement), or behind a
    gap with a mass and a contact."""
    t_end = motion.duration_s
    c, a, delta, gamma, beta = _parts(current)

    motion_at = motion.x_v

    if effect is None:
        def rhs(tt, y):
            return [_z_rate(motion_at(tt)[1], y[0], delta, gamma, beta)]
        sol = solve_ivp(rhs, (0.0, t_end), [0.0], method="LSODA", dense_output=True, rtol=1e-9, atol=1e-9,
                        max_step=2e-4)
        return lambda t: c * motion.v(t) + a * sol.sol(t)[0]
    if effect == "series":
        k_s = SERIES["series_stiffness"]

        def rhs(tt, y):
            v_d = (k_s * (motion_at(tt)[0] - y[0]) - a * y[1]) / c
            return [v_d, _z_rate(v_d, y[1], delta, gamma, beta)]
        # LSODA (stiff when it must be): Radau gave the same force to 2e-7 of its spread, 13x slower
        sol = solve_ivp(rhs, (0.0, t_end), [0.0, 0.0], method="LSODA", dense_output=True, rtol=1e-9,
                        atol=[1e-12, 1e-9], max_step=2e-4)
        return lambda t: k_s * (motion.x(t) - sol.sol(t)[0])
    m = BACKLASH["backlash_mass"]

    def rhs(tt, y):
        xa, va = motion_at(tt)
        return [y[1], (_contact(xa, va, y[0], y[1]) - c * y[1] - a * y[2]) / m,
                _z_rate(y[1], y[2], delta, gamma, beta)]
    sol = solve_ivp(rhs, (0.0, t_end), [0.0, 0.0, 0.0], method="LSODA", dense_output=True, rtol=1e-9,
                    atol=[1e-12, 1e-9, 1e-9], max_step=2e-5)

    def force(t):
        y = sol.sol(np.clip(t, 0.0, t_end))
        return np.array([_contact(xa, va, xp, vp) for xa, va, xp, vp in zip(motion.x(t), motion.v(t), y[0], y[1])])
    return force


def recorded(motion, current: float, force, dt_s: float, *, noise_n: float, quantum_n: float, offset_n: float,
             seed: int) -> ElementTest:
    """The motion's test as a load cell at ``dt_s`` records ``force`` (a reference's function of time)."""
    t = dt_s * np.arange(int(round(motion.duration_s / dt_s)) + 1)
    f = force(t) + offset_n
    f = f + np.random.default_rng(seed).normal(0.0, noise_n, t.size)
    f = quantum_n * np.round(f / quantum_n)
    return ElementTest(motion.name, t, motion.x(t), f, np.full(t.size, current), v=motion.v(t))


def _current(motion) -> float:
    """The programme without current steps holds each test at one current (the reference integrates each
    as one smooth problem)."""
    return float(motion.current(np.zeros(1))[0])


#: (sample period, noise sd, quantum, load-cell offset) of each rate's records, N.
RECORDS = {100: (1e-2, 2.0, 1.0, 8.0), 1000: (1e-3, 3.0, 0.5, 12.0)}


@functools.cache
def _solved(effect: str | None):
    """(motion, current, reference force) of every training and held-out motion, solved once per effect: the
    records at every rate sample the same solutions (the backlash's take 16 s)."""
    train_m, held_m = bench_programme(switching=False)
    return tuple([(m, _current(m), reference(m, _current(m), effect)) for m in ms] for ms in (train_m, held_m))


@functools.cache
def programme(effect: str | None, rate_hz: int, draw: int = 0):
    """(training, held-out) records; ``draw`` picks the noise (0: the suite's; benchmarks/reversal_seeds.py
    tries others)."""
    dt, noise, quantum, offset = RECORDS[rate_hz]
    train, held = _solved(effect)
    make = functools.partial(recorded, dt_s=dt, noise_n=noise, quantum_n=quantum, offset_n=offset)
    return ([make(m, i, f, seed=1000 * draw + 10 + k) for k, (m, i, f) in enumerate(train)],
            [make(m, i, f, seed=1000 * draw + 50 + k) for k, (m, i, f) in enumerate(held)])


# ------------------------------------------------------------------------------------------ the kernels
def _model_force(model: ElementModel, motion, current: float, dt_s: float) -> np.ndarray:
    t = dt_s * np.arange(int(round(motion.duration_s / dt_s)) + 1)
    return model.force(ElementInputs(motion.x(t), motion.v(t), np.full(t.size, current), dt_s))


def _errors(model, motion, current, dt_s, effect, slack):
    """(worst sample, RMS error, plain element's RMS difference) against the reference, over its spread.
    The worst sample is measured outside the band the reference sweeps within ``slack`` sample periods of
    the sample's instant."""
    t = dt_s * np.arange(int(round(motion.duration_s / dt_s)) + 1)
    f_ref = reference(motion, current, effect)
    ref = f_ref(t)
    band = np.array([ref] + [f_ref(t + s * dt_s) for s in (-slack, slack)] if slack else [ref])
    got, plain = _model_force(model, motion, current, dt_s), _model_force(TRUTH, motion, current, dt_s)
    outside = np.maximum(np.maximum(got - band.max(axis=0), band.min(axis=0) - got), 0.0)
    spread = float(np.std(ref))
    return (float(np.max(outside)) / spread, float(np.std(got - ref)) / spread,
            float(np.std(plain - ref)) / spread)


#: (effect, mechanism values, motion, rate [Hz], the effect's least size, worst sample, RMS error, slack
#: in sample periods), the sizes as fractions of the reference force's spread. The series spring's effect
#: is 10 to 30 % of the spread: within half a per cent of the tight reference (at 100 Hz on ten substeps
#: per sample; in one step per sample the worst sample was 2 % off). The gap and the impacts are 19 to 25 %: the
#: trapezoidal steps (25 per ringing period) keep the RMS error within 1 % and the worst sample within
#: 5 % (the ringing's phase at 0 A, lightly damped) of the band the reference sweeps within 0.15 of a
#: sample: at an impact the force rises by k_c times the closing speed, 200 N per sample at 3 kHz, so a
#: micrometre of the piston's place in the gap moves the first contact sample by tens of newtons.
AGAINST_SOLVE_IVP = {
    "series-100Hz": ("series", ("series_compliance", SERIES), (0.01, 1.0, 3), 100, 0.08, 0.005, 0.004, 0.0),
    "series-1kHz": ("series", ("series_compliance", SERIES), (0.01, 1.0, 3), 1000, 0.08, 0.005, 0.004, 0.0),
    "backlash-1kHz": ("backlash", ("backlash_impact", BACKLASH), (0.002, 5.0, 4), 1000, 0.15, 0.05, 0.01, 0.15),
    "backlash-3kHz": ("backlash", ("backlash_impact", BACKLASH), (0.002, 5.0, 4), 3000, 0.15, 0.05, 0.01, 0.15),
}


@pytest.mark.parametrize("current", [0.0, 1.0])
@pytest.mark.parametrize("case", list(AGAINST_SOLVE_IVP))
def test_the_kernels_match_solve_ivp(case, current):
    effect, (key, values), (amp, freq, cycles), rate_hz, size, worst_tol, rms_tol, slack = AGAINST_SOLVE_IVP[case]
    model = TRUTH.with_candidate(key, values)
    worst, rms_err, plain = _errors(model, sine(amp, freq, current, cycles), current, 1.0 / rate_hz, effect, slack)
    assert plain > size
    assert worst < worst_tol
    assert rms_err < rms_tol


@pytest.mark.parametrize("plain_model", [TRUTH, ElementModel("dahl", {"rho": 2e3, "k_x": 3e3, "k_wa": 100.0,
                                                                   "k_wb": 400.0})], ids=["bouc-wen", "dahl"])
def test_a_stiff_series_spring_is_the_plain_element(plain_model):
    m = sine(0.01, 1.0, 0.5, 3)
    plain = _model_force(plain_model, m, 0.5, 1e-3)
    stiff = _model_force(plain_model.with_candidate("series_compliance", {"series_stiffness": 1e10}), m, 0.5, 1e-3)
    # the swing's travel 2 F / k_s is 0.1 um: the force differs from the plain one by what that travel
    # changes, under 0.5 % of the spread; at 1e5 times softer it is a different force
    assert np.max(np.abs(stiff - plain)) < 5e-3 * np.std(plain)
    soft = _model_force(plain_model.with_candidate("series_compliance", {"series_stiffness": 1e5}), m, 0.5, 1e-3)
    assert np.std(soft - plain) > 0.3 * np.std(plain)


def test_the_impact_is_a_spike_and_ringing_the_plain_element_has_not():
    model = TRUTH.with_candidate("backlash_impact", BACKLASH)
    m = sine(0.002, 5.0, 0.0, 4)
    f, plain = _model_force(model, m, 0.0, 1.0 / 3000), _model_force(TRUTH, m, 0.0, 1.0 / 3000)
    late = slice(f.size // 2, None)
    # the contact rings at sqrt(k_c / m) / (2 pi) = 411 Hz: the force's spectrum holds power there that the
    # plain element's has not
    freq = np.fft.rfftfreq(f[late].size, 1.0 / 3000)
    band = (freq > 300) & (freq < 550)
    ring, ring_plain = (np.sum(np.abs(np.fft.rfft(y[late] - y[late].mean()))[band] ** 2) for y in (f, plain))
    assert ring > 20 * ring_plain
    assert np.max(f[late]) > np.max(plain[late]) + 20.0  # the spike over the plateau


def test_a_coupling_needs_a_structure_that_can_be_coupled():
    spencer = {"alpha_a": 3e5, "alpha_b": 1.9e6, "c0a": 825.0, "c0b": 8200.0, "c1a": 1.39e4, "c1b": 1.1e5,
               "k0": 60.0, "k1": 466.0, "x0": 0.0, "shape_loading": 4.4e6, "shape_unloading": 3.46e8}
    with pytest.raises(ParameterError, match="cannot drive the spencer element"):
        ElementModel("spencer", {**spencer, **SERIES}, ("series_compliance",))
    both = TRUTH.with_candidate("series_compliance", SERIES)
    with pytest.raises(ParameterError, match="contains series_compliance|both drive"):
        both.with_candidate("backlash_impact", BACKLASH)


def test_reversal_rules():
    m = sine(0.01, 1.0, 0.5, 3)
    t = 1e-2 * np.arange(301)
    test = ElementTest("s", t, m.x(t), 0 * t, 0 * t + 0.5, v=m.v(t))
    assert needs_reversals([test]) is None and needs_resolved_reversals([test]) is None
    one_way = ElementTest("ramp", t, 0.01 * t, 0 * t, 0 * t, v=0.01 + 0 * t)
    assert "reverses" in needs_reversals([one_way])
    # a 10 mm 1 Hz sine sampled at 4 Hz: each reversal is a sample or two of the stroke's travel
    tc = 0.25 * np.arange(13) + 0.1
    coarse = ElementTest("coarse", tc, m.x(tc), 0 * tc, 0 * tc, v=m.v(tc))
    assert "between samples" in needs_resolved_reversals([coarse])


# ------------------------------------------------------------------------------------------ diagnoses
def _named(d):
    return [f["key"] for f in d.findings]


#: What each diagnosis test asks of its finding, {(effect, rate): (mechanism, {parameter: (true value,
#: relative tolerance)})}; the reasons are at the tests.
ASKED = {
    ("series", 100): ("series_compliance", {"series_stiffness": (SERIES["series_stiffness"], 0.15)}),
    ("backlash", 1000): ("backlash_impact", {"contact_frequency": (BACKLASH["contact_frequency"], 0.03),
                                             "backlash_gap": (BACKLASH["backlash_gap"], 0.1),
                                             "backlash_mass": (BACKLASH["backlash_mass"], 0.15),
                                             "contact_damping_ratio": (BACKLASH["contact_damping_ratio"], 0.5)}),
    ("backlash", 100): ("backlash_impact", {"backlash_gap": (BACKLASH["backlash_gap"], 0.1)}),
}


def _check_found(d, key, expected):
    assert key in _named(d), _named(d)
    assert set(_named(d)) <= {key, "force_offset"}, _named(d)
    found = next(f for f in d.findings if f["key"] == key)
    for name, (value, rel) in expected.items():  # within a factor 1 + rel either way
        assert abs(np.log(found["params"][name] / value)) <= np.log1p(rel), (name, found["params"][name])
    assert d.extended["nrmse_held_out_rms"] < 0.5 * d.baseline["nrmse_held_out_rms"]


@pytest.mark.slow
def test_a_hidden_series_compliance_is_named_at_100_hz():
    train, held = programme("series", 100)
    d = diagnose_element("bouc-wen", train, held)
    # k_s sets the swing's travel 2 F / k_s (0.2 to 1.3 mm here, tens of samples' worth of the 10 mm sines'
    # travel near a reversal): 15 % on k_s is 15 % on a travel the data resolve to a few per cent (found:
    # 0.7 %)
    _check_found(d, *ASKED["series", 100])


@pytest.mark.slow
def test_a_hidden_backlash_with_impact_is_named_at_1_khz_and_by_its_gap_at_100_hz():
    # one test for both rates: the records sample the same solve_ivp solutions (16 to 28 s to make)
    train, held = programme("backlash", 1000)
    d = diagnose_element("bouc-wen", train, held)
    # the ringing's frequency is counted in the record: 3 %; the gap is the force's dead travel after each
    # reversal and the spike's height ~ v m 2 pi f gives the mass: 10 and 15 %; the contact's own damping
    # is a small part of the ringing's (the damper's viscous c adds 0.05 to 0.4 to the ratio of 0.03): 50 %
    # (found: 0.01 %, 0.8 %, 0.5 % and 3 %)
    _check_found(d, *ASKED["backlash", 1000])
    # at 100 Hz every ringing the fit starts from (150 Hz and up) is above Nyquist: the samples hold the
    # impacts' force steps, not the ringing, so only the gap is asked for, each reversal's dead travel
    # (found: 3 %). The candidate must stay in the pool at this rate: free_play, the rigid-contact limit,
    # does not make the shortlist on these data (held-out NRMSE 0.067 with neither, 0.025 with the backlash)
    train, held = programme("backlash", 100)
    d = diagnose_element("bouc-wen", train, held)
    _check_found(d, *ASKED["backlash", 100])


@pytest.mark.slow
@pytest.mark.parametrize("rate_hz", [100, 1000])
def test_neither_is_named_on_the_same_data_without_them(rate_hz):
    train, held = programme(None, rate_hz)
    d = diagnose_element("bouc-wen", train, held)
    assert not {"series_compliance", "backlash_impact"} & set(_named(d)), _named(d)
