"""The split policy shared by fit and diagnose: held-out tests never ask for an extrapolation."""

from __future__ import annotations

import dataclasses

import numpy as np

from sas_rig.models.identification.core.data import ElementTest, SystemTest
from sas_rig.models.identification.core.split import (choose_split, command_profile, coverage_problems, motion_kind,
                                         range_problems)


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


def test_groups_of_two_or_more_give_their_most_interior_test():
    tests = [bench("a0", 0.0), bench("b0", 0.0, 2.0), bench("a1", 1.0), bench("b1", 1.0, 1.5), bench("c5", 0.5)]
    split = choose_split(tests)
    # b0 (2 Hz) is the fastest test: holding it out would judge an extrapolation; b1 (1.5 Hz) lies inside
    assert [t.name for t in split.held] == ["a0", "b1"]
    assert not coverage_problems(split.train, split.held)
    assert not range_problems(split.train, split.held)
    assert "most inside the training range" in split.policy


def test_the_fastest_tests_stay_in_training_whatever_their_names():
    # named so that the alphabetically last test of each group is the fastest (the old rule's choice)
    tests = [bench(f"{name}_{i:g}A", i, f) for i in (0.0, 1.0) for name, f in (("a", 1.0), ("b", 4.0), ("z", 8.0))]
    split = choose_split(tests)
    assert sorted(t.name for t in split.held) == ["b_0A", "b_1A"]
    fastest = max(tests, key=lambda t: np.max(np.abs(t.velocity)))
    assert any(t is fastest for t in split.train)


def test_a_group_whose_tests_are_all_at_an_edge_holds_none_out():
    tests = [bench("slow0", 0.0, 1.0), bench("fast0", 0.0, 3.0), bench("slow1", 1.0, 1.0), bench("fast1", 1.0, 3.0)]
    split = choose_split(tests)
    # holding out either test of a group leaves its frequency only at the other current: still inside
    assert len(split.held) == 2 and not range_problems(split.train, split.held)
    lone = [bench("slow0", 0.0, 1.0), bench("fast0", 0.0, 3.0), bench("mid1", 1.0, 2.0)]
    split = choose_split(lone)
    assert split.held == [] and any("inside the training range" in w for w in split.warnings)


def _random_command(name, seed, top=1.0, n=3000, dt=1e-3):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    i = np.clip(np.convolve(rng.uniform(0, top, n), np.ones(25) / 25, mode="same"), 0, top)
    v = 0.05 * np.cos(2 * np.pi * 2 * t)
    return ElementTest(name, t, 0.05 / (4 * np.pi) * np.sin(2 * np.pi * 2 * t), 300 * np.sign(v) * (1 + i), i, v=v)


def test_a_continuously_varying_command_is_one_class_not_a_list_of_levels():
    tests = [_random_command(f"noise{k}", k) for k in range(3)]
    profiles = [command_profile(t) for t in tests]
    assert {p.kind for p in profiles} == {"varying"} and all(not p.levels for p in profiles)
    assert motion_kind(tests[0]) == "periodic, varying current"
    split = choose_split(tests)
    assert len(split.held) == 1 and len(split.train) == 2
    assert not coverage_problems(split.train, split.held)
    # a held-out varying command beyond the trained range is an extrapolation; none in training at all too
    wide = _random_command("wide", 9, top=2.0)
    assert any("beyond the training" in w for w in coverage_problems(tests, [wide]))
    assert any("no training test does" in w for w in coverage_problems([bench("c", 0.5)], [tests[0]]))


def test_steps_are_levels_and_a_level_between_trained_levels_is_an_interpolation():
    t = np.arange(4000) * 1e-3
    step = ElementTest("step", t, 0.01 * np.sin(2 * np.pi * t), 100 * np.cos(2 * np.pi * t), np.where(t < 2, 0.0, 1.0),
                       v=0.02 * np.pi * np.cos(2 * np.pi * t))
    p = command_profile(step)
    assert p.kind == "steps" and p.levels == {0.0, 1.0}
    train = [bench("a0", 0.0), bench("a1", 1.0)]
    assert coverage_problems(train, [bench("h5", 0.5)]) == []  # between two trained levels
    assert any("1.5 A" in w for w in coverage_problems(train, [bench("h15", 1.5)]))
    assert coverage_problems([*train, step], [bench("h1", 1.0)]) == []


def test_named_held_out_motion_beyond_the_training_range_is_warned_about():
    split = choose_split([bench("a", 0.0, 1.0), bench("b", 0.0, 2.0)], [bench("c", 0.0, 5.0)])
    assert any("frequency 5 beyond the training range 1 to 2" in w for w in split.warnings)
    split = choose_split([bench("a", 0.0, 1.0), bench("b", 0.0, 2.0)], [bench("c", 0.0, 1.5)])
    assert split.warnings == []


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


def _decay(name, current, amp, n=3000):
    t = np.arange(n) * 1e-3
    return SystemTest(name, t, amp * np.exp(-t) * np.cos(10 * t), np.full(n, current))


def test_a_smaller_drop_lies_inside_a_larger_ones_decay_and_a_larger_one_does_not():
    # a free decay passes through every smaller amplitude and speed: the standard experiment's 3 deg drops
    # held out against 5 deg ones are inside the training range; a 7 deg drop is not
    train = [_decay("d5_0", 0.0, 0.087), _decay("d5_1", 1.0, 0.087)]
    assert range_problems(train, [_decay("d3_0", 0.0, 0.052)]) == []
    beyond = range_problems(train, [_decay("d7_0", 0.0, 0.122)])
    assert len(beyond) == 1 and "amplitude" in beyond[0] and "beyond the training range 0 to" in beyond[0]
    # a periodic bench test is not a decay: a smaller amplitude than any trained one stays an extrapolation
    small = dataclasses.replace(bench("small", 0.0), x=0.1 * bench("small", 0.0).x)
    assert any("amplitude" in w for w in range_problems([bench("a", 0.0), bench("b", 0.0, 2.0)], [small]))


def test_the_generic_rule_holds_out_the_smallest_drop_of_a_group():
    tests = [_decay(f"d{a}_{i:g}", i, a / 57.3) for i in (0.0, 1.0) for a in (3, 4, 5)]
    split = choose_split(tests)
    assert sorted(t.name for t in split.held) == ["d3_0", "d3_1"]
    assert not range_problems(split.train, split.held) and split.warnings == []
