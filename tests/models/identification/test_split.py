"""The split policy shared by fit and diagnose: held-out tests never ask for an extrapolation."""

from __future__ import annotations

import numpy as np

from models.identification.data import ElementTest, SystemTest
from models.identification.split import choose_split, coverage_problems, motion_kind


def bench(name, current, freq=1.0, n=400, dt=5e-3):
    t = np.arange(n) * dt
    x = 0.01 * np.sin(2 * np.pi * freq * t)
    return ElementTest(name, t, x, 100 * np.cos(2 * np.pi * freq * t), np.full(n, current),
                       v=0.02 * np.pi * freq * np.cos(2 * np.pi * freq * t))


def drop(name, current, n=300):
    t = np.arange(n) * 1e-3
    return SystemTest(name, t, 0.05 * np.exp(-t) * np.cos(10 * t), np.full(n, current))


def test_two_bench_files_at_two_currents_have_no_held_out_figure():
    split = choose_split([bench("a", 0.0), bench("b", 1.0)])
    assert split.held == [] and "no held-out figure" in split.policy


def test_groups_of_two_or_more_give_their_last_test():
    tests = [bench("a0", 0.0), bench("b0", 0.0, 2.0), bench("a1", 1.0), bench("b1", 1.0, 1.5), bench("c5", 0.5)]
    split = choose_split(tests)
    assert [t.name for t in split.held] == ["b0", "b1"]
    assert not coverage_problems(split.train, split.held)


def test_named_held_out_tests_that_extrapolate_are_warned_about():
    split = choose_split([drop("d0", 0.0)], [drop("d1", 1.0)])
    assert [t.name for t in split.held] == ["d1"]
    assert any("1 A, which no training test has" in w for w in split.warnings)


def test_a_known_layout_is_used_only_when_it_keeps_the_rule():
    tests = [drop("drop_5deg_0A", 0.0), drop("drop_5deg_1A", 1.0), drop("drop_3deg_0A", 0.0), drop("drop_3deg_1A", 1.0)]
    layout = ("layout", lambda t: "3deg" in t.name)
    assert [t.name for t in choose_split(tests, known=[layout]).held] == ["drop_3deg_0A", "drop_3deg_1A"]
    bad = ("bad layout", lambda t: t.name.endswith("1A"))  # would train on 0 A only
    split = choose_split(tests, known=[bad])
    assert "bad layout" not in split.policy
    assert not coverage_problems(split.train, split.held)


def test_motion_kinds():
    assert motion_kind(bench("a", 0.5)) == "periodic, constant current"
    rng = np.random.default_rng(0)
    t = np.arange(2000) * 1e-3
    v = np.convolve(rng.normal(size=t.size), np.ones(20) / 20, mode="same") * 1e-2  # random motion
    broad = ElementTest("r", t, np.cumsum(v) * 1e-3, v * 1e3, np.where(t > 1, 1.0, 0.0), v=v)
    assert motion_kind(broad) == "broadband, switching"
    assert motion_kind(drop("d", 0.0)) == "drop, constant current"
    walk = np.cumsum(rng.normal(size=t.size)) * 1e-3
    assert motion_kind(ElementTest("w", t, np.cumsum(walk) * 1e-3, walk, np.zeros(t.size), v=walk)).startswith("broad")
