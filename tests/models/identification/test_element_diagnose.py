"""Hidden-effect tests at the element level: synthetic tests from a Bouc-Wen element of the UTFSM damper's
size, computed on a grid ten times finer than the fit's, with 2 N of force noise and a 1 N quantum the
diagnosis is not told. Sines at 10 mm 1 Hz and 2 mm 5 Hz at 0, 0.5 and 1 A, a random motion and a test
whose current steps while the piston moves train the fit; 5 mm 2.5 Hz sines, another random motion and
another switching test judge it. Each mechanism is hidden at a realistic size and must be named with its
value; nothing may be named on clean data or on data whose parameters drift by 3 % from test to test."""

from __future__ import annotations

import numpy as np
import pytest

from sas_rig.models.errors import InputDataError
from sas_rig.models.identification.element.diagnose import diagnose_element
from sas_rig.models.identification.element.library import CANDIDATES
from sas_rig.models.identification.element.model import ElementModel
from sas_rig.models.identification.element.synthetic import (bench_programme, sine, synthesize, synthesize_all,
                                                     utfsm_like_bouc_wen)

TRUTH = utfsm_like_bouc_wen()


def _data(model, chain=None, switching=True, draw=0):
    """(training, held-out) tests; ``draw`` picks the noise (0: the suite's; benchmarks/element_hidden_seeds.py
    tries others)."""
    train_m, held_m = bench_programme(switching=switching)
    return (synthesize_all(model, train_m, chain=chain, seed=100 + 1000 * draw),
            synthesize_all(model, held_m, chain=chain, seed=200 + 1000 * draw))


def _keys(d):
    return [f["key"] for f in d.findings]


# (hidden mechanism, its values, acquisition chain, expected finding, {parameter: (true value, tolerance)})
HIDDEN = {
    "current_lag": ("current_lag", {"lag_eta": 100.0}, None, {"lag_eta": (100.0, 15.0)}),
    "force_lowpass": (None, {}, {"force_lowpass": 0.005}, {"force_lowpass": (0.005, 0.0008)}),
    "force_average": (None, {}, {"force_average": 0.010}, {"force_average": (0.010, 0.0015)}),
    "motion_delay": (None, {}, {"motion_delay": 0.004}, {"motion_delay": (0.004, 0.0005)}),
    "stiffness": ("stiffness", {"spring_k": 5000.0, "spring_x0": 0.01}, None,
                  {"spring_k": (5000.0, 500.0), "spring_x0": (0.01, 0.001)}),
    "current_nonlinearity": ("current_nonlinearity", {"alpha_bend": 0.2, "c_bend": -0.1}, None,
                             {"alpha_bend": (0.2, 0.03), "c_bend": (-0.1, 0.03)}),
    "shear_thinning": ("shear_thinning", {"shear_velocity": 0.05}, None, {"shear_velocity": (0.05, 0.0075)}),
    "inertia": ("inertia", {"mass": 8.0}, None, {"mass": (8.0, 1.2)}),
    "force_offset": ("force_offset", {"force_offset": 30.0}, None, {"force_offset": (30.0, 2.0)}),
    "free_play": ("free_play", {"play_width": 2e-4}, None, {"play_width": (2e-4, 3e-5)}),
    # a tenth of each test's period, as the UTFSM files were preprocessed: 0.1 s at 1 Hz, 0.02 s at 5 Hz
    "cycle_average": ("cycle_average", {"cycle_fraction": 0.1}, None, {"cycle_fraction": (0.1, 0.015)}),
}
EXPECTED_KEY = {"force_lowpass": "measurement_filter/force_lowpass",
                "force_average": "measurement_filter/force_average",
                "motion_delay": "measurement_filter/motion_delay"}


#: Mechanisms whose hidden-effect case lives in another file (data from another integrator), with that file.
COVERED_ELSEWHERE: dict[str, str] = {"command_dependent_mass": "test_command_mechanisms.py",
                                      "series_compliance": "test_reversal_mechanisms.py",
                                      "backlash_impact": "test_reversal_mechanisms.py"}


def test_every_fitted_bench_mechanism_of_the_registry_has_a_hidden_effect_case():
    # forms measured from the data (a late velocity channel) are checked on the UTFSM files instead
    fitted = {c.key for c in CANDIDATES if c.form.estimate is None}
    hidden = {EXPECTED_KEY.get(case, case) for case in HIDDEN} | set(COVERED_ELSEWHERE)
    assert fitted == hidden, fitted ^ hidden


@pytest.mark.slow
@pytest.mark.parametrize("case", list(HIDDEN))
def test_a_hidden_mechanism_is_named_with_its_value(case):
    train, held = hidden_case_data(case)
    check_hidden_case(diagnose_element("bouc-wen", train, held), case)


def hidden_case_data(case, draw=0):
    """(training, held-out) tests with the case's mechanism hidden (``draw`` as in :func:`_data`)."""
    mech, values, chain, _ = HIDDEN[case]
    return _data(TRUTH.with_candidate(mech, values) if mech else TRUTH, chain, draw=draw)


def check_hidden_case(d, case):
    """The case's checks on a diagnosis of its data (also benchmarks/element_hidden_seeds.py's)."""
    expected = HIDDEN[case][3]
    assert _keys(d) == [EXPECTED_KEY.get(case, case)]
    found = d.findings[0]
    for name, (value, tol) in expected.items():
        assert abs(found["params"][name] - value) <= tol, (name, found["params"][name])
    units = {row["name"]: row["unit"] for row in found["table"]}
    assert all(units[name] for name in expected)
    assert d.extended["nrmse_held_out_rms"] < 0.5 * d.baseline["nrmse_held_out_rms"]


