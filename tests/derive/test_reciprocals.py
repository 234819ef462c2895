"""Shared denominators as one reciprocal (derive/reciprocals.py): the rewrite divides once per
shared denominator, leaves single divisions and functions without shared ones alone, computes the
same function to rounding, and leaves CasADi's simplification setting as it found it."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from tricept.codegen.table import build_named
from tricept.derive.reciprocals import shared_reciprocals
from tricept.model import load_model
from tricept.model.sampling import random_configurations


def _divisions(f: ca.Function) -> int:
    return sum(f.instruction_id(k) == ca.OP_DIV for k in range(f.n_instructions()))


def test_a_shared_denominator_is_divided_once_and_a_single_one_is_kept():
    x = ca.SX.sym("x", 4)
    d = x[2] * x[3] + 1
    f = ca.Function("f", [x], [ca.vertcat(x[0] / d, x[1] / d, (x[0] + x[1]) / d, x[0] / x[1])])
    assert _divisions(f) == 4
    g = shared_reciprocals(f)
    assert _divisions(g) == 2  # 1/d once, and x0/x1 as it was
    rng = np.random.default_rng(3)
    for _ in range(50):
        v = rng.uniform(-2, 2, 4)
        # x (1/d) rounds twice, x/d once: at most 2 units in the last place apart
        np.testing.assert_allclose(np.array(g(v)), np.array(f(v)), rtol=2.0 ** -51, atol=0)


def test_without_shared_denominators_the_function_is_returned_as_it_is():
    x = ca.SX.sym("x", 3)
    f = ca.Function("f", [x], [ca.vertcat(x[0] / x[1], x[1] / x[2], ca.sin(x[0]))])
    assert shared_reciprocals(f) is f


def test_the_simplification_setting_is_restored():
    x = ca.SX.sym("x", 2)
    f = ca.Function("f", [x], [ca.vertcat(x[0] / x[1], 1 / x[1])])
    before = ca.GlobalOptions.getSimplificationOnTheFly()
    shared_reciprocals(f)
    assert ca.GlobalOptions.getSimplificationOnTheFly() == before
    assert str(x[0] * (1 / x[1])) == "(x_0/x_1)"  # CasADi still folds as it did


@pytest.mark.parametrize("name", ["control_step", "jac_p", "exact_forward_dynamics"])
def test_the_generated_functions_agree_with_their_unrewritten_graphs(name):
    """On the shipped model: the table's function (rewritten) against the same derivation built
    without the rewrite, at random configurations within the limits."""
    model = load_model()
    built = build_named(model, name)[name]
    import tricept.codegen.table as table

    original = table.shared_reciprocals
    table.shared_reciprocals = lambda f: f
    try:
        plain = build_named(model, name)[name]
    finally:
        table.shared_reciprocals = original
    assert _divisions(built) < _divisions(plain)
    rng = np.random.default_rng(5)
    worst = 0.0
    for x in random_configurations(model, 20, rng):
        args = [x if built.size1_in(i) == 6 and built.size2_in(i) == 1 and built.name_in(i) == "x"
                else rng.uniform(0.2, 1.0, built.sparsity_in(i).shape) for i in range(built.n_in())]
        for got, want in zip(built.call(args), plain.call(args)):
            got, want = np.array(got), np.array(want)
            scale = max(1.0, float(np.max(np.abs(want))))
            worst = max(worst, float(np.max(np.abs(got - want))) / scale)
    assert worst < 1e-12, worst
