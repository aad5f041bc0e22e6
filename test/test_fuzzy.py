"""The exact piecewise-linear Mamdani evaluator against scikit-fuzzy's Mamdani ControlSystem (test-only oracle)."""

import numpy as np
import pytest
import skfuzzy as fuzz
from skfuzzy import control as ctrl

from ballscrew_ros.control.config import DEFAULT_INPUT_MF, DEFAULT_OUTPUT_MF
from ballscrew_ros.control.fuzzy import INPUT_LABELS, OUTPUT_LABELS, RULES, FuzzyInference

pytestmark = [pytest.mark.filterwarnings("ignore::DeprecationWarning"), pytest.mark.numeric]

SKEWED_INPUT = ((-1.0, -1.0, 0.3), (-0.6, 0.1, 0.7), (-0.2, 1.0, 1.0))
SKEWED_OUTPUT = ((-1.0, -0.9, -0.3), (-0.8, -0.4, 0.1), (-0.3, 0.05, 0.2), (-0.1, 0.6, 0.9), (0.4, 1.0, 1.0))


def skfuzzy_system(in_mf, out_mf):
    universe = np.linspace(-1.0, 1.0, 4001)
    s, sc = ctrl.Antecedent(universe, "s"), ctrl.Antecedent(universe, "s_c")
    out = ctrl.Consequent(universe, "out", defuzzify_method="centroid")
    for var in (s, sc):
        for label, tri in zip(INPUT_LABELS, in_mf, strict=True):
            var[label] = fuzz.trimf(universe, list(tri))
    for label, tri in zip(OUTPUT_LABELS, out_mf, strict=True):
        out[label] = fuzz.trimf(universe, list(tri))
    rules = [
        ctrl.Rule(s[INPUT_LABELS[i]] & sc[INPUT_LABELS[j]], out[OUTPUT_LABELS[RULES[i, j]]])
        for i in range(3)
        for j in range(3)
    ]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


@pytest.mark.parametrize(
    ("in_mf", "out_mf"), [(DEFAULT_INPUT_MF, DEFAULT_OUTPUT_MF), (SKEWED_INPUT, SKEWED_OUTPUT)]
)
def test_equals_skfuzzy_mamdani_on_a_dense_grid(in_mf, out_mf):
    sim = skfuzzy_system(in_mf, out_mf)
    ours = FuzzyInference(in_mf, out_mf, 1.0, 1.0, 1.0)
    grid = np.linspace(-1.0, 1.0, 13)
    rng = np.random.default_rng(3)
    points = [(a, b) for a in grid for b in grid] + [tuple(p) for p in rng.uniform(-1, 1, (60, 2))]
    worst = 0.0
    for a, b in points:
        sim.input["s"], sim.input["s_c"] = a, b
        sim.compute()
        worst = max(worst, abs(sim.output["out"] - ours.normalized(a, b)))
    assert worst < 2e-4  # skfuzzy's 4001-point universe misses the kinks by < h²-order amounts


def test_sign_convention_and_antisymmetry():
    f = FuzzyInference(DEFAULT_INPUT_MF, DEFAULT_OUTPUT_MF, 2.0, 2.0, 10.0)
    assert f(2.0, 0.0) < 0.0 < f(-2.0, 0.0)  # e = θ − θ_r: s = P must push negative (rule 8)
    assert f(-2.0, 2.0) == pytest.approx(-f(2.0, -2.0))  # rules 1 and 9: PB / NB
    for a in np.linspace(-1.5, 1.5, 7):
        assert f(a, a) == pytest.approx(0.0, abs=1e-12)  # zero on the diagonal s = s_c
    assert f(50.0, -50.0) == pytest.approx(f(2.0, -2.0))  # inputs clipped to the universe