@pytest.mark.slow
def test_nothing_is_named_on_clean_data_and_the_residual_leads_are_reported():
    train, held = _data(TRUTH)
    d = diagnose_element("bouc-wen", train, held)
    assert d.findings == []
    assert d.residual_correlations and all(abs(c["correlation"]) < 0.3 for c in d.residual_correlations)
    assert d.warnings and "correlates most with" in d.warnings[0]


@pytest.mark.slow
def test_nothing_is_named_when_the_parameters_drift_a_few_per_cent_between_tests():
    rng = np.random.default_rng(7)
    train_m, held_m = bench_programme()

    def drifted():
        return TRUTH.with_values({k: v * (1 + rng.uniform(-0.03, 0.03)) for k, v in TRUTH.values.items()})

    train = [synthesize(drifted(), m, seed=300 + k) for k, m in enumerate(train_m)]
    held = [synthesize(drifted(), m, seed=400 + k) for k, m in enumerate(held_m)]
    assert diagnose_element("bouc-wen", train, held).findings == []


@pytest.mark.slow
def test_a_spring_and_a_force_filter_are_both_named():
    model = TRUTH.with_candidate("stiffness", {"spring_k": 5000.0, "spring_x0": 0.01})
    train, held = _data(model, {"force_lowpass": 0.005})
    d = diagnose_element("bouc-wen", train, held)
    assert sorted(_keys(d)) == ["measurement_filter/force_lowpass", "stiffness"]
    values = {k: v for f in d.findings for k, v in f["params"].items()}
    assert abs(values["spring_k"] - 5000.0) < 500.0
    assert abs(values["force_lowpass"] - 0.005) < 0.0008


@pytest.mark.slow
def test_a_current_lag_is_untestable_at_constant_current():
    train, held = _data(TRUTH.with_candidate("current_lag", {"lag_eta": 100.0}), switching=False)
    d = diagnose_element("bouc-wen", train, held)
    untestable = {u["effect"]: u["reason"] for u in d.untestable}
    assert "changes the current while the piston moves" in untestable["current_lag"]
    assert "current_lag" not in _keys(d)
    assert d.findings == []  # the lag leaves no mark at constant current, so nothing else is blamed


def test_a_cycle_average_needs_periods_apart_and_does_not_delay_the_force():
    from sas_rig.models.identification.mechanisms.cycle_average import cycle_average, needs_period_range

    same = [synthesize(TRUTH, sine(a, 2.0, 0.5, 4)) for a in (0.002, 0.010)]
    assert "same period" in needs_period_range(same)  # one period: it would be a fixed window
    assert needs_period_range(same + [synthesize(TRUTH, sine(0.002, 5.0, 0.5, 8))]) is None
    # a centred average of a sine keeps its phase and scales it by sin(pi q) / (pi q), q the fraction
    t = np.arange(0.0, 4.0, 1e-3)
    y = cycle_average(np.sin(2 * np.pi * 2.0 * t), 0.2, 1e-3)
    inner = slice(500, -500)
    gain = np.sin(np.pi * 0.2) / (np.pi * 0.2)
    assert np.max(np.abs(y[inner] - gain * np.sin(2 * np.pi * 2.0 * t[inner]))) < 2e-3


def test_diagnosis_needs_held_out_tests():
    train, _ = _data(TRUTH, switching=False)
    with pytest.raises(InputDataError, match="held-out"):
        diagnose_element("bouc-wen", train, [])


@pytest.mark.slow
def test_spencer_model_is_diagnosed_like_the_others():
    spencer = ElementModel("spencer", {"alpha_a": 3.0e5, "alpha_b": 1.9e6, "c0a": 825.0, "c0b": 8200.0, "c1a": 1.39e4,
                                     "c1b": 1.1e5, "k0": 60.0, "k1": 466.0, "x0": -4.6e-4, "shape_loading": 4.4e6,
                                     "shape_unloading": 3.46e8})
    train, held = _data(spencer.with_candidate("current_lag", {"lag_eta": 150.0}))
    d = diagnose_element("spencer", train, held)
    assert _keys(d) == ["current_lag"]
    assert abs(d.findings[0]["params"]["lag_eta"] - 150.0) < 15.0
    # its accumulator spring is a stiffness already: not a candidate, and said so
    assert {a["effect"] for a in d.absorbed} == {"stiffness", "force_offset"}


def test_the_score_test_ranks_the_hidden_mechanism_first():
    from sas_rig.models.identification.element.fit import ElementFit
    from sas_rig.models.identification.element.library import candidate
    from sas_rig.models.identification.element.screen import screen
    from sas_rig.models.identification.core.score_test import basis

    train, _ = _data(TRUTH.with_candidate("force_offset", {"force_offset": 30.0}), switching=False)
    fit = ElementFit("bouc-wen").fit(train)
    q = basis(fit)
    scores = {key: screen(fit, q, candidate(key), fit.model_)[0]
              for key in ("force_offset", "inertia", "measurement_filter/force_lowpass", "shear_thinning")}
    # an offset is all the baseline misses: adding one explains nearly all of its cost, the others little
    assert scores["force_offset"] > 0.9
    assert max(v for k, v in scores.items() if k != "force_offset") < 0.1
